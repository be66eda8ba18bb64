"""Resumable steps of a larger job (self-training, the demo, the benchmark), as library calls.

A step is one library call that writes one output ``out``. It is skipped when its
marker ``<out>.done`` exists, so an interrupted loop resumes where it stopped; a step
whose call returns exit code 1 (it finished but rejected some inputs) counts as done
and is logged. The call is told whether ``out`` was left behind by an interrupted run
(``resuming``): shard-set steps resume by themselves, training continues from its
checkpoint, steps that cannot resume overwrite.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import click

from sgv3d_data.errors import DataError
from sgv3d_data.jobs import OutputExistsError
from sgv3d_det.errors import InputError
from sgv3d_det.train.loop import RunExistsError

#: What a step may fail with because of its input (anything else is a bug and propagates).
INPUT_ERRORS = (DataError, InputError, OutputExistsError, RunExistsError)


class StepFailed(RuntimeError):
    """A step could not run on its input (the message names the step and the problem)."""


@dataclass(frozen=True)
class Steps:
    """Runs steps, logging one line per step (exit code, seconds, name) to ``log``.

    Attributes:
        log: the step log file (appended to).
        quiet: no ``[step] ...`` lines on stderr.
    """

    log: Path
    quiet: bool = False

    def run(self, name: str, out: Path, call: Callable[[bool], int]) -> bool:
        """Run ``call(resuming)`` for ``out`` unless it is done; returns True when it ran.

        ``call`` returns the step's exit code: 0, or 1 when it finished but rejected
        inputs. Raises StepFailed when ``call`` raises one of :data:`INPUT_ERRORS`.
        """
        out = Path(out)
        marker = out.with_name(out.name + ".done")
        if marker.exists():
            return False
        line = f"{name} -> {out}"
        if not self.quiet:
            click.echo(f"[step] {line}", err=True)
        start = time.monotonic()
        try:
            code = int(call(out.exists()))
        except INPUT_ERRORS as err:
            self._write(2, time.monotonic() - start, line)
            raise StepFailed(f"step {name} failed: {err}") from err
        self._write(code, time.monotonic() - start, line)
        marker.write_text(f"{code}\n")
        return True

    def _write(self, code: int, seconds: float, line: str) -> None:
        with open(self.log, "a") as f:
            f.write(f"{code}\t{seconds:.1f}s\t{line}\n")
