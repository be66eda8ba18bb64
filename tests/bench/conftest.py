"""Fixtures of the benchmark scripts' tests: the scripts under bench/ imported as modules."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).parents[2] / "bench"


def _bench_fixture(name: str):
    """A fixture giving ``bench/<name>.py`` as a module; afterwards every bench module it
    brought in is forgotten, so each test imports them afresh."""
    @pytest.fixture()
    def module(monkeypatch):
        monkeypatch.syspath_prepend(str(BENCH))
        before = set(sys.modules)
        yield __import__(name)
        for loaded in set(sys.modules) - before:
            if (BENCH / f"{loaded}.py").is_file():
                del sys.modules[loaded]

    return module


heterologous = _bench_fixture("heterologous")
ablations = _bench_fixture("heterologous_ablations")
convergence = _bench_fixture("convergence")
quality = _bench_fixture("ssdg_quality")
