"""Reading rows for the pipeline steps: where rows are, one row, its decoded arrays, backgrounds.

* Planning: work items must be built deterministically from the inputs without decoding
  images; :func:`row_index` reads only a few small columns into :class:`RowLocation` items.
* Working: :func:`read_row` reads the one row group holding a row and keeps the last
  two groups cached (per process); ``decoded_image`` / ``decoded_instance_mask`` /
  ``decoded_valid_mask`` decode its arrays and check them against the row.
* :func:`load_backgrounds`: the ``kind=background`` rows of a set, one per camera.

Every problem with the input raises :class:`~sgv3d_data.errors.DataError`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from sgv3d_data.errors import DataError
from sgv3d_data.imageio import decode_instance_mask, decode_rgb, decode_valid_mask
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


_INDEX_COLUMNS = ["sample_id", "camera_id", "kind", "width", "height", "camera_height"]


def row_index(shards: ShardSet) -> list[RowLocation]:
    """Every row of ``shards`` in manifest order, without reading images."""
    out = []
    for path in shards.files:
        pf = pq.ParquetFile(path)
        for g in range(pf.num_row_groups):
            table = pf.read_row_group(g, columns=_INDEX_COLUMNS + ["instance_mask"])
            has_mask = pc.invert(pc.is_null(table.column("instance_mask"))).to_pylist()
            cols = [table.column(c).to_pylist() for c in _INDEX_COLUMNS]
            for r, values in enumerate(zip(*cols, has_mask)):
                sid, cam, kind, w, h, ch, m = values
                out.append(RowLocation(str(path), g, r, sid, cam, kind, int(w), int(h), float(ch), bool(m)))
    return out


@lru_cache(maxsize=2)
def _row_group(file: str, group: int) -> pa.Table:
    return pq.ParquetFile(file).read_row_group(group)


def read_row(location: RowLocation) -> Sample:
    """The :class:`Sample` at ``location``."""
    return sample_from_row(_row_group(location.file, location.group).slice(location.row, 1).to_pylist()[0])


def decoded_image(sample: Sample) -> np.ndarray:
    """(H, W, 3) uint8 RGB of ``sample``; raises DataError when its size disagrees with the row."""
    image = decode_rgb(sample.image)
    if image.shape[:2] != (sample.height, sample.width):
        raise DataError(
            f"image is {image.shape[1]}x{image.shape[0]} but the row says {sample.width}x{sample.height}"
        )
    return image


def decoded_instance_mask(sample: Sample) -> np.ndarray | None:
    """(H, W) uint16 instance ids of ``sample`` or None; ids beyond its objects raise DataError."""
    if sample.instance_mask is None:
        return None
    mask = decode_instance_mask(sample.instance_mask)
    if mask.shape != (sample.height, sample.width):
        raise DataError(f"instance mask is {mask.shape[::-1]} but the image is {sample.width}x{sample.height}")
    if int(mask.max(initial=0)) > len(sample.objects):
        raise DataError(f"instance mask has id {int(mask.max())} but the row has {len(sample.objects)} objects")
    return mask


def decoded_valid_mask(sample: Sample) -> np.ndarray:
    """(H, W) bool real-content pixels of ``sample`` (all True when the row stores none)."""
    if sample.valid_mask is None:
        return np.ones((sample.height, sample.width), bool)
    mask = decode_valid_mask(sample.valid_mask)
    if mask.shape != (sample.height, sample.width):
        raise DataError(f"valid mask is {mask.shape[::-1]} but the image is {sample.width}x{sample.height}")
    return mask


def load_backgrounds(path) -> dict[str, Sample]:
    """``{camera_id: background row}`` of a shard set of ``kind=background`` rows.

    Raises DataError when a row is not a background or a camera has two backgrounds.
    """
    out: dict[str, Sample] = {}
    for sample in ShardSet(path):
        if sample.kind != "background":
            raise DataError(f"{path}: row {sample.sample_id!r} is kind={sample.kind!r}, expected background rows")
        if sample.camera_id in out:
            raise DataError(f"{path}: camera {sample.camera_id!r} has two backgrounds "
                            f"({out[sample.camera_id].sample_id!r}, {sample.sample_id!r})")
        out[sample.camera_id] = sample
    return out
