"""The examples in the runner's, the row types' and the self-training loop's docstrings run."""
from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["sgv3d_data.errors", "sgv3d_data.engines", "sgv3d_data.sample", "sgv3d_data.outdir", "sgv3d_cli.selftrain",
           "sgv3d_data.evaluation.comparison", "sgv3d_det.train.loop", "sgv3d_det.presets",
           "sgv3d_cli.entry", "sgv3d_data.readers", "sgv3d_data.synth.render"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
