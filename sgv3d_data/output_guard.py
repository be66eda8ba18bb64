"""Rules that keep a command from destroying what it reads or what it did not write.

Two checks, made before anything is removed or written:

* :func:`refuse_overlap`: the output must not equal, contain or lie inside any input
  (``ssdg import SRC SRC/out`` would otherwise read its own output, and
  ``ssdg import ow/src ow --overwrite`` would delete the dataset it is about to read).
* :func:`check_removable`: ``--overwrite`` only removes a folder this project wrote,
  recognised by one of its marker files: ``_job.json`` (written first by every shard
  job and every staged output folder) or ``_manifest.json`` (every shard set). An
  empty folder may always be replaced.

* :func:`check_file_output`: the same rules for an output *file* (``sgv3d eval --out``,
  ``sgv3d export-onnx``): not inside an input set, and ``--overwrite`` only replaces a
  file this project wrote, recognised by its content (the command's own check).

All raise :class:`UnsafeOutputError`; commands report it as a usage error (exit 2).
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

#: Files whose presence says "this folder was written by sgv3d".
OWNER_MARKERS = ("_job.json", "_manifest.json")


class UnsafeOutputError(Exception):
    """The output overlaps an input, or ``--overwrite`` would remove a folder sgv3d did not write."""


def _overlap(out: Path, inp: Path) -> str | None:
    """How ``out`` overlaps ``inp`` (both resolved), or None."""
    if out == inp:
        return "is the input"
    if out.is_relative_to(inp):
        return "lies inside the input"
    if inp.is_relative_to(out):
        return "contains the input"
    return None


def refuse_overlap(out, inputs: Iterable) -> None:
    """Raise UnsafeOutputError when ``out`` equals, contains or lies inside any of ``inputs``.

    Paths are compared after resolving symbolic links and ``..``; ``None`` inputs
    (options not given) are ignored.

    >>> refuse_overlap("/data/out", ["/data/src"])
    >>> try:
    ...     refuse_overlap("/data/src/out", ["/data/src"])
    ... except UnsafeOutputError as err:
    ...     print(err)
    output /data/src/out lies inside the input /data/src; choose an output outside it
    """
    out_resolved = Path(out).resolve()
    for inp in inputs:
        if inp is None:
            continue
        how = _overlap(out_resolved, Path(inp).resolve())
        if how:
            raise UnsafeOutputError(f"output {out} {how} {inp}; choose an output outside it")


def written_by_sgv3d(folder, markers: Iterable[str] = OWNER_MARKERS) -> bool:
    """True when ``folder`` holds one of ``markers`` (or is empty)."""
    folder = Path(folder)
    return not any(folder.iterdir()) or any((folder / m).exists() for m in markers)


def check_removable(out, markers: Iterable[str] = OWNER_MARKERS) -> None:
    """Raise UnsafeOutputError unless ``out`` (which exists) may be replaced by ``--overwrite``.

    A file is never removed this way (the outputs of these commands are folders); a
    folder only when :func:`written_by_sgv3d`.
    """
    out = Path(out)
    markers = tuple(markers)
    if not out.is_dir():
        raise UnsafeOutputError(f"{out} is a file, not an output folder of sgv3d; --overwrite will not remove it")
    if not written_by_sgv3d(out, markers):
        raise UnsafeOutputError(
            f"{out} was not written by sgv3d (it has no {' or '.join(markers)}); --overwrite only replaces "
            "sgv3d outputs: remove it yourself or choose another output")


def check_file_output(out, inputs: Iterable, *, overwrite: bool, written_by_us: Callable[[Path], bool],
                      what: str) -> None:
    """Raise UnsafeOutputError unless the output file ``out`` may be written.

    ``out`` must not equal, contain or lie inside any of ``inputs`` (:func:`refuse_overlap`:
    ``--out GT/_manifest.json`` would replace a manifest the output was computed from) nor be
    a folder. An existing ``out`` needs ``overwrite``, and is replaced only when
    ``written_by_us(out)``; ``what`` names such a file in the message ("an eval result of sgv3d").
    """
    refuse_overlap(out, inputs)
    out = Path(out)
    if out.is_dir():
        raise UnsafeOutputError(f"{out} is a folder; give a file name")
    if not out.exists():
        return
    if not overwrite:
        raise UnsafeOutputError(f"{out} exists; pass --overwrite to replace it")
    if not written_by_us(out):
        raise UnsafeOutputError(f"{out} is not {what}; --overwrite only replaces a file sgv3d wrote: "
                                "remove it yourself or choose another output")
