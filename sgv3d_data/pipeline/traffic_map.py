"""Traffic map of a fixed camera: where its road users stand and which way they head.

Built by ``ssdg extract-bg`` from the frames it takes the median of, with no labels of
the camera: in each frame the *foreground* is what differs from the median background
by more than ``fg_levels`` grey levels (opened by 3 x 3, then closed across
``gap_fraction`` of the image width so that a road user split by a pole stays one blob).
Each blob stands where its bottom-centre pixel's ray meets the ground, pushed back along
the ray by half a typical depth, and is sorted into a class group by its size in metres
at that range. Boxes of the input rows (labels, pseudo-labels, a teacher's detections
below T_conf) are used where present: their centres, groups and headings, and their
pixels are not counted again as blobs.

The map (:class:`TrafficMap`) is a grid on the ground frame G (x forward, y left, the
detector's BEV extent by default; cell ``(row, col)`` as :class:`~sgv3d_data.viz.bev.BevGrid`
draws it, one cell per ``cell_m``):

* ``occupancy`` (3, R, C): road users counted per cell and group over the frames,
  smoothed by a Gaussian of ``smooth_m``;
* ``heading`` (3, R, C): axial direction of travel in [0, pi) (rad, from +x toward +y),
  the mean of the input boxes' headings where they are, else the direction along which the
  occupancy stretches (a lane is a long strip: the structure tensor's weak axis);
  ``coherence`` (3, R, C) in [0, 1] how clear that direction is;
* ``per_frame`` (3,): mean road users per frame per group (the density compose draws):
  each box counts as one, each blob as ``BLOB_ROAD_USERS`` (a queue or a group merges
  into one blob, and far road users fall below ``min_blob_px``), so that a map from boxes
  and one from blobs count alike;
* ``front`` (H, W) bool, image pixels of static scenery in front of the traffic: inside
  a blob's closed extent, never foreground themselves (a pole, a sign, a trunk that
  traffic passes behind), seen so in at least ``min_gap_frames`` frames; ``front_range``
  (H, W) the nearest range (m) of the traffic seen passing behind each (inf elsewhere);
* ``shadow`` (7,): the camera's sun shadows (:class:`~sgv3d_data.pipeline.shadows.ShadowModel`
  as an array, all NaN when its frames show none), estimated from the same frames, blobs
  and boxes (:class:`~sgv3d_data.pipeline.shadows.ShadowAccumulator`).

Stored beside the background shard set as ``OUT/_traffic/<camera>.npz`` (see
:func:`save_traffic_map`), with a picture ``OUT/_previews/<camera>_traffic.png``
(:func:`traffic_picture`: the BEV map and the image view).
"""
from __future__ import annotations

import hashlib

import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.atomic import write_bytes_atomic
from sgv3d_data.categories import EVAL_CLASS
from sgv3d_data.errors import DataError
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.outdir import file_stem
from sgv3d_data.pipeline.shadows import ShadowAccumulator, ShadowModel
from sgv3d_data.sample import Objects
from sgv3d_data.viz.bev import BevGrid

#: Class groups of the map, in its array order.
GROUPS = ("vehicle", "pedestrian", "cyclist")
_GROUP_OF_EVAL_CLASS = {"Car": 0, "Pedestrian": 1, "Cyclist": 2}
#: Folder of the map files inside an ``ssdg extract-bg`` output (shard readers skip "_" folders).
TRAFFIC_DIR = "_traffic"
#: How far (m) a blob's centre lies behind its bottom pixel's ground point, per group: half a typical
#: ground depth, more for vehicles, whose shadow and lower edge reach nearer (2.0 m put the most map mass on
#: lanes in the synthetic check, against 1.0 and 3.0).
HALF_DEPTH_M = (2.0, 0.3, 0.6)
#: Road users one foreground blob stands for in ``per_frame``: on the synthetic check (docs/ssdg.md) the
#: blobs of the new camera's unlabelled frames count 4.25 per frame where its frames hold 15.5 labelled
#: road users; boxes (labels, a teacher's detections) count one each.
BLOB_ROAD_USERS = 3.5


def group_index(categories) -> np.ndarray:
    """(N,) group index (0 vehicle, 1 pedestrian, 2 cyclist, -1 none) of each category.

    >>> group_index(["van", "trafficcone", "tricyclist", "pedestrian"]).tolist()
    [0, -1, 2, 1]
    """
    return np.array([_GROUP_OF_EVAL_CLASS.get(EVAL_CLASS.get(c, ""), -1) for c in categories], dtype=int)


@dataclass(frozen=True)
class TrafficMapConfig:
    """How ``ssdg extract-bg`` builds a camera's traffic map.

    Attributes:
        x_range, y_range: extent of the map in the ground frame (m), the detector's BEV grid.
        cell_m: cell size (m).
        fg_levels: a pixel is foreground when some channel differs from the background by more.
        min_blob_px: smaller blobs are noise.
        gap_fraction: road users are closed across gaps this wide (fraction of the image width).
        smooth_m: Gaussian smoothing of the occupancy (m).
        heading_smooth_m: Gaussian smoothing of the occupancy whose stretch gives the heading (m;
            a lane's road users are metres apart, so wider than ``smooth_m``).
        min_gap_frames: a scenery-in-front pixel must be seen as a gap in this many frames.
    """

    x_range: tuple[float, float] = (0.0, 102.4)
    y_range: tuple[float, float] = (-51.2, 51.2)
    cell_m: float = 0.5
    fg_levels: int = 30
    min_blob_px: int = 30
    gap_fraction: float = 0.02
    smooth_m: float = 1.0
    heading_smooth_m: float = 4.0
    min_gap_frames: int = 2

    def __post_init__(self):
        if not (self.x_range[1] > self.x_range[0] and self.y_range[1] > self.y_range[0]):
            raise ValueError(f"empty traffic map extent x {self.x_range}, y {self.y_range}")
        if not self.cell_m > 0:
            raise ValueError(f"cell_m must be > 0, got {self.cell_m}")
        if not 0 < self.fg_levels < 255:
            raise ValueError(f"fg_levels must be in (0, 255), got {self.fg_levels}")
        if self.min_blob_px < 1 or self.min_gap_frames < 1:
            raise ValueError("min_blob_px and min_gap_frames must be >= 1")
        if not 0.0 <= self.gap_fraction < 0.2:
            raise ValueError(f"gap_fraction must be in [0, 0.2), got {self.gap_fraction}")
        if not (self.smooth_m >= 0 and self.heading_smooth_m > 0):
            raise ValueError(f"smooth_m must be >= 0 and heading_smooth_m > 0, got {self.smooth_m}, "
                             f"{self.heading_smooth_m}")

    @property
    def grid(self) -> BevGrid:
        return BevGrid(tuple(self.x_range), tuple(self.y_range), 1.0 / self.cell_m)


@dataclass(frozen=True)
class TrafficMap:
    """A camera's traffic map (see the module docstring for the arrays).

    Attributes:
        camera_id: the camera.
        config: how it was built (its grid).
        occupancy, heading, coherence: (3, R, C) float32 per group.
        per_frame: (3,) mean road users per frame per group.
        front: (H, W) bool scenery in front of the traffic; front_range: (H, W) float32 metres.
        provenance: frames, blobs, boxes used (JSON-able).
        shadow: (7,) float32 the shadow model (:meth:`ShadowModel.as_array`), all NaN for none.
    """

    camera_id: str
    config: TrafficMapConfig
    occupancy: np.ndarray
    heading: np.ndarray
    coherence: np.ndarray
    per_frame: np.ndarray
    front: np.ndarray
    front_range: np.ndarray
    provenance: dict = field(default_factory=dict)
    shadow: np.ndarray = field(default_factory=lambda: np.full(7, np.nan, np.float32))

    @property
    def shadow_model(self) -> ShadowModel | None:
        """The camera's sun shadows, or None when its frames showed none."""
        return ShadowModel.from_array(self.shadow)

    @property
    def sha256(self) -> str:
        """Hash of the map's arrays: the background row records it, so a changed map changes the
        background set's manifest (and so reruns what composes on it)."""
        digest = hashlib.sha256()
        for array in (self.occupancy, self.heading, self.coherence, self.per_frame, self.front, self.front_range,
                      self.shadow):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()

    @property
    def grid(self) -> BevGrid:
        return self.config.grid

    def cells(self, xy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, col, inside) of the cells holding ground points ``xy`` (..., 2)."""
        return _cells(self.config, xy)

    def cell_centres(self, rows, cols) -> np.ndarray:
        """(..., 2) ground points (x, y) at the centres of cells ``(rows, cols)``."""
        x = self.config.x_range[1] - (np.asarray(rows) + 0.5) * self.config.cell_m
        y = self.config.y_range[1] - (np.asarray(cols) + 0.5) * self.config.cell_m
        return np.stack([x, y], axis=-1)

    def occupancy_at(self, group: int, xy) -> np.ndarray:
        """(...) occupancy of ``group`` at ground points ``xy`` (..., 2) relative to its busiest cells (0 outside)."""
        r, c, inside = self.cells(xy)
        return np.where(inside, self.occupancy[group][r, c], 0.0) / max(self.reference(group), 1e-9)

    def reference(self, group: int) -> float:
        """The 99th percentile of ``group``'s nonzero occupancy (what "busy" means for it)."""
        occ = self.occupancy[group]
        nonzero = occ[occ > 0]
        return float(np.percentile(nonzero, 99)) if nonzero.size else 0.0


class TrafficAccumulator:
    """Collects a camera's frames' blobs and boxes; :meth:`finish` makes the :class:`TrafficMap`.

    ``add(frame, background, objects, known)``: frame and background (H, W, 3) uint8, the
    frame's objects (its row's boxes in the camera's ground frame, possibly none) and the
    pixels they cover (or None).
    """

    def __init__(self, camera_id: str, camera: Camera, config: TrafficMapConfig):
        self.camera_id, self.camera, self.config = camera_id, camera, config
        h, w = camera.height, camera.width
        rows, cols = config.grid.size[1], config.grid.size[0]
        self.counts = np.zeros((3, rows, cols), np.float64)
        self.axial = np.zeros((3, 2, rows, cols), np.float64)  # box heading votes (cos 2 psi, sin 2 psi)
        self.box_counts = np.zeros((3, rows, cols), np.float64)
        self.covered = np.zeros((h, w), np.int32)
        self.gaps = np.zeros((h, w), np.int32)
        self.gap_range = np.full((h, w), np.inf, np.float32)
        self.frames = self.blobs = self.boxes = 0
        self.shadows = ShadowAccumulator(camera)

    def _splat(self, xy: np.ndarray, groups: np.ndarray, yaw: np.ndarray | None = None) -> None:
        r, c, inside = _cells(self.config, xy)
        for k in np.flatnonzero(inside & (groups >= 0)):
            self.counts[groups[k], r[k], c[k]] += 1.0
            if yaw is not None:
                self.axial[groups[k], :, r[k], c[k]] += (np.cos(2 * yaw[k]), np.sin(2 * yaw[k]))
                self.box_counts[groups[k], r[k], c[k]] += 1.0

    def add(self, frame: np.ndarray, background: np.ndarray, objects: Objects, known: np.ndarray | None) -> None:
        """Add one frame; ``known`` (H, W) bool pixels of its boxes (not counted again as blobs) or None."""
        cfg, cam = self.config, self.camera
        self.frames += 1
        boxes = np.asarray(objects.boxes, dtype=np.float64).reshape(-1, 7)
        box_groups = group_index(objects.category)
        if len(boxes):
            self._splat(boxes[:, :2], box_groups, boxes[:, 6])
            self.boxes += len(boxes)
        diff = np.abs(frame.astype(np.int16) - background.astype(np.int16)).max(axis=-1) > cfg.fg_levels
        fg = cv2.morphologyEx(diff.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        gap_px = int(cfg.gap_fraction * cam.width)
        closed = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, np.ones((1, 2 * gap_px + 1), np.uint8)) if gap_px else fg
        self.covered += fg.astype(bool)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8)
        if n <= 1:
            self.shadows.add(frame, background, boxes[:, :2], box_groups, fg.astype(bool))
            return
        x, y, bw, bh, area = (stats[1:, i] for i in range(5))
        feet_uv = np.column_stack([x + (bw - 1) / 2.0, y + bh - 1.0])
        feet, ok = cam.ground_points_of_pixels(feet_uv)
        depth = cam.ground_to_cam(feet)[:, 2]
        ok &= (area >= cfg.min_blob_px) & (depth > 1.0)
        if known is not None and known.any():
            on_known = np.bincount(labels[known].ravel(), minlength=n)[1:]
            ok &= on_known < 0.5 * area
        width_m = bw * depth / cam.K[0, 0]
        height_m = bh * depth / cam.K[1, 1]
        groups = blob_groups(width_m, height_m)
        ok &= groups >= 0
        ray = feet[:, :2] / np.maximum(np.linalg.norm(feet[:, :2], axis=1, keepdims=True), 1e-9)
        centres = feet[:, :2] + ray * np.array(HALF_DEPTH_M)[np.maximum(groups, 0)][:, None]
        self._splat(centres[ok], groups[ok])
        self.blobs += int(ok.sum())
        self.shadows.add(frame, background, np.concatenate([boxes[:, :2], centres[ok]]),
                         np.concatenate([box_groups, groups[ok]]), fg.astype(bool))
        gaps = closed.astype(bool) & ~fg.astype(bool)
        if gaps.any():
            ranges = np.r_[np.inf, np.where(ok, np.linalg.norm(centres, axis=1), np.inf)].astype(np.float32)
            gap_range = ranges[labels]  # (H, W) range of the blob each pixel belongs to
            seen = gaps & np.isfinite(gap_range)
            self.gaps += seen
            np.minimum(self.gap_range, np.where(seen, gap_range, np.inf), out=self.gap_range)

    def finish(self) -> TrafficMap:
        """The traffic map of the frames added so far."""
        cfg = self.config
        sigma = cfg.smooth_m / cfg.cell_m
        occupancy = np.stack([_smoothed(c, sigma) for c in self.counts]).astype(np.float32)
        heading = np.zeros_like(occupancy)
        coherence = np.zeros_like(occupancy)
        for g in range(3):
            votes = np.stack([_smoothed(a, sigma) for a in self.axial[g]])  # (2, R, C)
            box_weight = _smoothed(self.box_counts[g], sigma)
            heading_sigma = cfg.heading_smooth_m / cfg.cell_m
            tensor_heading, tensor_coherence = _stretch_direction(_smoothed(self.counts[g], heading_sigma),
                                                                  heading_sigma)
            from_boxes = box_weight > 0.05
            box_heading = 0.5 * np.arctan2(votes[1], votes[0])
            box_coherence = np.hypot(votes[0], votes[1]) / np.maximum(box_weight, 1e-9)
            heading[g] = np.where(from_boxes, box_heading, tensor_heading) % np.pi
            coherence[g] = np.where(from_boxes, np.clip(box_coherence, 0, 1), tensor_coherence)
        front = (self.gaps >= cfg.min_gap_frames) & (self.covered == 0)
        provenance = {"frames": self.frames, "blobs": self.blobs, "boxes": self.boxes,
                      "blob_road_users": BLOB_ROAD_USERS, "front_pixels": int(front.sum()),
                      "config": _jsonable(asdict(cfg))}
        from_boxes = self.box_counts.sum(axis=(1, 2))
        per_frame = (from_boxes + BLOB_ROAD_USERS * (self.counts.sum(axis=(1, 2)) - from_boxes)) / max(self.frames, 1)
        front_range = np.where(front, self.gap_range, np.inf).astype(np.float32)
        shadow = self.shadows.finish()
        provenance["shadow"] = None if shadow is None else _jsonable(asdict(shadow))
        return TrafficMap(self.camera_id, cfg, occupancy, heading.astype(np.float32), coherence.astype(np.float32),
                          per_frame.astype(np.float32), front, front_range, provenance,
                          np.full(7, np.nan, np.float32) if shadow is None else shadow.as_array())


def blob_groups(width_m, height_m) -> np.ndarray:
    """(N,) class group of blobs from their size (m) at their range, -1 for noise.

    Pedestrians are narrow and upright, cyclists narrow-ish and about as tall as long,
    vehicles wide. Shadows and merged road users blur this: it is a prior, not a detector.

    >>> blob_groups(np.array([0.7, 1.6, 4.5, 0.2]), np.array([1.7, 1.7, 1.6, 0.3])).tolist()
    [1, 2, 0, -1]
    """
    width_m, height_m = np.asarray(width_m, dtype=np.float64), np.asarray(height_m, dtype=np.float64)
    out = np.full(width_m.shape, -1)
    vehicle = (width_m >= 1.2) & (height_m >= 0.8)
    cyclist = (width_m < 2.2) & (width_m >= 1.0) & (height_m >= 0.9 * width_m) & (height_m >= 1.2)
    pedestrian = (width_m < 1.0) & (width_m >= 0.3) & (height_m >= 1.3 * width_m) & (height_m >= 1.0)
    out[vehicle] = 0
    out[cyclist] = 2
    out[pedestrian] = 1
    return out


def _cells(config: TrafficMapConfig, xy):
    grid = config.grid
    colrow = np.floor(grid.to_pixels(xy) + 0.5).astype(int)
    cols, rows = grid.size
    inside = (colrow[..., 0] >= 0) & (colrow[..., 0] < cols) & (colrow[..., 1] >= 0) & (colrow[..., 1] < rows)
    return np.clip(colrow[..., 1], 0, rows - 1), np.clip(colrow[..., 0], 0, cols - 1), inside


def _smoothed(values: np.ndarray, sigma: float) -> np.ndarray:
    if sigma <= 0:
        return values.astype(np.float64)
    return cv2.GaussianBlur(values.astype(np.float64), (0, 0), sigma)


def _stretch_direction(occupancy: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """(R, C) axial direction (rad, ground frame) along which ``occupancy`` stretches, and its coherence.

    Cells are indexed ``row = (x_max - x) / cell``, ``col = (y_max - y) / cell``, so the
    gradient along x is minus the row gradient and along y minus the column gradient.
    The strip's direction is perpendicular to the dominant gradient direction.
    """
    gx, gy = -np.gradient(occupancy.astype(np.float64), axis=0), -np.gradient(occupancy.astype(np.float64), axis=1)
    s = max(2.0 * sigma, 1.0)
    jxx, jyy, jxy = _smoothed(gx * gx, s), _smoothed(gy * gy, s), _smoothed(gx * gy, s)
    gradient_dir = 0.5 * np.arctan2(2 * jxy, jxx - jyy)
    coherence = np.sqrt((jxx - jyy) ** 2 + 4 * jxy ** 2) / np.maximum(jxx + jyy, 1e-12)
    return (gradient_dir + np.pi / 2) % np.pi, np.clip(coherence, 0.0, 1.0)


def _jsonable(value):
    """``value`` as JSON would give it back (tuples become lists)."""
    return json.loads(json.dumps(value))


def traffic_map_path(backgrounds_dir, camera_id: str) -> Path:
    """Where ``ssdg extract-bg`` writes ``camera_id``'s traffic map inside its output folder."""
    return Path(backgrounds_dir) / TRAFFIC_DIR / f"{file_stem(camera_id)}.npz"


def save_traffic_map(path: Path, tmap: TrafficMap) -> None:
    """Write ``tmap`` to ``path`` (.npz, atomically; its folder is made)."""
    buf = io.BytesIO()
    meta = {"camera_id": tmap.camera_id, "config": _jsonable(asdict(tmap.config)), "provenance": tmap.provenance}
    np.savez_compressed(buf, occupancy=tmap.occupancy, heading=tmap.heading, coherence=tmap.coherence,
                        per_frame=tmap.per_frame, front=tmap.front, front_range=tmap.front_range,
                        shadow=tmap.shadow, meta=np.array(json.dumps(meta)))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(path, buf.getvalue())


def _per_frame_of(stored: np.ndarray, provenance: dict) -> np.ndarray:
    """``per_frame`` as this version counts it (:data:`BLOB_ROAD_USERS` road users per blob). A map
    stored before blobs were weighted counted each as one: its counts are scaled by the ratio of
    the two totals (``provenance`` ``boxes`` and ``blobs``), exact for the total, not per group."""
    if "blob_road_users" in provenance:
        return stored
    boxes, blobs = provenance.get("boxes", 0), provenance.get("blobs", 0)
    if boxes + blobs == 0:
        return stored
    return (stored * (boxes + BLOB_ROAD_USERS * blobs) / (boxes + blobs)).astype(np.float32)


def load_traffic_map(path) -> TrafficMap:
    """The :class:`TrafficMap` stored at ``path``; DataError naming the file when it is missing or damaged."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no traffic map (rerun `ssdg extract-bg`, or compose with --placement source)")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            cfg = meta["config"]
            config = TrafficMapConfig(**{**cfg, "x_range": tuple(cfg["x_range"]), "y_range": tuple(cfg["y_range"])})
            shadow = z["shadow"] if "shadow" in z.files else np.full(7, np.nan, np.float32)  # older maps: none
            return TrafficMap(meta["camera_id"], config, z["occupancy"], z["heading"], z["coherence"],
                              _per_frame_of(z["per_frame"], meta["provenance"]), z["front"], z["front_range"],
                              meta["provenance"], shadow)
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise DataError(f"{path}: damaged traffic map ({err})") from None


def traffic_picture(tmap: TrafficMap, background: np.ndarray, camera: Camera) -> np.ndarray:
    """(H', W', 3) uint8 RGB picture: the BEV map (left) and the image view (right).

    BEV: occupancy per group (vehicles red, pedestrians green, cyclists blue, brightness
    by occupancy) with a tick along the mapped heading every few metres. Image view: the
    background with the occupancy drawn where it lies on the ground and the
    scenery-in-front pixels in yellow.
    """
    colours = np.array([(255, 70, 50), (60, 230, 80), (70, 140, 255)], np.float64)
    rel = np.stack([np.clip(tmap.occupancy[g] / max(tmap.reference(g), 1e-9), 0, 1) for g in range(3)])
    bev = np.clip(np.einsum("grc,gk->rck", rel, colours), 0, 255).astype(np.uint8)
    bev = cv2.resize(bev, None, fx=4, fy=4, interpolation=cv2.INTER_NEAREST)
    step = max(1, int(round(4.0 / tmap.config.cell_m)))
    for g in range(3):
        rows, cols = np.nonzero(rel[g][::step, ::step] > 0.2)
        for r, c in zip(rows * step, cols * step):
            a = tmap.heading[g, r, c]
            dr, dc = -np.cos(a) * 6, -np.sin(a) * 6  # x up the picture, y to the left
            centre = (4 * c + 2, 4 * r + 2)
            cv2.line(bev, (int(centre[0] - dc), int(centre[1] - dr)), (int(centre[0] + dc), int(centre[1] + dr)),
                     (255, 255, 255), 1, cv2.LINE_AA)
    h, w = background.shape[:2]
    vs, us = np.mgrid[0:h, 0:w]
    ground, ok = camera.ground_points_of_pixels(np.stack([us, vs], axis=-1).astype(np.float64))
    view = background.astype(np.float64)
    for g in range(3):
        occ = np.where(ok, np.clip(tmap.occupancy_at(g, ground[..., :2]), 0, 1), 0.0)
        view = view * (1 - 0.6 * occ[..., None]) + 0.6 * occ[..., None] * colours[g]
    view[tmap.front] = (255, 230, 0)
    view = view.astype(np.uint8)
    scale = bev.shape[0] / h
    view = cv2.resize(view, (int(round(w * scale)), bev.shape[0]), interpolation=cv2.INTER_AREA)
    return np.concatenate([bev, np.full((bev.shape[0], 6, 3), 255, np.uint8), view], axis=1)
