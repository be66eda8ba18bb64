"""Random access to shard rows by location, for steps whose work items are rows.

Work items must be built deterministically from the inputs without decoding images;
:func:`row_index` reads only a few small columns. :func:`read_row` reads the one row
group holding a row and keeps the last two groups cached (per process).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import sample_from_row


@dataclass(frozen=True)
class RowLocation:
    """Where one row lives, with the fields the steps plan their work from.

    Attributes:
        file: path of its Parquet part file (str, so items stay JSON-able and picklable).
        group: row-group index in that file.
        row: row index within the group.
        sample_id, camera_id, kind: the row's identity.
        width, height: image size in pixels.
        camera_height: metres.
        has_instance_mask: whether the row stores an instance mask.
        num_objects: number of objects (labels) of the row.
    """

    file: str
    group: int
    row: int
    sample_id: str
    camera_id: str
    kind: str
    width: int
    height: int
    camera_height: float
    has_instance_mask: bool
    num_objects: int


_INDEX_COLUMNS = ["sample_id", "camera_id", "kind", "width", "height", "camera_height"]


def row_index(shards: ShardSet) -> list[RowLocation]:
    """Every row of ``shards`` in manifest order, without reading images."""
    out = []
    for path in shards.files:
        pf = pq.ParquetFile(path)
        for g in range(pf.num_row_groups):
            table = pf.read_row_group(g, columns=_INDEX_COLUMNS + ["instance_mask", "objects"])
            has_mask = pc.invert(pc.is_null(table.column("instance_mask"))).to_pylist()
            num_objects = pc.fill_null(pc.list_value_length(table.column("objects")), 0).to_pylist()
            cols = [table.column(c).to_pylist() for c in _INDEX_COLUMNS]
            for r, values in enumerate(zip(*cols, has_mask, num_objects)):
                sid, cam, kind, w, h, ch, m, n = values
                out.append(RowLocation(str(path), g, r, sid, cam, kind, int(w), int(h), float(ch), bool(m), int(n)))
    return out


@lru_cache(maxsize=2)
def _row_group(file: str, group: int) -> pa.Table:
    return pq.ParquetFile(file).read_row_group(group)


def read_row(location: RowLocation) -> Sample:
    """The :class:`Sample` at ``location``."""
    return sample_from_row(_row_group(location.file, location.group).slice(location.row, 1).to_pylist()[0])
