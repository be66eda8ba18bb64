"""SSDG data quality scored against the synthetic world's truth: why self-training helps, or not.

Three figures, each computed from what the SSDG steps write:

* :func:`pseudo_label_quality` — precision and recall of one round's pseudo-labels
  (``ssdg pseudo-label`` rows) against the truth labels of the same frames;
* :func:`objects_per_image` — how many labelled road users a composed image
  (``ssdg compose`` rows) holds;
* :func:`background_ghost_share` — the share of a background's pixels that are not the
  empty road (``ssdg extract-bg`` rows against ``<world>/truth/background/<scene>.png``).

Matching frame: a shard row's boxes are ``(x, y, z, l, w, h, yaw)`` in the ground frame
G of its own camera (``docs/conventions.md``), so a pseudo-label and a truth box of the
same frame are compared in G. Their BEV footprints are the rotated rectangles
``(x, y, l, w, yaw)`` (metres, radians), overlapped exactly by
:func:`~sgv3d_data.evaluation.rotated_iou.rotated_overlaps`::

      y (left)              x = 8  9          12 13
      ^                         +--+----------+--+    truth: x 8..12, pseudo: x 9..13
      |                y = 1    |T |   both   | P|    (a car, l 4, w 2, at (10, 0), its
      |                y = -1   +--+----------+--+    pseudo-label shifted 1 m along x)
      +-----> x (forward)

    overlap 3 x 2 = 6 m^2, union 8 + 8 - 6 = 10: BEV IoU 0.6 >= 0.5, a true positive;
    shifted 3 m instead: IoU 2 / 14 = 0.14, a false positive and a miss.

Class groups follow the evaluation classes (``categories.EVAL_CLASS``): ``vehicle``
(car, van, truck, bus: "Car"), ``pedestrian``, ``cyclist`` (cyclist, motorcyclist,
tricyclist). Objects of other categories (traffic cones, ``other``) are not counted.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from sgv3d_data.categories import EVAL_CLASS
from sgv3d_data.errors import DataError
from sgv3d_data.evaluation.difficulty import ignored_gt
from sgv3d_data.evaluation.rotated_iou import rotated_overlaps
from sgv3d_data.imageio import decode_rgb
from sgv3d_data.pipeline.rows import BackgroundRows, decoded_image
from sgv3d_data.sample import Objects
from sgv3d_data.shards import METADATA_COLUMNS, ShardSet

#: Class group of each evaluation class.
GROUP_OF_EVAL_CLASS = {"Car": "vehicle", "Pedestrian": "pedestrian", "Cyclist": "cyclist"}
GROUPS = ("vehicle", "pedestrian", "cyclist")
#: A pseudo-label is a true positive when its BEV IoU with an unmatched truth box is at least this.
MIN_BEV_IOU = {"vehicle": 0.5, "pedestrian": 0.25, "cyclist": 0.25}
#: A background pixel is a ghost when some channel is more than this many grey levels off the empty road.
GHOST_LEVELS = 30
#: Index of KITTI's "moderate" level in ``difficulty.DIFFICULTIES``.
_MODERATE = 1

#: A shard set, opened or as its folder.
ShardsLike = ShardSet | str | os.PathLike
#: An (H, W, 3) uint8 RGB image, or a PNG / JPEG file holding it.
ImageLike = np.ndarray | str | os.PathLike


def class_groups(objects: Objects) -> np.ndarray:
    """(N,) class group of each object (``vehicle``, ``pedestrian``, ``cyclist``, or ``""`` for none).

    >>> class_groups(Objects(category=["van", "trafficcone", "tricyclist"], source_category=["", "", ""],
    ...                      boxes=np.zeros((3, 7)))).tolist()
    ['vehicle', '', 'cyclist']
    """
    return np.array([GROUP_OF_EVAL_CLASS.get(EVAL_CLASS.get(c, ""), "") for c in objects.category], dtype=object)


def _ratio(num: int, den: int) -> float | None:
    """``num / den``, or None when ``den`` is 0 (an undefined ratio, JSON ``null``)."""
    return num / den if den else None


def bev_iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A, B) BEV IoU of ground-frame boxes ``a`` (A, 7) and ``b`` (B, 7), footprints ``(x, y, l, w, yaw)``.

    The worked example of the module docstring (a 4 x 2 m car, copies moved 1 m and 3 m along x):

    >>> car = np.array([[10.0, 0.0, 0.75, 4.0, 2.0, 1.5, 0.0]])
    >>> bev_iou_matrix(car, car + [[1.0, 0, 0, 0, 0, 0, 0], [3.0, 0, 0, 0, 0, 0, 0]]).round(4).tolist()
    [[0.6, 0.1429]]
    """
    ia, ib = np.repeat(np.arange(len(a)), len(b)), np.tile(np.arange(len(b)), len(a))
    rect = [0, 1, 3, 4, 6]
    span = lambda boxes: np.column_stack([boxes[:, 2] - boxes[:, 5] / 2, boxes[:, 2] + boxes[:, 5] / 2])  # noqa: E731
    bev, _ = rotated_overlaps(a[ia][:, rect], b[ib][:, rect], span(a[ia]), span(b[ib]))
    return bev.reshape(len(a), len(b))


def greedy_matches(scores: np.ndarray, iou: np.ndarray, min_iou: float) -> np.ndarray:
    """(P,) index of the truth box each prediction takes, or -1: greedily, highest score first.

    ``iou`` (P, T): each prediction in turn (score descending, ties in input order) takes the
    not yet taken truth box it overlaps most, if that IoU is at least ``min_iou``.

    >>> greedy_matches(np.array([0.5, 0.9]), np.array([[0.8, 0.0], [0.6, 0.1]]), 0.5).tolist()
    [-1, 0]
    """
    taken = np.zeros(iou.shape[1], bool)
    match = np.full(len(scores), -1)
    for p in np.argsort(-np.asarray(scores), kind="stable"):
        free = np.where(taken, -1.0, iou[p])
        if free.size and free.max() >= min_iou:
            match[p] = int(free.argmax())
            taken[match[p]] = True
    return match


def _count_frame(pseudo: Objects, truth: Objects, min_bev_iou: Mapping[str, float], counts: dict) -> None:
    """Add one frame's pseudo-labels, true positives and truth boxes (all, moderate) to ``counts[group]``."""
    p_group, t_group = class_groups(pseudo), class_groups(truth)
    moderate = ignored_gt(np.ones(len(truth), bool), truth.box2d[:, 3] - truth.box2d[:, 1], truth.occluded,
                          truth.truncated, _MODERATE) == 0  # (T,)
    for g in GROUPS:
        p, t = np.flatnonzero(p_group == g), np.flatnonzero(t_group == g)
        match = greedy_matches(pseudo.score[p], bev_iou_matrix(pseudo.boxes[p], truth.boxes[t]), min_bev_iou[g])
        hit = t[match[match >= 0]]  # truth indices found
        c = counts[g]
        c["pseudo_labels"] += len(p)
        c["true_positives"] += len(hit)
        c["truth"] += len(t)
        c["truth_moderate"] += int(moderate[t].sum())
        c["tp_moderate"] += int(moderate[hit].sum())


def as_shard_set(shards: ShardsLike) -> ShardSet:
    """``shards`` opened (a :class:`ShardSet` is returned as is)."""
    return shards if isinstance(shards, ShardSet) else ShardSet(shards)


def pseudo_label_quality(truth: ShardsLike, pseudo: ShardsLike, min_bev_iou: Mapping[str, float] = MIN_BEV_IOU) -> dict:
    """Precision and recall of pseudo-labels against the truth labels of the same frames.

    Args:
        truth: shard set (path or :class:`ShardSet`) of the frames with their true labels
            (``ssdg import --kind labeled`` of the unlabelled frames). It may hold more frames
            than ``pseudo``; only the frames of ``pseudo`` are scored.
        pseudo: shard set (path or :class:`ShardSet`) written by ``ssdg pseudo-label``: one row per
            frame, its kept boxes as objects (a frame with none counts as a frame without
            pseudo-labels, its truth as missed).
        min_bev_iou: per class group, the least BEV IoU of a true positive.

    Frames are matched by ``sample_id``; within a frame and class group, pseudo-labels
    take truth boxes greedily by score (:func:`greedy_matches`), both in the frame's
    ground frame (the two rows must share ``cam_from_ground``).

    Returns:
        ``{"frames", "frames_without_pseudo_labels", "min_bev_iou", "vehicle", "pedestrian",
        "cyclist", "overall"}``; each group (and ``overall``, their sum) is
        ``{"pseudo_labels", "true_positives", "truth", "precision", "recall", "truth_moderate",
        "recall_moderate"}``: precision = true positives / pseudo-labels, recall = true positives
        / truth road users of the group, ``recall_moderate`` the same over the truth boxes
        KITTI's moderate level counts (2D height > 25 px, occlusion <= 1, truncation <= 0.3).
        A ratio with nothing to divide by is None.

    Raises:
        DataError: a pseudo frame that the truth lacks, or that has another calibration there.
    """
    truth_set, pseudo_set = as_shard_set(truth), as_shard_set(pseudo)
    truth_rows = {s.sample_id: s for s in truth_set.iter_samples(columns=METADATA_COLUMNS)}
    counts = {g: dict.fromkeys(("pseudo_labels", "true_positives", "truth", "truth_moderate", "tp_moderate"), 0)
              for g in GROUPS}
    frames = empty = 0
    for row in pseudo_set.iter_samples(columns=METADATA_COLUMNS):
        true = truth_rows.get(row.sample_id)
        if true is None:
            raise DataError(f"{truth_set.path}: no truth row for pseudo-labelled frame {row.sample_id!r} "
                            f"of {pseudo_set.path}")
        if not np.allclose(true.cam_from_ground, row.cam_from_ground, atol=1e-6):
            raise DataError(f"{truth_set.path}: frame {row.sample_id!r} has another calibration than in "
                            f"{pseudo_set.path}")
        frames += 1
        empty += int(not len(row.objects))
        _count_frame(row.objects, true.objects, min_bev_iou, counts)
    counts["overall"] = {k: sum(counts[g][k] for g in GROUPS) for k in counts["vehicle"]}
    out = {"frames": frames, "frames_without_pseudo_labels": empty, "min_bev_iou": dict(min_bev_iou)}
    for g, c in counts.items():
        out[g] = {"pseudo_labels": c["pseudo_labels"], "true_positives": c["true_positives"], "truth": c["truth"],
                  "precision": _ratio(c["true_positives"], c["pseudo_labels"]),
                  "recall": _ratio(c["true_positives"], c["truth"]),
                  "truth_moderate": c["truth_moderate"],
                  "recall_moderate": _ratio(c["tp_moderate"], c["truth_moderate"])}
    return out


def _spread(values: list[int]) -> dict:
    """``{"mean", "min", "max"}`` of per-image counts (None when there are no images)."""
    if not values:
        return {"mean": None, "min": None, "max": None}
    return {"mean": float(np.mean(values)), "min": int(min(values)), "max": int(max(values))}


def objects_per_image(composed: ShardsLike) -> dict:
    """Objects per image of a composed shard set (path or :class:`ShardSet`, ``ssdg compose`` rows).

    Returns:
        ``{"images": n, "all": {"mean", "min", "max"}, "vehicle": {...}, "pedestrian": {...},
        "cyclist": {...}}``: ``all`` counts every object of a row (other categories too), each
        group only its own; None for every figure of an empty set.
    """
    per_image = {k: [] for k in ("all",) + GROUPS}
    for row in as_shard_set(composed).iter_samples(columns=METADATA_COLUMNS):
        groups = class_groups(row.objects)
        per_image["all"].append(len(row.objects))
        for g in GROUPS:
            per_image[g].append(int((groups == g).sum()))
    return {"images": len(per_image["all"]), **{k: _spread(v) for k, v in per_image.items()}}


def vehicle_profile(shards: ShardsLike) -> dict:
    """What a shard set's vehicles look like to the detector: per image, and how occluded,
    truncated and far they are (path or :class:`ShardSet`; real frames or composed images).

    Returns ``{"images", "vehicles_per_image", "occluded": [share at level 0, 1, 2],
    "truncated": share > 0, "truncated_over_0_3": share > 0.3 (past KITTI's moderate
    level), "median_range_m": ground range of the box centres}``; shares None without vehicles.
    """
    images, occluded, truncated, ranges = 0, [], [], []
    for row in as_shard_set(shards).iter_samples(columns=METADATA_COLUMNS):
        images += 1
        vehicle = class_groups(row.objects) == "vehicle"
        occluded += np.asarray(row.objects.occluded)[vehicle].tolist()
        truncated += np.asarray(row.objects.truncated)[vehicle].tolist()
        ranges += np.hypot(row.objects.boxes[vehicle, 0], row.objects.boxes[vehicle, 1]).tolist()
    occluded, truncated = np.asarray(occluded), np.asarray(truncated)
    some = len(occluded) > 0
    return {"images": images, "vehicles_per_image": len(occluded) / images if images else None,
            "occluded": [float(np.mean(occluded == k)) for k in range(3)] if some else None,
            "truncated": float(np.mean(truncated > 0)) if some else None,
            "truncated_over_0_3": float(np.mean(truncated > 0.3)) if some else None,
            "median_range_m": float(np.median(ranges)) if some else None}


def load_rgb(image: ImageLike) -> np.ndarray:
    """(H, W, 3) uint8 RGB of an image file path (PNG or JPEG), or of an array passed as is."""
    if isinstance(image, (str, os.PathLike)):
        path = Path(image)
        if not path.is_file():
            raise DataError(f"{path}: no such image file")
        try:
            return decode_rgb(path.read_bytes())
        except DataError as err:
            raise DataError(f"{path}: {err}") from None
    array = np.asarray(image)
    if array.ndim != 3 or array.shape[2] != 3 or array.dtype != np.uint8:
        raise DataError(f"image must be (H, W, 3) uint8, got {array.shape} {array.dtype}")
    return array


def load_background(background_dir: str | os.PathLike, camera_id: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB background of ``camera_id`` from an ``ssdg extract-bg`` shard set."""
    rows = BackgroundRows.open(background_dir)
    if camera_id not in rows:
        raise DataError(f"{background_dir}: no background of camera {camera_id!r} (it has {sorted(rows)})")
    return decoded_image(rows.row(camera_id))


def truth_background_path(world_dir: str | os.PathLike, scene: str) -> Path:
    """Where ``ssdg synth`` writes the rendered empty road of ``scene`` (its camera id on import)."""
    return Path(world_dir) / "truth" / "background" / f"{scene}.png"


def background_ghost_share(background: ImageLike, truth_background: ImageLike, levels: int = GHOST_LEVELS,
                           where: np.ndarray | None = None) -> float:
    """Share of pixels whose largest channel difference to the empty road exceeds ``levels``.

    Args:
        background: the estimated background (or any image of the camera): (H, W, 3) uint8
            RGB array or an image file.
        truth_background: the rendered empty road of the same camera, array or file
            (:func:`truth_background_path`).
        levels: grey levels (0-255) a pixel may be off in every channel and still count as road.
        where: optional (H, W) bool pixels to count over (e.g. those outside the pasted
            instances of a composed image); all pixels when None.

    >>> road = np.zeros((4, 5, 3), np.uint8); image = road.copy(); image[0, :2, 1] = 31
    >>> background_ghost_share(image, road), background_ghost_share(image, road, levels=31)
    (0.1, 0.0)
    """
    image, truth = load_rgb(background), load_rgb(truth_background)
    if image.shape != truth.shape:
        raise DataError(f"background is {image.shape[1]}x{image.shape[0]} but the truth is "
                        f"{truth.shape[1]}x{truth.shape[0]}")
    off = np.abs(image.astype(np.int16) - truth.astype(np.int16)).max(axis=-1) > levels  # (H, W)
    if where is None:
        return float(off.mean())
    where = np.asarray(where, dtype=bool)
    if where.shape != off.shape or not where.any():
        raise DataError(f"where must be a non-empty (H, W) = {off.shape} mask, got {where.shape} "
                        f"with {int(where.sum())} pixels")
    return float(off[where].mean())
