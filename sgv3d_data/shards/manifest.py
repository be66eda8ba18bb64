"""``_manifest.json``: the file list with row counts and checksums, written last.

A shard set without a manifest is incomplete (a run was interrupted, or is still
running); readers refuse it.
"""
from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path

from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.shards.schema import MANIFEST_NAME, SCHEMA_VERSION


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def build_manifest(files: list[dict], *, command: str, arguments: dict, rejected: int) -> dict:
    """Manifest content from per-file records ``{"path", "rows", "sha256", "bytes", "kinds", "cameras"}``.

    Each listed file keeps ``path``, ``rows``, ``sha256`` and ``bytes`` (its size): readers
    check presence, size and row count when they open a set, ``ssdg inspect --verify``
    the checksums.
    """
    kinds, cameras = Counter(), Counter()
    for f in files:
        kinds.update(f["kinds"])
        cameras.update(f["cameras"])
    return {
        "schema_version": SCHEMA_VERSION,
        "files": [{"path": f["path"], "rows": f["rows"], "sha256": f["sha256"], "bytes": f["bytes"]} for f in files],
        "total_rows": sum(f["rows"] for f in files),
        "rows_per_kind": dict(sorted(kinds.items())),
        "rows_per_camera": dict(sorted(cameras.items())),
        "command": command,
        "arguments": arguments,
        "rejected": rejected,
    }


def write_manifest(out: Path, manifest: dict) -> None:
    """Write ``out/_manifest.json`` atomically."""
    write_text_atomic(Path(out) / MANIFEST_NAME, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
