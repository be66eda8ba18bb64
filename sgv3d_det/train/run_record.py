"""``RUN/run.json``: what a training run was started with, so that ``--resume`` can tell the truth.

Written (atomically) when a run starts, before its first step:

    {"format": "sgv3d_det.run/1", "config": <DetectorConfig as plain data>,
     "data": [{"path": <shard set as given>, "manifest_sha256": <sha256 of its _manifest.json>}, ...]}

``--resume`` uses it twice: a run interrupted before its first checkpoint restarts with
the recorded config (there is nothing to continue), and a run resumed on other data (a
shard set whose manifest differs, or another number of sets) is refused. The manifest
lists every part's SHA-256, so its hash names the data, not the folder: a set moved
elsewhere is the same data, a set rewritten with other rows is not.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from sgv3d_det.config import DetectorConfig, config_from_dict, config_to_dict
from sgv3d_det.errors import InputError
from sgv3d_det.train.checkpoint import last_checkpoint, read_checkpoint, stored_config

RUN_FORMAT = "sgv3d_det.run/1"
RUN_RECORD = "run.json"
_MANIFEST = "_manifest.json"


class RunMismatchError(InputError):
    """``--resume`` on a run that was started on other data."""


def data_identity(shards) -> list[dict]:
    """``[{"path", "manifest_sha256"}]`` of the shard sets ``shards`` (each must have a manifest)."""
    return [{"path": str(s), "manifest_sha256": hashlib.sha256((Path(s) / _MANIFEST).read_bytes()).hexdigest()}
            for s in shards]


def write_run_record(run, config: DetectorConfig, shards) -> None:
    """Write ``RUN/run.json`` for a run of ``config`` on ``shards`` (temporary name, then rename)."""
    path = Path(run) / RUN_RECORD
    record = {"format": RUN_FORMAT, "config": config_to_dict(config), "data": data_identity(shards)}
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_run_record(run) -> dict | None:
    """The run's record, or None when it has none (a run of an earlier version)."""
    path = Path(run) / RUN_RECORD
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    return record if record.get("format") == RUN_FORMAT else None


def recorded_config(record: dict) -> DetectorConfig:
    """The config a run was started with."""
    return config_from_dict(record["config"])


def run_config(run) -> DetectorConfig:
    """The config of the run ``run``: its last checkpoint's, else the one it was started with.

    Raises CheckpointError when it has neither (nothing was ever started there).
    """
    checkpoint = last_checkpoint(run)
    record = read_run_record(run)
    if checkpoint.is_file() or record is None:
        return stored_config(read_checkpoint(checkpoint), checkpoint)
    return recorded_config(record)


def check_same_data(run, record: dict, shards) -> None:
    """Raise RunMismatchError when ``shards`` are not the data ``record`` was started on."""
    was, now = record["data"], data_identity(shards)
    if [d["manifest_sha256"] for d in was] == [d["manifest_sha256"] for d in now]:
        return
    trained = ", ".join(d["path"] for d in was)
    given = ", ".join(d["path"] for d in now)
    raise RunMismatchError(
        f"{run} was trained on {trained}, not on {given} (the shard sets' manifests differ); --resume continues a "
        "run on its own data: give the same shard sets, or start a new run (another --out, or --overwrite)")
