"""Reading shard sets: refuse incomplete or damaged ones, iterate samples one row group at a time.

Opening a set checks what is cheap: the manifest, and for every part file listed in it
that it exists, has the byte size the manifest records and a readable Parquet footer
with the recorded row count (a truncated or replaced part fails here, named).
Every data page is read with its CRC-32 checked (:func:`open_part`; the writer stores
one per page), so a flipped bit in any row that is read, image bytes included, raises
ShardSetError naming the part. :meth:`ShardSet.verify` also compares every part's
SHA-256 with the manifest (the footer and every page, whether read or not); it reads
every byte, so only ``ssdg inspect --verify`` runs it.
"""
from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from sgv3d_data.errors import DataError
from sgv3d_data.sample import Sample
from sgv3d_data.shards.folder_kinds import folder_kind
from sgv3d_data.shards.manifest import sha256_of
from sgv3d_data.shards.schema import MANIFEST_NAME, SCHEMA_VERSION, sample_from_row


class ShardSetError(DataError):
    """A directory that is not a complete, undamaged shard set of a schema version this code reads."""


_RERUN = "rerun the command that wrote the set"


@contextmanager
def reading_part(path: Path):
    """Turn pyarrow's errors while reading ``path`` into one ShardSetError naming the part."""
    try:
        yield
    except (pa.ArrowException, OSError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ShardSetError(f"{path}: damaged part file ({first}); {_RERUN}") from None


def open_part(path) -> pq.ParquetFile:
    """A part file opened for reading with every data page's checksum verified."""
    return pq.ParquetFile(path, page_checksum_verification=True)


def read_part_table(path, columns: list[str] | None = None) -> pa.Table:
    """``columns`` of a whole part file, pages checksum-verified (:func:`open_part`)."""
    return open_part(path).read(columns=columns)


def check_part(path: Path, entry: dict) -> None:
    """The cheap checks of one listed part: present, byte size and footer row count as recorded."""
    if not path.is_file():
        raise ShardSetError(f"{path}: part file listed in {MANIFEST_NAME} is missing; {_RERUN}")
    size = path.stat().st_size
    if "bytes" in entry and size != entry["bytes"]:
        raise ShardSetError(f"{path}: damaged part file ({size} bytes, the manifest says {entry['bytes']}); {_RERUN}")
    with reading_part(path):
        rows = pq.read_metadata(path).num_rows
    if rows != entry["rows"]:
        raise ShardSetError(f"{path}: damaged part file ({rows} rows, the manifest says {entry['rows']}); {_RERUN}")


class ShardSet:
    """A complete shard set on disk.

    >>> # ShardSet("out/labeled").manifest["total_rows"]  # doctest: +SKIP
    """

    def __init__(self, path, manifest: dict | None = None):
        """Open the set at ``path``; ``manifest`` (if given) is used instead of its
        ``_manifest.json`` (e.g. the parts an unfinished job has finished, ``jobs.finished_so_far``)."""
        self.path = Path(path)
        manifest_path = self.path / MANIFEST_NAME
        if not self.path.is_dir():
            raise ShardSetError(f"{self.path}: not a directory")
        if manifest is not None:
            self.manifest = manifest
        elif not manifest_path.exists():
            kind = folder_kind(self.path)
            if kind is not None:
                raise ShardSetError(f"{self.path}: {kind}")
            raise ShardSetError(
                f"{self.path}: no {MANIFEST_NAME}: an incomplete shard set (its run was interrupted or is still "
                "running: rerun it with the same arguments to complete it), or not a shard set at all (ssdg import "
                "and the other ssdg steps write them)"
            )
        else:
            try:
                self.manifest = json.loads(manifest_path.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError) as err:
                raise ShardSetError(f"{manifest_path}: not a shard-set manifest ({type(err).__name__}: {err})") from None
        try:
            entries = self.manifest["files"]
        except (KeyError, TypeError) as err:
            raise ShardSetError(f"{manifest_path}: not a shard-set manifest ({type(err).__name__}: {err})") from None
        if self.manifest.get("schema_version") != SCHEMA_VERSION:
            raise ShardSetError(
                f"{self.path}: schema version {self.manifest.get('schema_version')}, this code reads {SCHEMA_VERSION}"
            )
        for entry in entries:
            check_part(self.path / entry["path"], entry)

    @property
    def files(self) -> list[Path]:
        return [self.path / f["path"] for f in self.manifest["files"]]

    def verify(self) -> list[str]:
        """One line per part whose SHA-256 differs from the manifest's (empty: all intact)."""
        return [f"{self.path / f['path']}: damaged part file (sha256 differs from {MANIFEST_NAME}); {_RERUN}"
                for f in self.manifest["files"] if sha256_of(self.path / f["path"]) != f["sha256"]]

    def __len__(self) -> int:
        return int(self.manifest["total_rows"])

    def num_objects(self) -> int:
        """Objects over every row (reads only the ``objects`` column)."""
        total = 0
        for path in self.files:
            with reading_part(path):
                column = read_part_table(path, columns=["objects"])["objects"]
            total += int(pc.sum(pc.list_value_length(column)).as_py() or 0)
        return total

    def iter_samples(self, columns: list[str] | None = None) -> Iterator[Sample]:
        """Yield samples in manifest order, reading one row group at a time.

        ``columns=METADATA_COLUMNS`` skips the encoded images and masks (fast, for labels).
        """
        for path in self.files:
            with reading_part(path):
                pf = open_part(path)
            for g in range(pf.num_row_groups):
                with reading_part(path):
                    rows = pf.read_row_group(g, columns=columns).to_pylist()
                for row in rows:
                    yield sample_from_row(row)

    def __iter__(self) -> Iterator[Sample]:
        return self.iter_samples()

    def sample_index(self) -> list[tuple[str, str, str]]:
        """(sample_id, camera_id, kind) of every row, without reading images."""
        out = []
        for path in self.files:
            with reading_part(path):
                table = read_part_table(path, columns=["sample_id", "camera_id", "kind"])
            out += list(zip(*(table.column(c).to_pylist() for c in ("sample_id", "camera_id", "kind"))))
        return out


def read_samples(*paths) -> Iterator[Sample]:
    """Every sample of one or more shard sets, in order."""
    for p in paths:
        yield from ShardSet(p)
