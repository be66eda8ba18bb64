"""Docstrings run: the examples in sgv3d_det's docstrings."""
import doctest
import importlib

import pytest

MODULES = ["sgv3d_det.presets", "sgv3d_det.data.augment", "sgv3d_det.data.targets", "sgv3d_det.model.lift",
           "sgv3d_det.export.extra", "sgv3d_det.config", "sgv3d_det.model.bsm"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name))
    assert result.failed == 0
