"""The examples in the geometry core's and the readers' docstrings run."""
from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import sgv3d_data.geometry
import sgv3d_data.readers

MODULES = [m.name for package, prefix in ((sgv3d_data.geometry, "sgv3d_data.geometry."),
                                          (sgv3d_data.readers, "sgv3d_data.readers."))
           for m in pkgutil.walk_packages(package.__path__, prefix)]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
