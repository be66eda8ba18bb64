"""The examples in the evaluation modules' docstrings run."""
from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["sgv3d_data.evaluation.evaluate", "sgv3d_data.evaluation.bootstrap", "sgv3d_data.evaluation.roi",
           "sgv3d_data.evaluation.rules", "sgv3d_data.evaluation.protocols", "sgv3d_data.evaluation.difficulty",
           "sgv3d_data.evaluation.kitti_ap", "sgv3d_data.evaluation.ssdg_diagnostics"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
