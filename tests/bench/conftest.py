"""Fixtures of the benchmark scripts' tests: a script under bench/ imported as a module."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).parents[2] / "bench"


@pytest.fixture()
def heterologous(monkeypatch):
    """``bench/heterologous.py`` as a module (forgotten afterwards, with the modules it brought in)."""
    monkeypatch.syspath_prepend(str(BENCH))
    import heterologous
    yield heterologous
    for name in ("heterologous", "heterologous_ablations", "_processes"):
        sys.modules.pop(name, None)
