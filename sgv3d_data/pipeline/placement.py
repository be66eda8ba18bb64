"""``--placement traffic``: source instances turned onto spots of the background's traffic map.

Per composed image (:func:`plan_placements`):

1. how many objects: a Poisson draw with mean ``density`` x the road users per frame of
   the map (all groups), at least one; the class group of each slot drawn from the map's
   mix (restricted to the groups the pool has);
2. per slot a target spot on one of the group's maps (``MAPS_OF_GROUP``): a cell drawn
   with probability proportional to the map's occupancy times the squared coherence of
   its heading (traffic keeps to strips: a cell where the map cannot tell the direction,
   or a stray blob, is drawn less; cells below ``MIN_OCCUPANCY`` of the busiest, or for
   vehicles below ``MIN_COHERENCE``, never), jittered inside the cell; the heading there
   is the map's (axial: either way along it). Cells taken by the slots before it are not
   drawn (:func:`taken_cells`), so later spots fall on free road rather than on the
   footprints of the busiest cells' first occupants;
3. the source cameras with instances of the group seen within ``MAX_ANGLE_RAD`` of the
   spot's heading, the one with the fewest slots so far first (ties at random; so every
   source camera contributes alike, whatever its number of frames), and from each the
   ``NEAR_BEST`` instances closest to the spot in range and viewing angle
   (:func:`match_cost`), in random order, each at most once per image: the first that
   works (step 4) takes the slot;
4. the turn ``theta`` = spot azimuth - instance azimuth: exact (:mod:`relocate`); then
   the range step toward the spot's range, as far as it keeps the label-corner error
   within ``max_step_error_px`` (default ``MAX_STEP_ERROR_PX``;
   :func:`~sgv3d_data.pipeline.relocate.step_error_px`, halved until it does); it works when the moved instance stands on the map heading
   with its traffic (:func:`stands_with_traffic`) and fits with the slots before it (:func:`fits`: in
   front of the camera, at most ``MAX_TRUNCATION`` of its 2D box past the image border, no shared
   road, 2D IoU below T_iou).

Compose keeps the first slots that pass its gates on the pasted pixels, up to the drawn
number. Only whole, untruncated instances of the pool are used (a truncated one would
show its cut once turned inside the image); the new image's own border may cut them, as
it cuts the camera's own traffic entering and leaving the view.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgv3d_data.geometry.boxes import bev_footprints, wrap_angle
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.pipeline.overlap import box_iou, footprints_overlap
from sgv3d_data.pipeline.relocate import azimuth, step_error_px, stepped_boxes, turned_boxes, viewing_angle
from sgv3d_data.pipeline.traffic_map import TrafficMap, group_index
from sgv3d_data.sample import Objects

#: Cells below this share of the group's busiest occupancy are not traffic.
MIN_OCCUPANCY = 0.35
#: Cells whose direction of travel is less clear than this (structure coherence) are not used for vehicles
#: (in the synthetic check every busy cell above it had the lane's direction within 20 deg, 78 % of all).
MIN_COHERENCE = 0.3
#: The maps a group's spots come from (by index: vehicle, pedestrian, cyclist). Cyclists ride on the
#: carriageway, and the few blobs that look like cyclists are mostly elsewhere (in the synthetic check 62 %
#: of cyclists drawn half from their own map stood on a cyclist strip or lane, against 91 % of vehicles),
#: so their spots come from the vehicle map; the cyclist map gives their share of the mix.
MAPS_OF_GROUP = ((0,), (1,), (0,))
#: Range difference (m) and viewing-angle difference (rad) that cost as much as each other.
RANGE_SCALE_M, ANGLE_SCALE_RAD = 3.0, np.deg2rad(5.0)
#: An instance seen from further off the spot's heading than this (rad) is not used there.
MAX_ANGLE_RAD = np.deg2rad(20.0)
#: The instance is drawn among this many best matches (variety across images).
NEAR_BEST = 8
#: Largest label-corner error (px) a range step may leave, by default (``ssdg compose --max-step-error``;
#: on the synthetic check 2 and 3 px fill more spots but put fewer vehicles along their lane: docs/ssdg.md).
MAX_STEP_ERROR_PX = 1.0
#: Range steps tried: the full step toward the spot, then halved this many times.
STEP_HALVINGS = 4
#: A slot's object may reach past the image border by this share of its 2D box (truncation; KITTI's
#: moderate level counts objects truncated up to 0.3). On the synthetic check most spots refused when
#: objects had to lie wholly in the image were refused for that (docs/ssdg.md).
MAX_TRUNCATION = 0.3
#: Spots drawn per object wanted, at most.
OVERDRAW = 10
#: Slots planned beyond the objects wanted (compose's gates on the pasted pixels may refuse a few).
SPARE_SLOTS = 2


@dataclass(frozen=True)
class InstancePool:
    """The usable instances of one background camera's rectified rows (plain arrays, picklable).

    Attributes:
        row, index: (M,) which pool row and which of its objects.
        group: (M,) class group (0 vehicle, 1 pedestrian, 2 cyclist).
        range_m, azimuth, view: (M,) ground range (m), azimuth and viewing angle (rad).
        source: (M,) index of the source camera in ``cameras``.
        boxes: (M, 7) their boxes (the background's ground frame).
        cameras: source camera ids.
    """

    row: np.ndarray
    index: np.ndarray
    group: np.ndarray
    range_m: np.ndarray
    azimuth: np.ndarray
    view: np.ndarray
    source: np.ndarray
    boxes: np.ndarray
    cameras: tuple[str, ...]

    @staticmethod
    def of(rows: list[tuple]) -> "InstancePool":
        """The pool of rows given as ``(objects, source camera id, left_out)``, in pool order.

        ``left_out``: (N,) bool objects not to use (not whole when moved alone), or None.
        """
        cameras = tuple(sorted({row[1] for row in rows}))
        row, index, group, source, boxes = [], [], [], [], []
        for r, (objects, cam, left_out) in enumerate(rows):
            b = np.asarray(objects.boxes, dtype=np.float64).reshape(-1, 7)
            g = group_index(objects.category)
            usable = (g >= 0) & (np.asarray(objects.truncated) <= 0.0) & np.isfinite(b).all(axis=1)
            k = np.flatnonzero(usable & (True if left_out is None else ~np.asarray(left_out, bool)))
            row += [r] * len(k)
            index += k.tolist()
            group += g[k].tolist()
            source += [cameras.index(cam)] * len(k)
            boxes.append(b[k])
        boxes = np.concatenate(boxes) if boxes else np.zeros((0, 7))
        return InstancePool(np.array(row, int), np.array(index, int), np.array(group, int),
                            np.hypot(boxes[:, 0], boxes[:, 1]), azimuth(boxes[:, :2]), viewing_angle(boxes),
                            np.array(source, int), boxes, cameras)

    def __len__(self) -> int:
        return len(self.row)


@dataclass(frozen=True)
class Placement:
    """One planned slot: instance ``pool_index`` of the pool, turned by ``theta`` (rad), range times ``scale``."""

    pool_index: int
    theta: float
    scale: float = 1.0


def axial_difference(a, b) -> np.ndarray:
    """(...) difference of directions ``a`` and ``b`` (rad) up to a half turn, in [0, pi / 2].

    >>> axial_difference(np.deg2rad([10.0, 170.0]), 0.0).round(4).tolist()
    [0.1745, 0.1745]
    """
    return np.abs(wrap_angle(2.0 * (np.asarray(a) - np.asarray(b)))) / 2.0


def match_cost(pool: InstancePool, candidates: np.ndarray, spot_range: float, spot_view: float) -> np.ndarray:
    """(K,) cost of turning each of pool instances ``candidates`` onto a spot at ``spot_range`` (m)
    where traffic heads at viewing angle ``spot_view`` (axial, rad)."""
    dr = (pool.range_m[candidates] - spot_range) / RANGE_SCALE_M
    da = axial_difference(pool.view[candidates], spot_view) / ANGLE_SCALE_RAD
    return dr * dr + da * da


def exact_enough_scale(camera: Camera, box, target: float, max_error_px: float = MAX_STEP_ERROR_PX) -> float:
    """The range step toward ``target`` (scale) for turned ``box`` (7,), halved until its label-corner
    error is within ``max_error_px``; 1.0 (no step) when no halving gets there."""
    scale = target
    for _ in range(STEP_HALVINGS + 1):
        if step_error_px(camera, box, scale) <= max_error_px:
            return scale
        scale = 1.0 + (scale - 1.0) / 2.0
    return 1.0


def min_coherence(group: int) -> float:
    """``MIN_COHERENCE`` for vehicles; 0 for pedestrians and cyclists (few, and their heading matters less)."""
    return MIN_COHERENCE if group == 0 else 0.0


def stands_with_traffic(tmap: TrafficMap, group: int, box: np.ndarray) -> bool:
    """Whether ``box`` (7,) stands on ``group``'s map (occupancy at least ``MIN_OCCUPANCY``) where its
    direction is clear (coherence at least ``MIN_COHERENCE``), heading within ``MAX_ANGLE_RAD`` (axial) of it."""
    if tmap.occupancy_at(group, box[:2]) < MIN_OCCUPANCY:
        return False
    r, c, _ = tmap.cells(box[:2])
    return bool(tmap.coherence[group, r, c] >= min_coherence(group)
                and axial_difference(box[6], tmap.heading[group, r, c]) <= MAX_ANGLE_RAD)


def fits(camera: Camera, box: np.ndarray, placed_boxes: list, placed_2d: list, t_iou: float) -> np.ndarray | None:
    """The projected 2D box (4,), clipped to the image, of ``box`` (7,) when it lies in front of the
    near plane, truncated by at most ``MAX_TRUNCATION``, overlaps no ``placed_boxes`` footprint and has
    2D IoU below ``t_iou`` with every ``placed_2d``; else None."""
    proj = project_boxes(camera, box[None])
    if not (proj.depth[0] > NEAR_PLANE_M).all() or proj.truncation[0] > MAX_TRUNCATION:
        return None
    if placed_boxes:
        if footprints_overlap(bev_footprints(box[None])[0], bev_footprints(np.array(placed_boxes))).any():
            return None
        if (box_iou(proj.box2d[0], np.array(placed_2d)) >= t_iou).any():
            return None
    return proj.box2d[0]


def drawable(weights: list, mix: np.ndarray) -> tuple[list[list[int]], np.ndarray]:
    """Per class group the maps (``MAPS_OF_GROUP``) that still have cells to draw (``weights[m]`` not
    None), and ``mix`` (3,) with the groups that have none set to 0."""
    maps = [[m for m in MAPS_OF_GROUP[g] if weights[m] is not None] for g in range(3)]
    return maps, mix * [bool(m) for m in maps]


def taken_cells(centres: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(N,) whether a road user of ``box``'s size and heading centred on each of ``centres`` (N, 2)
    would share road with ``box`` (7,): centres within ``box``'s length along its heading and its
    width across it (the footprint grown by itself).

    Only what the spot draw skips; :func:`fits` still tests each placed box exactly.

    >>> taken_cells(np.array([[10.0, 0.0], [14.0, 0.0], [15.0, 0.0], [10.0, 1.5], [10.0, 2.0]]),
    ...             np.array([10.0, 0.0, 0.0, 4.5, 1.8, 1.5, 0.0])).tolist()
    [True, True, False, True, False]
    """
    d = centres - box[:2]
    c, s = np.cos(box[6]), np.sin(box[6])
    return (np.abs(d @ [c, s]) < box[3]) & (np.abs(d @ [-s, c]) < box[4])


def plan_placements(tmap: TrafficMap, pool: InstancePool, density: float, rng: np.random.Generator,
                    camera: Camera, t_iou: float, max_step_error_px: float = MAX_STEP_ERROR_PX
                    ) -> tuple[list[Placement], int]:
    """The slots of one image in ``camera`` (the background's; see the module docstring) and the objects wanted.

    Slots are planned until ``wanted + SPARE_SLOTS`` fit together (:func:`fits`, the
    compose gates on the projected boxes), ``OVERDRAW * wanted`` spots were drawn, or no
    free cell is left.
    """
    mix = np.asarray(tmap.per_frame, dtype=np.float64) * [np.any(pool.group == g) for g in range(3)]
    if not len(pool) or mix.sum() <= 0:
        return [], 0
    wanted = max(1, int(rng.poisson(density * mix.sum())))
    weights = []
    for g in range(3):
        occ = tmap.occupancy[g].astype(np.float64).ravel()
        ref = tmap.reference(g)
        strip = tmap.coherence[g].astype(np.float64).ravel() ** 2
        busy = (occ >= MIN_OCCUPANCY * ref) & (strip >= min_coherence(g) ** 2)
        w = np.where(busy, occ * strip, 0.0) if ref > 0 else np.zeros_like(occ)
        weights.append(w / w.sum() if w.sum() > 0 else None)
    maps, mix = drawable(weights, mix)
    if mix.sum() <= 0:
        return [], 0
    rows, cols = tmap.occupancy.shape[1:]
    centres = tmap.cell_centres(*np.divmod(np.arange(rows * cols), cols))
    used: set[int] = set()
    slots = np.zeros(len(pool.cameras), int)
    planned, planned_2d, out = [], [], []
    for _ in range(OVERDRAW * wanted):
        g = int(rng.choice(3, p=mix / mix.sum()))
        m = int(rng.choice(maps[g]))  # the map the spot comes from
        r, c = divmod(int(rng.choice(len(weights[m]), p=weights[m])), cols)
        spot = tmap.cell_centres(r, c) + rng.uniform(-0.5, 0.5, 2) * tmap.config.cell_m
        spot_az, spot_range = float(azimuth(spot)), float(np.hypot(*spot))
        spot_view = float(tmap.heading[m, r, c]) - spot_az
        in_group = np.flatnonzero(pool.group == g)
        in_group = in_group[axial_difference(pool.view[in_group], spot_view) <= MAX_ANGLE_RAD]
        offered = np.unique(pool.source[in_group])
        for source in offered[np.lexsort((rng.random(len(offered)), slots[offered]))]:  # fewest slots first
            cands = np.array([i for i in in_group[pool.source[in_group] == source] if i not in used], int)
            best = cands[np.argsort(match_cost(pool, cands, spot_range, spot_view), kind="stable")[:NEAR_BEST]]
            for pick in rng.permutation(best):
                theta = float(wrap_angle(spot_az - pool.azimuth[pick]))
                turned = turned_boxes(pool.boxes[pick], theta)[0]
                scale = exact_enough_scale(camera, turned, spot_range / pool.range_m[pick], max_step_error_px)
                moved = stepped_boxes(turned, scale)[0]
                box2d = None
                if stands_with_traffic(tmap, m, moved):
                    box2d = fits(camera, moved, planned, planned_2d, t_iou)
                if box2d is not None:
                    break
            if box2d is not None:
                break
        else:
            continue
        planned.append(moved)
        planned_2d.append(box2d)
        used.add(int(pick))
        slots[source] += 1
        out.append(Placement(int(pick), theta, scale))
        if len(out) == wanted + SPARE_SLOTS:
            break
        free = ~taken_cells(centres, moved)
        weights = [None if w is None or not (w * free).sum() > 0 else w * free / (w * free).sum() for w in weights]
        maps, mix = drawable(weights, mix)
        if mix.sum() <= 0:
            break
    return out, wanted
