"""The docstring examples of the calibration and video modules run."""
from __future__ import annotations

import doctest
import importlib

import pytest


@pytest.mark.parametrize("name", ["sgv3d_data.calibration.points", "sgv3d_data.video", "sgv3d_data.geometry.ground"])
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
