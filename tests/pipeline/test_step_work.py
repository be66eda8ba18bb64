"""Every step's per-item work is a picklable object: a copy does what the original does,
and a step runs in ``spawn``-started worker processes with the same result."""
from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from sgv3d_data.errors import DataError
from sgv3d_data.jobs import ItemContext, JobOptions
from sgv3d_data.pipeline.background import BackgroundConfig
from sgv3d_data.pipeline.background_step import BackgroundWork, CameraFrames
from sgv3d_data.pipeline.compose import ComposeConfig
from sgv3d_data.pipeline.compose_step import ComposeItem, ComposeWork
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig
from sgv3d_data.pipeline.pseudo_label_step import Predictions, PseudoItem, PseudoLabelWork
from sgv3d_data.pipeline.rectify import RectifyConfig
from sgv3d_data.pipeline.rectify_step import RectifyWork
from sgv3d_data.pipeline.rows import BackgroundRows, row_index
from sgv3d_data.pipeline.segment_step import SegmentConfig, SegmentWork, segment_shards
from sgv3d_data.pipeline.segmenters.registry import BUILTINS
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .test_rectify import BOXES, COLOURS
from .toy_world import CAM, toy_sample


@pytest.fixture(scope="module")
def sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("work")
    frames = write_shard_set(root / "frames", [
        toy_sample(f"s{i}", CAM, BOXES[: 1 + i % 2], COLOURS[: 1 + i % 2], with_instance_mask=True) for i in range(4)])
    backgrounds = write_shard_set(root / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    predictions = write_shard_set(root / "pred", [s.with_changes(kind="pseudo") for s in ShardSet(frames)])
    return root, frames, backgrounds, predictions


def works(root: Path, frames: Path, backgrounds: Path, predictions: Path):
    """``(name, work, item)`` for every step."""
    locs, bgs = row_index(ShardSet(frames)), BackgroundRows.open(backgrounds)
    yield "extract-bg", BackgroundWork(BackgroundConfig(), root / "bg-out"), CameraFrames("cam0", tuple(locs))
    item = PseudoItem(locs[1], Predictions.open(predictions).of(locs[1].sample_id))
    yield "pseudo-label", PseudoLabelWork(PseudoLabelConfig()), item
    for name in sorted(BUILTINS):
        if name != "sam":  # needs a checkpoint
            yield f"segment {name}", SegmentWork(SegmentConfig(name).create(), bgs), locs[1]
    yield "rectify", RectifyWork(bgs, RectifyConfig(include_own_camera=True)), (locs[1], "cam0")
    yield "compose", ComposeWork(bgs, ComposeConfig(placement="source")), ComposeItem("cam0", index=0, pool=tuple(locs))


def test_a_pickled_copy_of_each_steps_work_gives_the_same_rows(sets):
    (sets[0] / "bg-out" / "_previews").mkdir(parents=True)
    for name, work, item in works(*sets):
        copy = pickle.loads(pickle.dumps(work))
        mine, theirs = work(item, ItemContext.create(3, 0)), copy(item, ItemContext.create(3, 0))
        assert [(s.sample_id, s.image, s.instance_mask) for s in mine] == \
               [(s.sample_id, s.image, s.instance_mask) for s in theirs], name


def test_segment_runs_in_spawned_workers_with_the_serial_result(sets):
    root, frames, backgrounds, _ = sets
    rows = {}
    for name, workers in (("serial", 1), ("spawned", 2)):
        segment_shards(frames, root / name, SegmentConfig("bgdiff").create(),
                       JobOptions(workers=workers, items_per_part=1, progress=False), backgrounds)
        rows[name] = [(s.sample_id, s.instance_mask, s.objects.box2d.tobytes()) for s in ShardSet(root / name)]
    assert len(rows["serial"]) == 4 and rows["spawned"] == rows["serial"]


def test_background_rows_are_located_then_read_and_bad_sets_are_refused(sets, tmp_path):
    _, frames, backgrounds, _ = sets
    bgs = BackgroundRows.open(backgrounds)
    assert list(bgs) == ["cam0"] and bgs["cam0"].sample_id == "background@cam0" and bgs["cam0"].width == CAM.width
    assert bgs.row("cam0").image == next(iter(ShardSet(backgrounds))).image
    assert pickle.loads(pickle.dumps(bgs)).row("cam0").sample_id == "background@cam0"
    with pytest.raises(DataError, match="kind='labeled', expected background rows"):
        BackgroundRows.open(frames)
    twice = write_shard_set(tmp_path / "twice", [toy_sample(f"background@cam0-{i}", CAM, [], [], kind="background")
                                                 for i in range(2)])
    with pytest.raises(DataError, match="camera 'cam0' has two backgrounds"):
        BackgroundRows.open(twice)
