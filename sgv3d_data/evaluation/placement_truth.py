"""Where composed objects stand, scored against a synthetic scene's truth (its lanes and scenery).

For scoring only: nothing here is used to build data. The scene's road users follow the
straight paths of :func:`sgv3d_data.synth.traffic.build_paths` in its world frame W,
which is the ground frame G of its main camera (so a composed row of that camera is in W).

* an object stands on its group's **true traffic area** when its centre lies within
  ``AREA_TOLERANCE_M[kind]`` (across) of a path of a kind its group uses (vehicles: lanes;
  cyclists: curb strips or lanes; pedestrians: sidewalk bands or zebra crossings), and
  along it;
* a vehicle heads **with the traffic** when its yaw is within ``max_deg`` (mod 180) of a
  lane covering its spot (the nearest lane when none does);
* an object lies **over nearer scenery** when more than half of its visible pixels cover
  static scenery (not ground, not sky) nearer to the camera than the object's nearest corner.
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.geometry.boxes import box_corners, wrap_angle
from sgv3d_data.pipeline.traffic_map import group_index

#: Path kinds each class group (0 vehicle, 1 pedestrian, 2 cyclist) uses.
KINDS_OF_GROUP = {0: ("vehicle",), 1: ("walker", "crosser"), 2: ("cyclist", "vehicle")}
#: How far (m, across the path) from a path's line an object may stand and be on it.
AREA_TOLERANCE_M = {"vehicle": 2.0, "cyclist": 1.0, "walker": 1.5, "crosser": 2.0}


def _across_along(paths, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P, N) distance across and coordinate along each path of points ``xy`` (N, 2)."""
    d = np.array([[np.cos(p.heading), np.sin(p.heading)] for p in paths])  # (P, 2)
    rel = xy[None] - np.array([p.start for p in paths])[:, None]  # (P, N, 2)
    along = np.einsum("pnk,pk->pn", rel, d)
    across = np.abs(rel[..., 0] * -d[:, None, 1] + rel[..., 1] * d[:, None, 0])
    return across, along


def covering(paths, xy: np.ndarray) -> np.ndarray:
    """(P, N) bool: point n lies on path p (within its kind's tolerance across, and along it)."""
    across, along = _across_along(paths, xy)
    tol = np.array([AREA_TOLERANCE_M[p.kind] for p in paths])[:, None]
    length = np.array([p.length for p in paths])[:, None]
    return (across < tol) & (along > -2.0) & (along < length + 2.0)


def on_traffic_area(paths, boxes, categories) -> np.ndarray:
    """(N,) bool: each box (N, 7, scene frame W) stands on a path its class group uses (False: no group)."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    groups = group_index(categories)
    cover = covering(paths, boxes[:, :2]) if len(boxes) else np.zeros((len(paths), 0), bool)
    kinds = np.array([p.kind for p in paths])
    return np.array([g >= 0 and bool(cover[np.isin(kinds, KINDS_OF_GROUP[g]), n].any())
                     for n, g in enumerate(groups)], dtype=bool)


def heading_error_deg(paths, boxes) -> np.ndarray:
    """(N,) smallest axial difference (deg, 0-90) between each box's yaw and a lane covering it (else the nearest)."""
    lanes = [p for p in paths if p.kind == "vehicle"]
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    if not len(boxes):
        return np.zeros(0)
    cover = covering(lanes, boxes[:, :2])
    across, _ = _across_along(lanes, boxes[:, :2])
    heads = np.array([p.heading for p in lanes])[:, None]
    diff = np.degrees(np.abs(wrap_angle(2.0 * (boxes[None, :, 6] - heads))) / 2.0)  # (P, N)
    nearest = across == across.min(axis=0, keepdims=True)
    use = np.where(cover.any(axis=0, keepdims=True), cover, nearest)
    return np.where(use, diff, np.inf).min(axis=0)


def inside_grid(boxes, x_range=(0.0, 102.4), y_range=(-51.2, 51.2)) -> np.ndarray:
    """(N,) bool: box centres inside the detector's BEV grid."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    return ((boxes[:, 0] >= x_range[0]) & (boxes[:, 0] < x_range[1]) & (boxes[:, 1] >= y_range[0])
            & (boxes[:, 1] < y_range[1]))


def over_nearer_scenery(instance: np.ndarray, boxes, camera, scenery_depth: np.ndarray) -> np.ndarray:
    """(N,) bool: more than half of object k's visible pixels (``instance == k + 1``) cover scenery nearer than it.

    ``scenery_depth`` (H, W): camera z (m) of static scenery, inf where the background
    shows ground or sky. The object's depth is its nearest corner's camera z.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    out = np.zeros(len(boxes), bool)
    for k in range(len(boxes)):
        mine = instance == k + 1
        if not mine.any():
            continue
        near = camera.ground_to_cam(box_corners(boxes[k:k + 1])[0])[:, 2].min()
        out[k] = (scenery_depth[mine] < near).mean() > 0.5
    return out
