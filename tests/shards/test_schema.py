"""Shard sets satisfy docs/shard_schema.md to the letter, checked with plain pyarrow (no project reader)."""
from __future__ import annotations

import hashlib
import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from sgv3d_data.shards import ShardSet, ShardSetError
from tests.shard_fixtures import mixed_samples, write_shard_set

EXPECTED = {
    "sample_id": pa.string(), "camera_id": pa.string(), "kind": pa.string(), "split": pa.string(),
    "image": pa.binary(), "image_format": pa.string(), "width": pa.int32(), "height": pa.int32(),
    "K": pa.list_(pa.float64(), 9), "cam_from_ground": pa.list_(pa.float64(), 16), "camera_height": pa.float64(),
    "instance_mask": pa.binary(), "valid_mask": pa.binary(), "provenance": pa.string(),
}
OBJECT_FIELDS = {
    "category": pa.string(), "source_category": pa.string(), **{k: pa.float32() for k in "xyzlwh"},
    "yaw": pa.float32(), "score": pa.float32(), "box2d": pa.list_(pa.float32(), 4), "truncated": pa.float32(),
    "occluded": pa.int8(), "origin": pa.string(),
}


@pytest.fixture
def shard_dir(tmp_path):
    samples = mixed_samples()
    write_shard_set(tmp_path / "set", samples, command="test")
    return tmp_path / "set", samples


def test_columns_types_and_metadata(shard_dir):
    out, samples = shard_dir
    files = sorted(out.glob("part-*.parquet"))
    assert files and all(len(f.stem.split("-")) == 3 for f in files)
    schema = pq.read_schema(files[0])
    for name, typ in EXPECTED.items():
        assert schema.field(name).type == typ, name
    objects = schema.field("objects").type
    assert isinstance(objects, pa.ListType)
    assert {f.name: f.type for f in objects.value_type} == OBJECT_FIELDS
    assert set(schema.names) == set(EXPECTED) | {"objects"}
    meta = schema.metadata
    assert meta[b"sgv3d.schema_version"] == b"1"
    assert json.loads(meta[b"sgv3d.categories"])[0] == "car"
    assert b"OpenCV" in meta[b"sgv3d.conventions"] and meta[b"sgv3d.created_by"].startswith(b"sgv3d ")
    assert pq.ParquetFile(files[0]).metadata.row_group(0).num_rows <= 128


def test_values_follow_the_contract(shard_dir):
    out, samples = shard_dir
    table = pq.read_table(out)
    rows = {r["sample_id"]: r for r in table.to_pylist()}
    for s in samples:
        row = rows[s.sample_id]
        np.testing.assert_allclose(np.reshape(row["cam_from_ground"], (4, 4)), s.cam_from_ground)
        T = np.reshape(row["cam_from_ground"], (4, 4))
        assert row["camera_height"] == pytest.approx(-(T[:3, :3].T @ T[:3, 3])[2])  # height implied by the pose
        assert row["kind"] in ("labeled", "unlabeled", "pseudo", "background", "rectified", "composed")
        assert row["image_format"] in ("jpeg", "png")
        json.loads(row["provenance"])
        for obj in row["objects"]:
            assert 0.0 <= obj["truncated"] <= 1.0 and obj["occluded"] in (0, 1, 2)
        if row["instance_mask"] is not None:
            assert row["instance_mask"][:8] == b"\x89PNG\r\n\x1a\n"


def test_manifest_lists_files_with_rows_and_checksums(shard_dir):
    out, samples = shard_dir
    manifest = json.loads((out / "_manifest.json").read_text())
    assert manifest["schema_version"] == 1 and manifest["total_rows"] == len(samples)
    for f in manifest["files"]:
        assert hashlib.sha256((out / f["path"]).read_bytes()).hexdigest() == f["sha256"]
        assert pq.ParquetFile(out / f["path"]).metadata.num_rows == f["rows"]
    assert sum(manifest["rows_per_kind"].values()) == len(samples)
    assert sum(manifest["rows_per_camera"].values()) == len(samples)
    assert {"command", "arguments", "rejected"} <= set(manifest)


def test_reader_refuses_incomplete_set(shard_dir):
    out, _ = shard_dir
    (out / "_manifest.json").unlink()
    with pytest.raises(ShardSetError, match="incomplete shard set"):
        ShardSet(out)
