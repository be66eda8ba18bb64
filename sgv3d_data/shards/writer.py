"""Writing one Parquet part file of a shard set, atomically, with a CRC-32 per data page.

Every page carries its checksum (``write_page_checksum``), and every reader of this
package opens parts with verification on (:func:`~sgv3d_data.shards.reader.open_part`), so a
flipped bit anywhere in a row's bytes (image included) stops the read that meets it,
naming the part (measured cost: ``docs/benchmarks.md``, Parquet page checksums).
"""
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
#: How every part file is written (``pq.write_table`` keywords).
PARQUET_WRITE_OPTIONS = dict(row_group_size=ROW_GROUP_SIZE, compression=_COMPRESSION,
                             use_dictionary=_DICTIONARY_COLUMNS, write_page_checksum=True)


def write_part(path: Path, samples: list[Sample], created_by: str) -> dict:
    """Write ``samples`` to the part file ``path`` (temp name + rename).

    Returns the file record used by the manifest:
    ``{"path": name, "rows", "sha256", "bytes", "kinds": {kind: n}, "cameras": {camera_id: n}}``.
    """
    path = Path(path)
    table = samples_to_table(samples, created_by)
    tmp = temp_path_for(path)
    try:
        pq.write_table(table, tmp, **PARQUET_WRITE_OPTIONS)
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
