"""Reading shard sets: refuse incomplete ones, iterate samples one row group at a time."""
from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq

from sgv3d_data.errors import DataError
from sgv3d_data.sample import Sample
from sgv3d_data.shards.schema import MANIFEST_NAME, SCHEMA_VERSION, sample_from_row


class ShardSetError(DataError):
    """A directory that is not a complete shard set of a schema version this code reads."""


class ShardSet:
    """A complete shard set on disk.

    >>> # ShardSet("out/labeled").manifest["total_rows"]  # doctest: +SKIP
    """

    def __init__(self, path):
        self.path = Path(path)
        manifest_path = self.path / MANIFEST_NAME
        if not self.path.is_dir():
            raise ShardSetError(f"{self.path}: not a directory")
        if not manifest_path.exists():
            raise ShardSetError(
                f"{self.path}: incomplete shard set (no {MANIFEST_NAME}); the run that writes it was "
                "interrupted or is still running; rerun it with the same arguments to complete it"
            )
        self.manifest = json.loads(manifest_path.read_text())
        if self.manifest.get("schema_version") != SCHEMA_VERSION:
            raise ShardSetError(
                f"{self.path}: schema version {self.manifest.get('schema_version')}, this code reads {SCHEMA_VERSION}"
            )
        missing = [f["path"] for f in self.manifest["files"] if not (self.path / f["path"]).exists()]
        if missing:
            raise ShardSetError(f"{self.path}: manifest lists missing files {missing[:3]}")

    @property
    def files(self) -> list[Path]:
        return [self.path / f["path"] for f in self.manifest["files"]]

    def __len__(self) -> int:
        return int(self.manifest["total_rows"])

    def iter_samples(self, columns: list[str] | None = None) -> Iterator[Sample]:
        """Yield samples in manifest order, reading one row group at a time.

        ``columns=METADATA_COLUMNS`` skips the encoded images and masks (fast, for labels).
        """
        for path in self.files:
            pf = pq.ParquetFile(path)
            for g in range(pf.num_row_groups):
                for row in pf.read_row_group(g, columns=columns).to_pylist():
                    yield sample_from_row(row)

    def __iter__(self) -> Iterator[Sample]:
        return self.iter_samples()

    def sample_index(self) -> list[tuple[str, str, str]]:
        """(sample_id, camera_id, kind) of every row, without reading images."""
        out = []
        for path in self.files:
            table = pq.read_table(path, columns=["sample_id", "camera_id", "kind"])
            out += list(zip(*(table.column(c).to_pylist() for c in ("sample_id", "camera_id", "kind"))))
        return out


def read_samples(*paths) -> Iterator[Sample]:
    """Every sample of one or more shard sets, in order."""
    for p in paths:
        yield from ShardSet(p)
