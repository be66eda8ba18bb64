"""Resumable steps of a larger job (self-training, the demo, the benchmark), as library calls.

A step is one library call that writes one output ``out``. When it finishes it leaves
the marker ``<out>.done``: a JSON record of its exit code, its arguments and the identity
of its inputs (a shard set's manifest hash, or the fingerprint in the marker of the step
that wrote it). A later run skips a step whose marker matches; when the arguments or an
input changed, the step runs again, and every output of the same job made after it
(by its position in the job) is removed first, so what is on disk always belongs to one
configuration. A step whose call returns exit code 1 (it finished but rejected some
inputs) counts as done and is logged. The call is told whether ``out`` was left behind
by an interrupted run (``resuming``): shard-set steps resume by themselves, training
continues from its checkpoint, steps that cannot resume overwrite. A marker without a
fingerprint (written by hand, or by an earlier version) is trusted as it is.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, is_dataclass
from pathlib import Path

import click

from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.errors import DataError
from sgv3d_data.jobs import OutputExistsError
from sgv3d_det.errors import InputError
from sgv3d_det.train.loop import RunExistsError

#: What a step may fail with because of its input (anything else is a bug and propagates).
INPUT_ERRORS = (DataError, InputError, OutputExistsError, RunExistsError)
_MANIFEST = "_manifest.json"


class StepFailed(RuntimeError):
    """A step could not run on its input (the message names the step and the problem)."""


def marker_of(out: Path) -> Path:
    """``<out>.done``: the marker a finished step leaves beside its output."""
    out = Path(out)
    return out.with_name(out.name + ".done")


def read_marker(marker: Path) -> dict | None:
    """A marker's record, or None for one without a fingerprint (trusted as done)."""
    try:
        record = json.loads(marker.read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and "fingerprint" in record else None


def identity(path: Path) -> str:
    """What an input is: the fingerprint of the step that wrote it, a shard set's manifest
    hash, a file's hash, ``folder`` (any other folder) or ``absent``."""
    path = Path(path)
    marker = marker_of(path)
    if marker.exists():
        record = read_marker(marker)
        return record["fingerprint"] if record else "done"
    target = path / _MANIFEST if path.is_dir() else path
    if target.is_file():
        return hashlib.sha256(target.read_bytes()).hexdigest()
    return "folder" if path.is_dir() else "absent"


def plain(arguments) -> object:
    """``arguments`` as JSON-able data (dataclasses as dicts, paths as strings)."""
    if is_dataclass(arguments):
        arguments = asdict(arguments)
    return json.loads(json.dumps(arguments, sort_keys=True, default=str))


def changes(old: dict, new: dict, prefix: str = "") -> list[str]:
    """``name: old -> new`` for every leaf that differs between two nested dicts.

    >>> changes({"t_conf": 0.7, "rectify": {"height_mode": "ray"}}, {"t_conf": 0.5, "rectify": {"height_mode": "shift"}})
    ['rectify.height_mode: ray -> shift', 't_conf: 0.7 -> 0.5']
    """
    found = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            found += changes(a, b, f"{prefix}{key}.")
        elif a != b:
            found.append(f"{prefix}{key}: {a} -> {b}")
    return found


class Steps:
    """Runs steps in order, logging one line per step (exit code, seconds, name) to ``log``.

    Args:
        log: the step log file (appended to); the job's outputs lie in its folder.
        quiet: no ``[step] ...`` lines on stderr.
    """

    def __init__(self, log: Path, quiet: bool = False):
        self.log, self.quiet, self.position = Path(log), quiet, 0

    def run(self, name: str, out: Path, call: Callable[[bool], int], arguments=None,
            inputs: Sequence[Path] = ()) -> bool:
        """Run ``call(resuming)`` for ``out`` unless it is done with the same ``arguments``
        (a dataclass or JSON-able data) and ``inputs``; returns True when it ran.

        ``call`` returns the step's exit code: 0, or 1 when it finished but rejected
        inputs. Raises StepFailed when ``call`` raises one of :data:`INPUT_ERRORS`.
        """
        out = Path(out)
        self.position += 1
        key = {"name": name, "arguments": plain(arguments), "inputs": [identity(p) for p in inputs]}
        fingerprint = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
        marker = marker_of(out)
        line = f"{name} -> {out}"
        if marker.exists():
            old = read_marker(marker)
            if old is None or old["fingerprint"] == fingerprint:
                return False
            was, now = old["key"]["arguments"], key["arguments"]
            what = changes(was, now) if isinstance(was, dict) and isinstance(now, dict) else (
                [] if was == now else ["arguments"])
            if old["key"]["inputs"] != key["inputs"]:
                what.append("an input changed")
            self._remove_from(self.position)
            line += f" (again: {'; '.join(what) or 'changed'})"
        if not self.quiet:
            click.echo(f"[step] {line}", err=True)
        start = time.monotonic()
        try:
            code = int(call(out.exists()))
        except INPUT_ERRORS as err:
            self._write(2, time.monotonic() - start, line)
            raise StepFailed(f"step {name} failed: {err}") from err
        self._write(code, time.monotonic() - start, line)
        record = {"code": code, "fingerprint": fingerprint, "key": key, "position": self.position,
                  "log": os.path.relpath(self.log, marker.parent)}
        write_text_atomic(marker, json.dumps(record, indent=1, sort_keys=True) + "\n")
        return True

    def drop_later_steps(self) -> list[Path]:
        """Remove the outputs of steps that an earlier run of this job had after this run's
        last step (the rounds beyond a lowered ``--rounds``), so that what is on disk is what
        this run describes; folders left empty go too. Returns the removed outputs, each
        logged as ``removed``.
        """
        removed = self._remove_from(self.position + 1)
        for out in removed:
            for folder in out.parents:
                if folder == self.log.parent or not folder.is_dir() or any(folder.iterdir()):
                    break
                folder.rmdir()
            self._write(0, 0.0, f"removed {out} (no longer a step of this run)")
        return removed

    def _remove_from(self, position: int) -> list[Path]:
        """Remove the outputs (and markers) of this job's steps at ``position`` or later; returns the outputs."""
        removed = []
        log = self.log.resolve()
        for marker in sorted(self.log.parent.rglob("*.done")):
            record = read_marker(marker)
            if (record is None or record.get("position", 0) < position
                    or (marker.parent / record.get("log", "")).resolve() != log):
                continue
            out = marker.with_name(marker.name[:-len(".done")])
            if out.is_dir():  # the output first: a marker never outlives what it marks
                shutil.rmtree(out)
            elif out.exists():
                out.unlink()
            marker.unlink()
            removed.append(out)
        return removed

    def _write(self, code: int, seconds: float, line: str) -> None:
        with open(self.log, "a") as f:
            f.write(f"{code}\t{seconds:.1f}s\t{line}\n")
