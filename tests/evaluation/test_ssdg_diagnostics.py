"""SSDG data quality against the synthetic truth: pseudo-labels, composed images, background ghosts.

The world is one held-out scene of ``sgv3d_data.synth`` (320x180, 6 unlabelled frames);
its truth labels become pseudo-labels (through ``pseudo_label_shards``, or edited and
written directly), so every expected figure is counted here from the edits made.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from sgv3d_cli.selftrain_diagnostics import round_diagnostics, student_rounds
from sgv3d_data.errors import DataError
from sgv3d_data.evaluation.ssdg_diagnostics import (
    background_ghost_share,
    load_background,
    objects_per_image,
    vehicle_profile,
    pseudo_label_quality,
    truth_background_path,
)
from sgv3d_data.geometry.boxes import bev_footprints
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.imageio import decode_rgb, encode_rgb
from sgv3d_data.jobs import JobOptions
from sgv3d_data.pipeline.overlap import footprints_overlap
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig
from sgv3d_data.pipeline.pseudo_label_step import pseudo_label_shards
from sgv3d_data.readers import ImportConfig
from sgv3d_data.sample import Sample
from sgv3d_data.shards import ShardSet
from sgv3d_data.synth import SynthConfig, generate
from tests.shard_fixtures import roadside_sample, write_shard_set

GROUP = {"car": "vehicle", "van": "vehicle", "truck": "vehicle", "bus": "vehicle",
         "pedestrian": "pedestrian", "cyclist": "cyclist"}
CAMERA = "scene0"


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """The world, its unlabelled frames with their truth (``truth``) and the truth as pseudo-labels at 0.9."""
    root = tmp_path_factory.mktemp("diagnostics")
    generate(root / "world", SynthConfig(scenes=1, heldout_scenes=1, frames=9, width=320, height=180, seed=0))
    paths = {"world": root / "world", "truth": root / "truth", "unlabeled": root / "unlabeled",
             "predictions": root / "predictions", "pseudo": root / "pseudo"}
    for name, kind in (("truth", "labeled"), ("unlabeled", "unlabeled")):
        import_dataset(paths["world"], paths[name], ImportConfig(split="unlabeled", kind=kind,
                                                                 allow_empty_labels=True), JobOptions(progress=False))
    paths["predictions"].mkdir()
    for sid in (paths["world"] / "ImageSets" / "unlabeled.txt").read_text().split():
        lines = (paths["world"] / "training" / "label_2" / f"{sid}.txt").read_text().splitlines()
        (paths["predictions"] / f"{sid}.txt").write_text("".join(f"{line} 0.9\n" for line in lines))
    pseudo_label_shards(paths["unlabeled"], paths["predictions"], paths["pseudo"], PseudoLabelConfig(t_conf=0.7),
                        JobOptions(progress=False))
    return paths


def truth_rows(world) -> list[Sample]:
    return list(ShardSet(world["truth"]))


def as_pseudo(rows: list[Sample], objects_of) -> list[Sample]:
    """Pseudo rows of ``rows`` with the objects ``objects_of(row)``."""
    return [r.with_changes(kind="pseudo", split=None, objects=objects_of(r)) for r in rows]


def groups_of(row: Sample) -> np.ndarray:
    return np.array([GROUP.get(c, "") for c in row.objects.category])


def moderate(row: Sample) -> np.ndarray:
    """KITTI moderate, written out: 2D height > 25 px, occlusion <= 1, truncation <= 0.3."""
    o = row.objects
    return (o.box2d[:, 3] - o.box2d[:, 1] > 25) & (o.occluded <= 1) & (o.truncated <= 0.3)


def test_the_truth_as_pseudo_labels_scores_one(world):
    q = pseudo_label_quality(world["truth"], world["pseudo"])
    rows = truth_rows(world)
    assert q["frames"] == len(rows) == 6 and q["frames_without_pseudo_labels"] == 0
    for g in ("vehicle", "pedestrian", "cyclist"):
        n = sum(int((groups_of(r) == g).sum()) for r in rows)
        assert n > 0, g
        assert q[g]["pseudo_labels"] == q[g]["true_positives"] == q[g]["truth"] == n
        assert q[g]["precision"] == q[g]["recall"] == 1.0
    n_moderate = sum(int(moderate(r).sum()) for r in rows)
    assert n_moderate >= 3 and q["overall"]["truth_moderate"] == n_moderate
    assert q["overall"]["recall_moderate"] == 1.0


def test_dropped_and_shifted_boxes_lower_recall_and_precision_by_what_was_changed(world, tmp_path):
    rows = truth_rows(world)
    dropped, shifted, counted, moderate_kept, moderate_all = 0, 0, 0, 0, 0

    def edited(row: Sample):
        nonlocal dropped, shifted, counted, moderate_kept, moderate_all
        o = row.objects
        boxes = o.boxes.copy()
        keep = np.ones(len(o), bool)
        feet = bev_footprints(o.boxes)
        mod = moderate(row)
        for i in np.flatnonzero(groups_of(row) != ""):
            counted += 1
            moderate_all += int(mod[i])
            if i % 3 == 0:  # dropped: a miss, nothing false
                keep[i] = False
                dropped += 1
                continue
            side = 3.0 * np.array([-np.sin(o.boxes[i, 6]), np.cos(o.boxes[i, 6])])  # 3 m across its heading
            moved = feet[i] + side
            if i % 3 == 1 and not footprints_overlap(moved, feet).any():  # lands on empty road: false and a miss
                boxes[i, :2] += side
                shifted += 1
            else:
                moderate_kept += int(mod[i])
        return o.replace(boxes=boxes).select(keep)

    pseudo = write_shard_set(tmp_path / "pseudo", as_pseudo(rows, edited))
    q = pseudo_label_quality(world["truth"], pseudo)
    assert dropped > 0 and shifted > 0
    overall = q["overall"]
    assert overall["truth"] == counted and overall["pseudo_labels"] == counted - dropped
    assert overall["true_positives"] == counted - dropped - shifted
    assert overall["precision"] == pytest.approx((counted - dropped - shifted) / (counted - dropped), abs=1e-12)
    assert overall["recall"] == pytest.approx((counted - dropped - shifted) / counted, abs=1e-12)
    assert overall["recall_moderate"] == pytest.approx(moderate_kept / moderate_all, abs=1e-12)


def test_iou_thresholds_per_class_group(tmp_path):
    """Car 4.2 x 1.8 m moved along its heading by d: BEV IoU (4.2 - d) / (4.2 + d); pedestrian 0.6 x 0.6 m
    moved by d: (0.6 - d) / (0.6 + d)."""
    truth = roadside_sample("f0", categories=("car", "pedestrian"))
    cases = {  # (car shift, pedestrian shift) -> (car TP, pedestrian TP)
        (1.0, 0.35): (1, 1),  # IoU 0.615 >= 0.5 and 0.263 >= 0.25
        (1.5, 0.4): (0, 0),   # IoU 0.474 < 0.5 and 0.2 < 0.25
    }
    truth_set = write_shard_set(tmp_path / "truth", [truth])
    for k, ((d_car, d_ped), (tp_car, tp_ped)) in enumerate(cases.items()):
        boxes = truth.objects.boxes.copy()
        for i, d in enumerate((d_car, d_ped)):
            boxes[i, :2] += d * np.array([np.cos(boxes[i, 6]), np.sin(boxes[i, 6])])
        pseudo = truth.with_changes(kind="pseudo", objects=truth.objects.replace(boxes=boxes))
        q = pseudo_label_quality(truth_set, write_shard_set(tmp_path / f"pseudo{k}", [pseudo]))
        assert (q["vehicle"]["true_positives"], q["pedestrian"]["true_positives"]) == (tp_car, tp_ped)


def test_frames_without_pseudo_labels_give_null_precision_not_nan(world, tmp_path):
    rows = truth_rows(world)
    no_cyclists = as_pseudo(rows, lambda r: r.objects.select(groups_of(r) != "cyclist"))
    no_cyclists[0] = no_cyclists[0].with_changes(objects=no_cyclists[0].objects.select([]))
    q = pseudo_label_quality(world["truth"], write_shard_set(tmp_path / "pseudo", no_cyclists))
    assert q["frames_without_pseudo_labels"] == 1
    assert q["cyclist"]["pseudo_labels"] == 0 and q["cyclist"]["precision"] is None and q["cyclist"]["recall"] == 0
    assert q["vehicle"]["precision"] == 1.0 and q["vehicle"]["recall"] < 1.0
    json.dumps(q, allow_nan=False)


def test_a_pseudo_frame_the_truth_lacks_or_calibrates_otherwise_is_named(world, tmp_path):
    stray = write_shard_set(tmp_path / "stray", [roadside_sample("not-in-truth", kind="pseudo")])
    with pytest.raises(DataError, match="no truth row for pseudo-labelled frame 'not-in-truth'"):
        pseudo_label_quality(world["truth"], stray)
    row = truth_rows(world)[0]
    raised = row.cam_from_ground.copy()
    raised[2, 3] += 0.5  # the camera 0.5 m further back along its optical axis
    moved = write_shard_set(tmp_path / "moved", as_pseudo([row.with_changes(cam_from_ground=raised)],
                                                          lambda r: r.objects))
    with pytest.raises(DataError, match=f"frame '{row.sample_id}' has another calibration"):
        pseudo_label_quality(world["truth"], moved)


def test_objects_per_image_of_a_composed_set(tmp_path):
    rows = [roadside_sample(f"c{i}", kind="composed", categories=cats)
            for i, cats in enumerate([("car", "pedestrian", "truck"), ("car", "car", "cyclist", "trafficcone"), ()])]
    out = objects_per_image(write_shard_set(tmp_path / "composed", rows))
    assert out["images"] == 3
    assert out["all"] == {"mean": 7 / 3, "min": 0, "max": 4}
    assert out["vehicle"] == {"mean": 4 / 3, "min": 0, "max": 2}
    assert out["pedestrian"] == {"mean": 1 / 3, "min": 0, "max": 1}
    assert out["cyclist"] == {"mean": 1 / 3, "min": 0, "max": 1}


def test_vehicle_profile_counts_occlusion_truncation_and_range(tmp_path):
    """Three vehicles edited to known levels, truncations and ranges; the pedestrian and the empty
    image count as images but not as vehicles."""
    first = roadside_sample("a", categories=("car", "pedestrian", "truck"))
    first = first.with_changes(objects=first.objects.replace(
        occluded=np.array([1, 0, 2]), truncated=np.array([0.0, 0.9, 0.5]),
        boxes=np.c_[[[30.0, 40.0], [0.0, 1.0], [6.0, 8.0]], first.objects.boxes[:, 2:]]))
    second = roadside_sample("b", categories=("car",))
    second = second.with_changes(objects=second.objects.replace(
        occluded=np.array([1]), truncated=np.array([0.2]), boxes=np.c_[[[0.0, 20.0]], second.objects.boxes[:, 2:]]))
    rows = [first, second, roadside_sample("c", categories=())]
    out = vehicle_profile(write_shard_set(tmp_path / "set", rows))
    assert out["images"] == 3 and out["vehicles_per_image"] == 1.0
    assert out["occluded"] == [0.0, 2 / 3, 1 / 3]
    assert out["truncated"] == pytest.approx(2 / 3) and out["truncated_over_0_3"] == pytest.approx(1 / 3)
    assert out["median_range_m"] == pytest.approx(20.0)  # ranges 50, 10, 20 m
    assert vehicle_profile(write_shard_set(tmp_path / "none", [rows[2]]))["occluded"] is None


def painted(truth: np.ndarray) -> tuple[np.ndarray, float]:
    """The truth with a 20 x 30 px rectangle 100 levels off in green, and that rectangle's share of the image."""
    image = truth.copy()
    image[40:60, 100:130, 1] = (image[40:60, 100:130, 1].astype(int) + 100) % 256
    return image, 20 * 30 / (truth.shape[0] * truth.shape[1])


def test_ghost_share_of_the_truth_and_of_a_painted_rectangle(world):
    path = truth_background_path(world["world"], CAMERA)
    truth = decode_rgb(path.read_bytes())
    assert background_ghost_share(path, path) == 0.0
    assert background_ghost_share(truth, path) == 0.0
    image, share = painted(truth)
    assert background_ghost_share(image, path) == pytest.approx(share, abs=1e-12)
    off_by = np.clip(truth.astype(int) + 30, 0, 255).astype(np.uint8)  # 30 levels off at most: still road
    assert background_ghost_share(off_by, truth) == 0.0
    inside = np.zeros(truth.shape[:2], bool)
    inside[40:50, 100:130] = True
    assert background_ghost_share(image, truth, where=inside) == 1.0
    with pytest.raises(DataError, match="background is 30x20 but the truth is 320x180"):
        background_ghost_share(truth[:20, :30], truth)
    with pytest.raises(DataError, match="where must be a non-empty"):
        background_ghost_share(image, truth, where=np.zeros(truth.shape[:2], bool))


def background_set(out, world, image: np.ndarray):
    """A ``kind=background`` shard set with ``image`` as the background of the world's camera."""
    frame = truth_rows(world)[0]
    row = Sample.in_camera_of(frame, sample_id=f"background@{CAMERA}", kind="background",
                              image=encode_rgb(image), image_format="png")
    return write_shard_set(out, [row])


def test_load_background_reads_the_background_row_of_a_camera(world, tmp_path):
    truth = decode_rgb(truth_background_path(world["world"], CAMERA).read_bytes())
    bg = background_set(tmp_path / "bg", world, truth)
    assert np.array_equal(load_background(bg, CAMERA), truth)
    with pytest.raises(DataError, match="no background of camera 'scene9'"):
        load_background(bg, "scene9")


def test_round_diagnostics_of_a_run_folder(world, tmp_path):
    run = tmp_path / "run"
    truth = decode_rgb(truth_background_path(world["world"], CAMERA).read_bytes())
    image, share = painted(truth)
    background_set(run / "backgrounds" / "unlabeled", world, image)
    rows = truth_rows(world)
    (run / "round-0").mkdir()  # the teacher's round: no pseudo-labels
    write_shard_set(run / "round-1" / "background-boxes", as_pseudo(rows, lambda r: r.objects))
    write_shard_set(run / "round-1" / "pseudo", as_pseudo(rows, lambda r: r.objects))
    write_shard_set(run / "round-2" / "pseudo", as_pseudo(rows, lambda r: r.objects.select(groups_of(r) != "vehicle")))
    for k, n in ((1, 2), (2, 3)):
        write_shard_set(run / f"round-{k}" / "composed",
                        [roadside_sample(f"c{k}-{i}", kind="composed", categories=("car",) * n) for i in range(4)])
        (run / f"round-{k}" / "predictions").mkdir()  # the teacher's KITTI files: none detected here
    (run / "round-10").mkdir()
    assert student_rounds(run) == [1, 2, 10]
    (run / "round-10").rmdir()

    out = round_diagnostics(run, world["truth"], world["world"], CAMERA)
    json.dumps(out, allow_nan=False)
    assert out["camera_id"] == CAMERA and out["ghost_levels"] == 30
    assert out["background_ghost_share"] == pytest.approx(share, abs=1e-12)
    assert out["background_boxes"]["overall"]["recall"] == 1.0
    assert [r["round"] for r in out["rounds"]] == [1, 2]
    first, second = (r["pseudo_labels"] for r in out["rounds"])
    assert first["vehicle"]["recall"] == 1.0
    assert second["vehicle"]["pseudo_labels"] == 0 and second["vehicle"]["recall"] == 0.0
    assert second["pedestrian"]["recall"] == 1.0
    assert [r["objects_per_image"]["vehicle"]["mean"] for r in out["rounds"]] == [2.0, 3.0]
    assert all(r["teacher_scores"] == {"detections": 0, "max": None, "median": None,
                                       "above": {"0.3": 0, "0.5": 0, "0.7": 0, "0.9": 0}} for r in out["rounds"])
