"""Shard sets: Parquet files of image rows plus a manifest (``docs/shard_schema.md``)."""
from sgv3d_data.shards.reader import ShardSet, ShardSetError, read_samples
from sgv3d_data.shards.schema import (
    MANIFEST_NAME,
    METADATA_COLUMNS,
    REJECTED_NAME,
    SCHEMA,
    SCHEMA_VERSION,
    part_file_name,
)

__all__ = [
    "MANIFEST_NAME",
    "METADATA_COLUMNS",
    "REJECTED_NAME",
    "SCHEMA",
    "SCHEMA_VERSION",
    "ShardSet",
    "ShardSetError",
    "part_file_name",
    "read_samples",
]
