"""Reading rows for the pipeline steps: where rows are, one row, its decoded arrays, backgrounds.

* Planning: work items must be built deterministically from the inputs without decoding
  images; :func:`row_index` reads only a few small columns into :class:`RowLocation` items.
* Working: :func:`read_row` reads the one row group holding a row and keeps the last
  two groups cached (per process); ``decoded_image`` / ``decoded_instance_mask`` /
  ``decoded_valid_mask`` decode its arrays and check them against the row.
* :class:`BackgroundRows`: the ``kind=background`` rows of a set, one per camera,
  located when planning and read (memoised) when an item needs one.

Every problem with the input raises :class:`~sgv3d_data.errors.DataError`.
"""
from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from sgv3d_data.errors import DataError
from sgv3d_data.imageio import decode_instance_mask, decode_rgb, decode_valid_mask
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet, open_part, reading_part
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
        with reading_part(path):
            pf = open_part(path)
        for g in range(pf.num_row_groups):
            with reading_part(path):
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
    with reading_part(file):
        return open_part(file).read_row_group(group)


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


class Memo:
    """A small per-process memo of the last ``capacity`` values computed for a key (not configuration).

    >>> memo = Memo(capacity=2)
    >>> [memo.get(k, lambda: k * 10) for k in (1, 2, 1, 3)], sorted(memo.values)
    ([10, 20, 10, 30], [1, 3])
    """

    def __init__(self, capacity: int = 16):
        self.capacity = capacity
        self.values: OrderedDict = OrderedDict()

    def get(self, key, compute: Callable[[], object]):
        """The value for ``key``, computed by ``compute()`` when it is not held."""
        if key in self.values:
            self.values.move_to_end(key)
        else:
            self.values[key] = compute()
            if len(self.values) > self.capacity:
                self.values.popitem(last=False)
        return self.values[key]


@dataclass(frozen=True)
class BackgroundRows(Mapping):
    """The background rows of a shard set, one per camera: located for planning, read for work.

    A mapping ``{camera_id: RowLocation}`` (width, height, camera height, sample id: what
    plans need, no image read); :meth:`row` reads one camera's :class:`Sample` when an
    item needs it (memoised per process). Picklable and small, so it travels with a
    step's per-item work to any worker, however many cameras the set holds.

    Attributes:
        path: the background shard set.
        locations: ``{camera_id: location of its background row}``.
    """

    path: str
    locations: dict[str, RowLocation]
    rows: Memo = field(default_factory=lambda: Memo(capacity=64), compare=False, repr=False)

    @staticmethod
    def open(path) -> "BackgroundRows":
        """Index the ``kind=background`` rows of ``path``.

        Raises DataError when a row is not a background or a camera has two backgrounds.
        """
        locations: dict[str, RowLocation] = {}
        for loc in row_index(ShardSet(path)):
            if loc.kind != "background":
                raise DataError(f"{path}: row {loc.sample_id!r} is kind={loc.kind!r}, expected background rows")
            if loc.camera_id in locations:
                raise DataError(f"{path}: camera {loc.camera_id!r} has two backgrounds "
                                f"({locations[loc.camera_id].sample_id!r}, {loc.sample_id!r})")
            locations[loc.camera_id] = loc
        return BackgroundRows(str(path), locations)

    def __getitem__(self, camera_id: str) -> RowLocation:
        return self.locations[camera_id]

    def __iter__(self):
        return iter(self.locations)

    def __len__(self) -> int:
        return len(self.locations)

    def row(self, camera_id: str) -> Sample:
        """The background :class:`Sample` of ``camera_id``."""
        return self.rows.get(camera_id, lambda: read_row(self.locations[camera_id]))
