"""Writing one Parquet part file of a shard set, atomically."""
from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import pyarrow.parquet as pq

from sgv3d_data.atomic import temp_path_for
from sgv3d_data.sample import Sample
from sgv3d_data.shards.manifest import sha256_of
from sgv3d_data.shards.schema import ROW_GROUP_SIZE, SCHEMA, samples_to_table


# Encoded images and masks are already compressed: zstd on them costs time and saves nothing.
_COMPRESSION = {name: ("none" if name in ("image", "instance_mask", "valid_mask") else "zstd")
                for name in SCHEMA.names}
_DICTIONARY_COLUMNS = [name for name in ("camera_id", "kind", "split", "image_format") if name in SCHEMA.names]


def write_part(path: Path, samples: list[Sample], created_by: str) -> dict:
    """Write ``samples`` to the part file ``path`` (temp name + rename).

    Returns the file record used by the manifest:
    ``{"path": name, "rows", "sha256", "bytes", "kinds": {kind: n}, "cameras": {camera_id: n}}``.
    """
    path = Path(path)
    table = samples_to_table(samples, created_by)
    tmp = temp_path_for(path)
    try:
        pq.write_table(table, tmp, row_group_size=ROW_GROUP_SIZE, compression=_COMPRESSION,
                       use_dictionary=_DICTIONARY_COLUMNS)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return {
        "path": path.name,
        "rows": len(samples),
        "sha256": sha256_of(path),
        "bytes": path.stat().st_size,
        "kinds": dict(Counter(s.kind for s in samples)),
        "cameras": dict(Counter(s.camera_id for s in samples)),
    }
