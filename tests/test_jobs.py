"""The shared job runner: rejects, resume, pieces, workers, overwrite protection."""
from __future__ import annotations

import json
import pickle
from dataclasses import dataclass

import numpy as np
import pyarrow.parquet as pq
import pytest

from sgv3d_data.errors import DataError
from sgv3d_data.jobs import JobOptions, OutputExistsError, Rejected, run_shard_job
from sgv3d_data.shards import MANIFEST_NAME, REJECTED_NAME, ShardSet, ShardSetError
from tests.shard_fixtures import roadside_sample


def _content(out):
    """Rows of a shard set as comparable tuples (independent of file names)."""
    return sorted((s.sample_id, s.image, tuple(s.objects.boxes.ravel())) for s in ShardSet(out))


@dataclass(frozen=True)
class ToyWork:
    """Per-item work at module level (picklable): item ``bad`` is rejected, ``bug`` is a bug."""

    bad: str = "s004"
    bug: str = ""

    def __call__(self, item, ctx):
        if item == self.bad:
            raise Rejected(where=f"images/{item}.png", reason="corrupt PNG")
        if item == self.bug:
            np.zeros(3).reshape(2, 2)  # a NumPy ValueError: a bug, not an input problem
        if item == "s008" and self.bad == "none":
            raise DataError("label file has NaN")  # any DataError rejects its item
        sample = roadside_sample(item, categories=("car", "truck", "pedestrian")[: 1 + ctx.index % 3])
        sample.provenance = {"draw": int(ctx.rng.integers(1 << 30))}
        return [sample]


@pytest.fixture
def job():
    return [f"s{i:03d}" for i in range(10)], ToyWork()


def test_run_writes_set_with_rejects(tmp_path, job):
    items, process = job
    result = run_shard_job(tmp_path / "o", items, process, options=JobOptions(items_per_part=3, progress=False),
                           command="test", arguments={"a": 1})
    assert result.exit_code == 1 and result.rows == 9 and result.complete
    rejected = [json.loads(line) for line in (tmp_path / "o" / REJECTED_NAME).read_text().splitlines()]
    assert rejected == [{"item": "s004", "where": "images/s004.png", "reason": "corrupt PNG"}]
    manifest = json.loads((tmp_path / "o" / MANIFEST_NAME).read_text())
    assert manifest["total_rows"] == 9 and manifest["rejected"] == 1 and manifest["rows_per_kind"] == {"labeled": 9}
    assert [f["path"] for f in manifest["files"]] == [f"part-00000-{c:05d}.parquet" for c in range(4)]
    assert pq.ParquetFile(tmp_path / "o" / manifest["files"][0]["path"]).metadata.num_rows == 3


def test_pieces_and_workers_give_the_same_rows(tmp_path, job):
    items, process = job
    run_shard_job(tmp_path / "one", items, process, options=JobOptions(items_per_part=2, progress=False),
                  command="test", arguments={})
    for index in range(3):
        piece = run_shard_job(tmp_path / "split", items, process, command="test", arguments={},
                              options=JobOptions(items_per_part=2, num_shards=3, shard_index=index, progress=False))
        assert piece.complete == (index == 2)
    assert pickle.loads(pickle.dumps(process)) == process  # the local engine's workers start with spawn
    run_shard_job(tmp_path / "workers", items, process, options=JobOptions(items_per_part=2, workers=2, progress=False),
                  command="test", arguments={})
    assert _content(tmp_path / "one") == _content(tmp_path / "split") == _content(tmp_path / "workers")
    provenance = {s.sample_id: s.provenance for s in ShardSet(tmp_path / "one")}
    assert provenance == {s.sample_id: s.provenance for s in ShardSet(tmp_path / "workers")}


def test_a_data_error_rejects_its_item_but_a_numpy_value_error_is_a_bug(tmp_path, job):
    items, _ = job
    opts = JobOptions(items_per_part=3, progress=False)
    result = run_shard_job(tmp_path / "d", items, ToyWork(bad="none"), options=opts, command="test", arguments={})
    assert result.rejected == [{"item": "s008", "where": "s008", "reason": "DataError: label file has NaN"}]
    with pytest.raises(ValueError, match="reshape"):
        run_shard_job(tmp_path / "b", items, ToyWork(bug="s005"), options=opts, command="test", arguments={})
    with pytest.raises(ValueError, match="reshape"):  # also from a worker process
        run_shard_job(tmp_path / "c", items, ToyWork(bug="s005"), command="test", arguments={},
                      options=JobOptions(items_per_part=3, workers=2, progress=False))
    assert not (tmp_path / "b" / MANIFEST_NAME).exists() and not (tmp_path / "c" / MANIFEST_NAME).exists()


def test_interrupted_run_resumes_to_the_same_result(tmp_path, job):
    items, process = job
    calls = []

    def flaky(item, ctx):  # a closure is fine for the in-process engine (one worker)
        calls.append(item)
        if item == "s007" and len(calls) < 10:
            raise KeyboardInterrupt  # the user pressed Ctrl-C halfway
        return process(item, ctx)

    opts = JobOptions(items_per_part=3, progress=False)
    with pytest.raises(KeyboardInterrupt):
        run_shard_job(tmp_path / "o", items, flaky, options=opts, command="test", arguments={})
    with pytest.raises(ShardSetError, match="incomplete"):
        ShardSet(tmp_path / "o")
    result = run_shard_job(tmp_path / "o", items, flaky, options=opts, command="test", arguments={})
    assert result.complete and result.chunks_resumed == 2
    run_shard_job(tmp_path / "ref", items, process, options=opts, command="test", arguments={})
    assert _content(tmp_path / "o") == _content(tmp_path / "ref")


def test_existing_output_needs_overwrite(tmp_path, job):
    items, process = job
    opts = JobOptions(progress=False)
    run_shard_job(tmp_path / "o", items, process, options=opts, command="test", arguments={"t": 1})
    with pytest.raises(OutputExistsError, match="--overwrite"):
        run_shard_job(tmp_path / "o", items, process, options=opts, command="test", arguments={"t": 2})
    (tmp_path / "other").mkdir()
    with pytest.raises(OutputExistsError):
        run_shard_job(tmp_path / "other", items, process, options=opts, command="test", arguments={})
    again = run_shard_job(tmp_path / "o", items, process, options=JobOptions(overwrite=True, progress=False),
                          command="test", arguments={"t": 2})
    assert again.complete and again.rows == 9
