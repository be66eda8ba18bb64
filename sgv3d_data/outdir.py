"""Output folders that appear whole: built under a temporary sibling, renamed into place.

For commands whose output is a plain folder of files (``ssdg preview``,
``ssdg export-kitti``, ``ssdg synth``) rather than a resumable shard set
(``jobs.prepare_output_dir``). Each such folder holds ``_job.json`` naming the command
that wrote it, so a later ``--overwrite`` knows it may replace it (``output_guard``).
"""
from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sgv3d_data.atomic import temp_dir_for, write_text_atomic
from sgv3d_data.errors import DataError
from sgv3d_data.jobs import OutputExistsError
from sgv3d_data.output_guard import check_removable

JOB_FILE = "_job.json"


def refuse_existing(out: Path, overwrite: bool) -> None:
    """Raise OutputExistsError when ``out`` exists and ``overwrite`` is False, and
    UnsafeOutputError when ``overwrite`` would remove something sgv3d did not write."""
    if not Path(out).exists():
        return
    if not overwrite:
        raise OutputExistsError(f"{out} exists; pass --overwrite to replace it")
    check_removable(out)


@contextmanager
def staged_output_dir(out, *, overwrite: bool, command: str) -> Iterator[Path]:
    """Yield an empty temporary folder next to ``out``; on success it replaces ``out``.

    Refuses an existing ``out`` unless ``overwrite`` and written by sgv3d (checked before
    any work). The folder gets ``_job.json`` = ``{"command": command}`` first. On an
    exception (Ctrl-C included) the temporary folder is removed and ``out`` is left as
    it was. Folders follow the umask (``atomic.temp_dir_for``).
    """
    out = Path(out)
    refuse_existing(out, overwrite)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_dir_for(out)
    try:
        write_text_atomic(tmp / JOB_FILE, json.dumps({"command": command}) + "\n")
        yield tmp
        if out.exists():
            old = temp_dir_for(out, suffix=".old")
            old.rmdir()
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old) if old.is_dir() else old.unlink()
        else:
            tmp.rename(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def file_stem(sample_id: str) -> str:
    """``sample_id`` (or a camera id) if it can name a file in a flat folder, else DataError.

    The one rule for turning an id into a file name: ids are used as they are (so file
    names map back to ids without loss) and an id that cannot name a file is refused.

    >>> file_stem("000123"), file_stem("1632_fa2sd4a11North_420_1612431546_1612432197_1_obstacle")[:4]
    ('000123', '1632')
    """
    if not sample_id or sample_id.startswith(".") or any(c in sample_id for c in '/\\\0\n'):
        raise DataError(f"id {sample_id!r} cannot be used as a file name")
    return sample_id
