"""The demo's and the benchmark's world: labelled, unlabelled and val sets from one render,
and the demo's teacher / student intervals."""
from __future__ import annotations

import pytest

from sgv3d_cli.benchmark_world import WorldConfig, benchmark_world
from sgv3d_cli.demo import teacher_and_student_intervals
from sgv3d_cli.steps import Steps
from sgv3d_data.shards import ShardSet
from tests.evaluation.test_cli import write_kitti, write_shards


def _ids(shards):
    return sorted(s.sample_id for s in ShardSet(shards))


def test_small_training_sets_and_many_val_frames_from_one_render(tmp_path):
    config = WorldConfig(frames=6, val_frames=5, size="96x64", frame_interval=10.0, unlabeled_share=0.5)
    shards = benchmark_world(tmp_path, config, Steps(tmp_path / "steps.log", quiet=True))
    rendered = 15  # max(6, 3 * 5) frames per scene: ids scene * 15 + t
    assert config.synth().frames == rendered
    assert _ids(shards["labeled"]) == [f"{s * rendered + t:06d}" for s in (0, 1) for t in range(6)]
    assert _ids(shards["homologous"]) == [f"{2 * rendered + t:06d}" for t in range(4)]  # 2/3 of 6
    assert _ids(shards["unlabeled"]) == [f"{2 * rendered + t:06d}" for t in range(2)]  # half of them
    assert _ids(shards["val"]) == [f"{2 * rendered + t:06d}" for t in range(10, 15)]  # the last third
    assert {s.kind for s in ShardSet(shards["unlabeled"])} == {"unlabeled"}
    assert {s.camera_id for s in ShardSet(shards["val"])} == {config.new_camera} == {"scene2"}
    assert all(len(s.objects) == 0 for s in ShardSet(shards["unlabeled"]))
    again = benchmark_world(tmp_path, config, Steps(tmp_path / "steps.log", quiet=True))
    assert again == shards and len((tmp_path / "steps.log").read_text().splitlines()) == 5  # nothing reran


def test_demo_prints_teacher_and_student_with_intervals_and_their_difference(tmp_path):
    val = write_shards(tmp_path / "val")
    write_kitti(tmp_path / "st" / "round-0" / "val-predictions", predictions=True, shift=1.0)
    write_kitti(tmp_path / "st" / "round-1" / "val-predictions", predictions=True, shift=0.0)
    text = teacher_and_student_intervals(val, tmp_path / "st", rounds=1, resamples=50)
    lines = text.splitlines()
    assert lines[0].startswith("Vehicle AP3D|R40 moderate on 42 val frames")
    teacher, student = (float(line.split()[1]) for line in lines[1:3])
    assert student > teacher and lines[3].startswith("  student - teacher +")
    assert float(lines[3].split()[3]) == pytest.approx(student - teacher, abs=0.01)
