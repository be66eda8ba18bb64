"""Read shard sets (schema version 1, ``docs/shard_schema.md``) with pyarrow only.

A shard set is a directory of ``part-*.parquet`` files plus ``_manifest.json``; a directory
without the manifest is an incomplete set and is refused, and so is a set whose listed part
is missing or differs from the manifest in byte size or row count (a truncated file). Rows are read one row group at a
time (the last one is kept), so random access over a set costs one row group per miss.
"""
from __future__ import annotations

import json
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sgv3d_det.errors import InputError

SUPPORTED_SCHEMA_VERSIONS = (1,)
_COLUMNS = ["sample_id", "camera_id", "kind", "image", "width", "height", "K", "cam_from_ground",
            "objects", "instance_mask"]


class ShardSetError(InputError):
    """A directory that is not a complete, readable shard set."""


def _open(path) -> pq.ParquetFile:
    """A part file with every data page's CRC-32 checked when read (the writer stores one per page)."""
    return pq.ParquetFile(path, page_checksum_verification=True)


@contextmanager
def _reading(path: Path):
    """pyarrow's errors while reading ``path`` -> one ShardSetError naming the part."""
    try:
        yield
    except (pa.ArrowException, OSError) as err:
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise ShardSetError(f"{path}: damaged part file ({first}); rerun the command that wrote the set") from None


def _check_part(path: Path, entry: dict) -> None:
    """Byte size and footer row count of a listed part as the manifest records them."""
    size = path.stat().st_size
    if "bytes" in entry and size != entry["bytes"]:
        raise ShardSetError(f"{path}: damaged part file ({size} bytes, the manifest says {entry['bytes']}); "
                            "rerun the command that wrote the set")
    with _reading(path):
        rows = pq.read_metadata(path).num_rows
    if "rows" in entry and rows != entry["rows"]:
        raise ShardSetError(f"{path}: damaged part file ({rows} rows, the manifest says {entry['rows']}); "
                            "rerun the command that wrote the set")


@dataclass
class ShardRow:
    """One decoded row.

    image (H, W, 3) uint8 RGB; K (3, 3) and cam_from_ground (4, 4) float64; boxes (N, 7)
    in G (geometric centre); categories list of N canonical names; instance_mask (H, W)
    uint16 (k = objects[k-1], 0 background) or None.
    """

    sample_id: str
    camera_id: str
    kind: str
    image: np.ndarray
    K: np.ndarray
    cam_from_ground: np.ndarray
    boxes: np.ndarray
    categories: list[str]
    instance_mask: np.ndarray | None


def shard_files(path) -> list[Path]:
    """The Parquet files of the shard set at ``path`` (checked against its manifest)."""
    path = Path(path)
    manifest_path = path / "_manifest.json"
    if not path.is_dir():
        raise ShardSetError(f"{path} is not a directory (a shard set is a directory of part-*.parquet files)")
    if not manifest_path.is_file():
        raise ShardSetError(f"{path}: incomplete shard set (no _manifest.json): its writer did not finish, or "
                            "this is not a shard set")
    manifest = json.loads(manifest_path.read_text())
    version = manifest.get("schema_version", 1)
    if int(version) not in SUPPORTED_SCHEMA_VERSIONS:
        raise ShardSetError(f"{path}: schema version {version} is not supported (this reader knows "
                            f"{SUPPORTED_SCHEMA_VERSIONS})")
    listed = manifest.get("files")
    if listed:
        names = [f if isinstance(f, str) else (f.get("name") or f.get("path") or f.get("file")) for f in listed]
        files = [path / Path(n).name for n in names]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise ShardSetError(f"{missing[0]}: part file listed in _manifest.json is missing; rerun the command "
                                "that wrote the set")
        for f, entry in zip(files, listed):
            if isinstance(entry, dict):
                _check_part(f, entry)
        return files
    return sorted(path.glob("part-*.parquet"))


def _decode_image(data: bytes, sample_id: str) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise ShardSetError(f"sample {sample_id}: image bytes do not decode")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _decode_mask(data: bytes | None, sample_id: str) -> np.ndarray | None:
    if data is None:
        return None
    mask = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if mask is None or mask.ndim != 2:
        raise ShardSetError(f"sample {sample_id}: instance_mask is not a single-channel PNG")
    return mask


def decode_row(rec: dict) -> ShardRow:
    """A row as a Python dict (pyarrow ``to_pylist``) -> :class:`ShardRow`."""
    sid = rec["sample_id"]
    image = _decode_image(rec["image"], sid)
    if image.shape[:2] != (rec["height"], rec["width"]):
        raise ShardSetError(f"sample {sid}: image is {image.shape[1]}x{image.shape[0]} but the row says "
                            f"{rec['width']}x{rec['height']}")
    objects = rec["objects"] or []
    boxes = np.array([[o[k] for k in ("x", "y", "z", "l", "w", "h", "yaw")] for o in objects],
                     np.float64).reshape(-1, 7)
    mask = _decode_mask(rec.get("instance_mask"), sid)
    if mask is not None and mask.shape != image.shape[:2]:
        raise ShardSetError(f"sample {sid}: instance_mask {mask.shape} does not match the image {image.shape[:2]}")
    return ShardRow(sid, rec["camera_id"], rec["kind"], image,
                    np.asarray(rec["K"], np.float64).reshape(3, 3),
                    np.asarray(rec["cam_from_ground"], np.float64).reshape(4, 4),
                    boxes, [o["category"] for o in objects], mask)


class ShardReader:
    """Random access to the rows of one or more shard sets."""

    def __init__(self, paths):
        if isinstance(paths, (str, Path)):
            paths = [paths]
        self._index: list[tuple[Path, int, int]] = []
        for path in paths:
            for f in shard_files(path):
                with _reading(f):
                    meta = _open(f).metadata
                for g in range(meta.num_row_groups):
                    self._index += [(f, g, r) for r in range(meta.row_group(g).num_rows)]
        if not self._index:
            raise ShardSetError(f"no rows in {[str(p) for p in paths]}")
        self._cached_key = None
        self._cached_rows: list[dict] = []

    def __len__(self) -> int:
        return len(self._index)

    def record(self, n: int) -> dict:
        """Row ``n`` as an undecoded dict."""
        f, g, r = self._index[n]
        if self._cached_key != (f, g):
            with _reading(f):
                pf = _open(f)
                cols = [c for c in _COLUMNS if c in pf.schema_arrow.names]
                self._cached_rows = pf.read_row_group(g, columns=cols).to_pylist()
            self._cached_key = (f, g)
        return self._cached_rows[r]

    def __getitem__(self, n: int) -> ShardRow:
        return decode_row(self.record(n))
