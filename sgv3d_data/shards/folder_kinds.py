"""What a folder without a shard-set manifest is, and what to run with it (for error messages).

Every command of this project leaves a recognisable file in what it writes: ``_job.json``
(``{"command": ...}``: ``ssdg synth``, ``ssdg export-kitti``, ``ssdg preview``, and every
shard job while it runs), ``_job/_job.json`` (``sgv3d predict --format kitti``),
``run.json`` / ``checkpoints/`` / ``metrics.jsonl`` (``sgv3d train``), ``steps.log`` with
``config.json`` (``sgv3d selftrain``). A folder in KITTI layout (``label_2/`` or
``training/``) is a dataset to import.
"""
from __future__ import annotations

import json
from pathlib import Path

_FOLDERS = {
    "ssdg synth": "a synthetic world written by ssdg synth (KITTI-with-denorm layout), not a shard set; import "
                  "it first: ssdg import {path} OUT --split train (or unlabeled, val)",
    "ssdg export-kitti": "a KITTI-with-denorm dataset written by ssdg export-kitti, not a shard set; ssdg import "
                         "{path} OUT reads it back, sgv3d eval --gt {path} scores against it",
    "ssdg preview": "a folder of preview pictures written by ssdg preview, not a shard set; open its PNG files",
}


def _command(job_file: Path) -> str | None:
    try:
        record = json.loads(job_file.read_text())
    except (OSError, ValueError):
        return None
    return record.get("command") if isinstance(record, dict) else None


def folder_kind(path) -> str | None:
    """What ``path`` (a folder without ``_manifest.json``) is and what to run, or None when
    nothing in it is recognised.

    >>> import tempfile, pathlib
    >>> run = pathlib.Path(tempfile.mkdtemp()); (run / "checkpoints").mkdir()
    >>> folder_kind(run).startswith("a training run of sgv3d train")
    True
    """
    path = Path(path)
    command = _command(path / "_job.json")
    if command in _FOLDERS:
        return _FOLDERS[command].format(path=path)
    if command is not None:
        return (f"an incomplete shard set of {command} (its run was interrupted or is still running); rerun the "
                "same command to complete it")
    if _command(path / "_job" / "_job.json") == "sgv3d predict":
        state = "" if (path / "_finished.json").exists() else " (unfinished: rerun the same sgv3d predict)"
        return (f"a folder of KITTI prediction files written by sgv3d predict{state}, not a shard set; score it "
                f"with sgv3d eval --gt GT --pred {path}, or make pseudo-labels with ssdg pseudo-label SHARDS {path} OUT")
    if any((path / name).exists() for name in ("run.json", "checkpoints", "metrics.jsonl")):
        return (f"a training run of sgv3d train, not a shard set; its model is {path / 'checkpoints' / 'last.pt'} "
                "(sgv3d predict MODEL SHARDS OUT)")
    if (path / "steps.log").exists() and (path / "config.json").exists():
        return (f"a self-training folder of sgv3d selftrain, not a shard set; its shard sets are subfolders such as "
                f"{path / 'round-1' / 'composed'}")
    if (path / "label_2").is_dir() or (path / "training").is_dir():
        return f"a dataset in KITTI layout, not a shard set; import it first: ssdg import {path} OUT"
    return None
