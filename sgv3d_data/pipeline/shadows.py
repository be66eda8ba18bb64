"""Sun shadows of a fixed camera: estimated from its unlabelled frames, cast by pasted instances.

A road user in sunlight darkens the ground beside it. An instance pasted from another
camera brings no shadow (its mask holds only the object), so composed images show
shadow-free road users where the new camera's real ones cast one. This module gives each
camera a :class:`ShadowModel` and lets compose draw the shadow of every pasted box.

The model, in the camera's ground frame G (x forward, y left, z up; radians from +x toward
+y): a point at height ``z`` above the ground casts its shadow at ``xy + z * length_per_m *
(cos direction, sin direction)``, so ``length_per_m`` is the cotangent of the sun's
elevation; shadowed ground shows ``factor`` (3,) of its lit RGB. The shadow of a box is the
convex hull of its 8 corners' shadows (:func:`shadow_polygon`; the synthetic renderer does
the same with a road user's mesh vertices).

Estimation (:class:`ShadowAccumulator`, fed by ``ssdg extract-bg`` with the frames of the
traffic map): in each frame a pixel is *shadow-like* when it is darker than the background
by the same ratio in every channel (within ``max_spread``), a ratio in ``ratio_range``.
Each road user the traffic map finds (blob or box centre, class group) votes for every
candidate (direction, length): at sample points on the ground where a road user of its
group would have its shadow (``FRACTIONS`` of the shadow's length past its half extent,
some past the tip), whether the pixel is shadow-like, leaving out points on its own body.
Dark road users are shadow-like too, so only the votes in the ratio bins around the most
common ratio on a direction-blind ring around the road users count. The direction is the
one whose shadows are most shadow-like and least so past their tips; the length
(:func:`shadow_length`) the furthest reach along it where the share of shadow-like points
is still half way between the shadow's and the ring's; the factor the ring's mean
per-channel ratio in those bins. When the share inside the shadows is under ``min_lift``
times the ring's, the camera has no shadow model (an overcast sky, a camera at night, too
few road users) and nothing is cast.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import box_corners
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera

#: Nominal height, half extent along the shadow and half width across it (m) of each class group
#: (vehicle, pedestrian, cyclist) for the sample points of the estimate: where a typical road user's
#: shadow falls. The half extent lies between half a length and half a width, as the shadow may point
#: any way from the heading (a vehicle's 2.2 m gave 0.5 against a true 0.98 per metre on the synthetic
#: check's camera whose shadows fall across its road, 1.55 m gave 0.75).
GROUP_SIZE_M = ((1.6, 1.55, 0.9), (1.7, 0.25, 0.25), (1.7, 0.55, 0.3))
#: Candidate shadow directions (rad) and lengths per metre of height (cot of sun elevations 80 to 9 deg).
DIRECTIONS = np.deg2rad(np.arange(0.0, 360.0, 5.0))
LENGTHS_PER_M = np.arange(0.25, 6.01, 0.25)
#: Ratio bins (shadowed / lit) of the votes.
RATIO_BINS = np.linspace(0.2, 0.95, 31)
#: Where along the shadow (fraction of its length past the road user's half length) the sample points
#: lie inside it and just past its tip, and across it (fraction of its half width).
FRACTIONS = np.array([0.35, 0.6, 0.85, 1.2, 1.45])
INSIDE = FRACTIONS < 1.0
_ACROSS = np.array([-0.6, 0.0, 0.6])


@dataclass(frozen=True)
class ShadowModel:
    """A camera's sun shadows (see the module docstring).

    Attributes:
        direction: where shadows point on the ground (rad in G, from +x toward +y).
        length_per_m: shadow length on the ground per metre of height (cot of the sun's elevation).
        factor: (3,) shadowed / lit RGB of the ground.
        score: share of shadow-like pixels at the winning candidate's sample points.
        baseline: share of shadow-like pixels on the direction-blind ring (what the score is compared to).
    """

    direction: float
    length_per_m: float
    factor: tuple[float, float, float]
    score: float = 0.0
    baseline: float = 0.0

    def as_array(self) -> np.ndarray:
        """(7,) float32 [direction, length_per_m, factor r g b, score, baseline] (how maps store it)."""
        return np.array([self.direction, self.length_per_m, *self.factor, self.score, self.baseline], np.float32)

    @classmethod
    def from_array(cls, values) -> "ShadowModel | None":
        """The model stored by :meth:`as_array`; None for an empty or all-NaN array (no model)."""
        values = np.asarray(values, dtype=np.float64).ravel()
        if values.size != 7 or np.isnan(values).all():
            return None
        return cls(float(values[0]), float(values[1]), tuple(float(v) for v in values[2:5]),
                   float(values[5]), float(values[6]))


@dataclass(frozen=True)
class ShadowEstimateConfig:
    """How :class:`ShadowAccumulator` finds shadow-like pixels and decides.

    Attributes:
        ratio_range: a shadow-like pixel shows this range of its background's value (every channel).
        max_spread: its channels' ratios differ by at most this.
        min_darkening: and it is darker than the background by at least this many grey levels.
        ratio_window: bins on each side of the most common ratio whose votes count.
        min_lift: the winning share must be at least this many times the ring's share.
        min_points: fewer counted sample points than this: no model.
    """

    ratio_range: tuple[float, float] = (0.2, 0.95)
    max_spread: float = 0.08
    min_darkening: int = 6
    ratio_window: int = 3
    min_lift: float = 1.5
    min_points: int = 200

    def __post_init__(self):
        lo, hi = self.ratio_range
        if not 0.0 < lo < hi < 1.0:
            raise ValueError(f"ratio_range must satisfy 0 < lo < hi < 1, got {self.ratio_range}")
        if not (self.max_spread > 0 and self.min_darkening >= 0 and self.ratio_window >= 0):
            raise ValueError("max_spread must be > 0, min_darkening and ratio_window >= 0")
        if not (self.min_lift >= 1.0 and self.min_points >= 1):
            raise ValueError(f"min_lift must be >= 1 and min_points >= 1, got {self.min_lift}, {self.min_points}")


def shadow_ratio(frame: np.ndarray, background: np.ndarray, config: ShadowEstimateConfig) -> np.ndarray:
    """(H, W) float32 mean ratio frame / background of the shadow-like pixels, NaN elsewhere.

    frame, background: (H, W, 3) uint8 of one camera. The ``bgdiff`` segmenter has its own
    shadow test (a narrower ratio of the colour vectors' lengths and their direction), tuned
    to keep masks off shadows; this one keeps the ratio, which the votes are binned by, and
    the darkest shadows of a low sun.
    """
    f, b = frame.astype(np.float32), np.maximum(background.astype(np.float32), 1.0)
    ratio = f / b
    lo, hi = config.ratio_range
    like = ((ratio >= lo) & (ratio <= hi)).all(axis=-1)
    like &= (ratio.max(axis=-1) - ratio.min(axis=-1)) <= config.max_spread
    like &= (b - f).min(axis=-1) >= config.min_darkening
    return np.where(like, ratio.mean(axis=-1), np.nan).astype(np.float32)


def _unit(angle) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def sample_points(centres: np.ndarray, groups: np.ndarray, fractions: np.ndarray = INSIDE) -> np.ndarray:
    """(N, D, L, S, 2) ground points where road users at ``centres`` (N, 2) of class ``groups`` (N,)
    would have their shadow for each candidate direction D and length per metre L (S points each):
    ``fractions`` of the shadow's length past the road user's half length (> 1: past its tip)."""
    size = np.array(GROUP_SIZE_M)[groups]  # (N, 3) height, half length, half width
    u, n = _unit(DIRECTIONS), _unit(DIRECTIONS + np.pi / 2)  # (D, 2)
    along = size[:, None, 1, None] + fractions[None, None, :] * size[:, None, 0, None] * LENGTHS_PER_M[None, :, None]
    across = _ACROSS[None, :] * size[:, 2:3]  # (N, A)
    offset = (along[:, None, :, :, None, None] * u[None, :, None, None, None, :]
              + across[:, None, None, None, :, None] * n[None, :, None, None, None, :])  # (N, D, L, P, A, 2)
    n_obj = len(centres)
    return centres[:, None, None, None, :] + offset.reshape(n_obj, len(DIRECTIONS), len(LENGTHS_PER_M), -1, 2)


def ring_points(centres: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """(N, D, 2) ground points on a ring around each road user, a shadow length's middle away
    (for the direction-blind share the winner is compared to)."""
    size = np.array(GROUP_SIZE_M)[groups]
    radius = size[:, 1] + 0.6 * size[:, 0] * float(np.median(LENGTHS_PER_M))
    return centres[:, None, :] + radius[:, None, None] * _unit(DIRECTIONS)[None]


class ShadowAccumulator:
    """Votes of a camera's frames for its :class:`ShadowModel`; :meth:`finish` decides.

    ``add(frame, background, centres, groups, foreground)``: frame and background (H, W, 3)
    uint8, the frame's road users (ground centres (N, 2) m in G, class groups (N,) in 0-2) and
    its foreground (H, W) bool; foreground pixels that are not shadow-like are road users'
    bodies, never shadow samples (a road user hides the ground behind it).
    """

    def __init__(self, camera: Camera, config: ShadowEstimateConfig | None = None):
        self.camera, self.config = camera, config or ShadowEstimateConfig()
        bins = len(RATIO_BINS) - 1
        # votes per sample fraction, candidate and ratio bin; counted sample points
        self.hits = np.zeros((len(FRACTIONS), len(DIRECTIONS), len(LENGTHS_PER_M), bins), np.int64)
        self.counted = np.zeros((len(FRACTIONS), len(DIRECTIONS), len(LENGTHS_PER_M)), np.int64)
        self.ring_hits = np.zeros(bins, np.int64)
        self.ring_counted = 0
        self.rgb = np.zeros((bins, 3), np.float64)  # per ratio bin: summed per-channel ratios of the ring samples
        self.rgb_n = np.zeros(bins, np.int64)

    def _look_up(self, ratio: np.ndarray, body: np.ndarray, points: np.ndarray):
        """Ratio bin (-1: not shadow-like) and pixel (row, column) of the image at ground ``points`` (..., 2)."""
        cam = self.camera
        uv, depth = cam.project_ground(np.concatenate([points, np.zeros(points.shape[:-1] + (1,))], axis=-1))
        u, v = np.round(uv[..., 0]), np.round(uv[..., 1])
        inside = (depth > NEAR_PLANE_M) & (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
        ui, vi = np.where(inside, u, 0).astype(int), np.where(inside, v, 0).astype(int)
        counted = inside & ~body[vi, ui]
        r = ratio[vi, ui]
        b = np.digitize(r, RATIO_BINS) - 1
        b = np.where(counted & np.isfinite(r) & (b >= 0) & (b < len(RATIO_BINS) - 1), b, -1)
        return b, counted, (vi, ui)

    def add(self, frame: np.ndarray, background: np.ndarray, centres, groups, foreground: np.ndarray) -> None:
        centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
        groups = np.asarray(groups, dtype=int).reshape(-1)
        keep = groups >= 0
        centres, groups = centres[keep], groups[keep]
        if not len(centres):
            return
        ratio = shadow_ratio(frame, background, self.config)
        body = foreground & np.isnan(ratio)
        bins = len(RATIO_BINS) - 1
        candidate = np.arange(len(DIRECTIONS) * len(LENGTHS_PER_M)).reshape(1, len(DIRECTIONS), -1, 1)
        for f, fraction in enumerate(FRACTIONS):
            b, counted, _ = self._look_up(ratio, body, sample_points(centres, groups, fraction[None]))
            self.counted[f] += counted.sum(axis=(0, 3))  # (N, D, L, across) -> (D, L)
            vote = np.broadcast_to(candidate, b.shape)[b >= 0] * bins + b[b >= 0]  # (candidate, ratio bin) index
            self.hits[f] += np.bincount(vote, minlength=self.hits[f].size).reshape(self.hits[f].shape)
        rb, rcounted, (vi, ui) = self._look_up(ratio, body, ring_points(centres, groups))
        self.ring_counted += int(rcounted.sum())
        like = rb >= 0
        self.ring_hits += np.bincount(rb[like], minlength=bins)
        rgb = frame[vi[like], ui[like]].astype(np.float64) / np.maximum(background[vi[like], ui[like]], 1.0)
        np.add.at(self.rgb, rb[like], rgb)
        np.add.at(self.rgb_n, rb[like], 1)

    def finish(self) -> ShadowModel | None:
        """The camera's shadow model, or None when the frames show no consistent shadow."""
        cfg = self.config
        if self.ring_counted < cfg.min_points or not self.ring_hits.any():
            return None
        peak = int(np.argmax(self.ring_hits))
        window = slice(max(peak - cfg.ratio_window, 0), peak + cfg.ratio_window + 1)
        hits = self.hits[..., window].sum(axis=-1)  # (F, D, L)
        inside = hits[INSIDE].sum(axis=0) / np.maximum(self.counted[INSIDE].sum(axis=0), 1)
        past = hits[~INSIDE].sum(axis=0) / np.maximum(self.counted[~INSIDE].sum(axis=0), 1)
        contrast = inside - past  # in the shadow, and not past its tip
        contrast[(self.counted < cfg.min_points // 10).any(axis=0)] = -1.0
        d = int(np.unravel_index(int(np.argmax(contrast)), contrast.shape)[0])
        baseline = self.ring_hits[window].sum() / self.ring_counted
        length, score = shadow_length(hits[:, d], self.counted[:, d], baseline)
        if score < cfg.min_lift * baseline or score == 0.0:
            return None
        n = self.rgb_n[window].sum()
        factor = self.rgb[window].sum(axis=0) / max(n, 1)
        return ShadowModel(float(DIRECTIONS[d]), length, tuple(float(v) for v in factor), score, float(baseline))


def shadow_length(hits: np.ndarray, counted: np.ndarray, baseline: float) -> tuple[float, float]:
    """Length per metre of height of the shadows along one direction, and the share of
    shadow-like pixels inside them.

    ``hits``, ``counted`` (F, L): shadow-like and counted sample points at ``FRACTIONS[f] *
    LENGTHS_PER_M[l]`` metres past a road user's half length per metre of its height. Pooled
    into bins of that reach, the share of shadow-like points falls from the shadow's share
    to ``baseline`` past its tip; the length is the furthest bin still above half way.
    """
    reach = FRACTIONS[:, None] * LENGTHS_PER_M[None, :]  # (F, L)
    step = float(LENGTHS_PER_M[1] - LENGTHS_PER_M[0])
    bins = np.floor(reach / step).astype(int).ravel()
    got = np.bincount(bins, hits.ravel().astype(np.float64))
    total = np.bincount(bins, counted.ravel().astype(np.float64))
    share = np.where(total > 0, got / np.maximum(total, 1), np.nan)
    near = float(np.nanmax(share[:max(int(round(1.0 / step)), 1) + 1]))
    above = np.flatnonzero(share > 0.5 * (near + baseline))
    length = float(np.clip((above.max() + 1) * step if above.size else step, LENGTHS_PER_M[0], LENGTHS_PER_M[-1]))
    inside = reach.ravel() < length
    score = float(hits.ravel()[inside].sum() / max(counted.ravel()[inside].sum(), 1))
    return length, score


def shadow_polygon(box, model: ShadowModel) -> np.ndarray:
    """(K, 2) ground points (G, m): the convex hull of the shadows of ``box``'s (7,) 8 corners."""
    corners = box_corners(np.asarray(box, dtype=np.float64).reshape(1, 7))[0]  # (8, 3)
    height = corners[:, 2] - corners[:, 2].min()
    feet = corners[:, :2] + height[:, None] * model.length_per_m * _unit(model.direction)
    return cv2.convexHull(feet.astype(np.float32)).reshape(-1, 2).astype(np.float64)


def shadow_mask(camera: Camera, boxes, model: ShadowModel) -> np.ndarray:
    """(H, W) bool: the image pixels of the ground in the shadows of ``boxes`` (N, 7) in G.

    The polygon is cut at the near plane's ground trace; a shadow wholly behind the camera
    draws nothing.
    """
    mask = np.zeros((camera.height, camera.width), np.uint8)
    for box in np.asarray(boxes, dtype=np.float64).reshape(-1, 7):
        polygon = _in_front(camera, shadow_polygon(box, model))
        if len(polygon) < 3:
            continue
        uv, _ = camera.project_ground(np.column_stack([polygon, np.zeros(len(polygon))]))
        if not np.isfinite(uv).all() or np.abs(uv).max() > 1e5:
            continue
        hull = cv2.convexHull(np.round(uv * 16).astype(np.int32))
        cv2.fillConvexPoly(mask, hull, 1, lineType=cv2.LINE_8, shift=4)
    return mask > 0


def _in_front(camera: Camera, polygon: np.ndarray) -> np.ndarray:
    """``polygon`` (K, 2) on the ground clipped to the half plane in front of the camera's near plane."""
    depth = camera.ground_to_cam(np.column_stack([polygon, np.zeros(len(polygon))]))[:, 2] - 2 * NEAR_PLANE_M
    out = []
    for k in range(len(polygon)):
        a, b, da, db = polygon[k], polygon[(k + 1) % len(polygon)], depth[k], depth[(k + 1) % len(polygon)]
        if da >= 0:
            out.append(a)
        if (da >= 0) != (db >= 0):
            out.append(a + (b - a) * da / (da - db))
    return np.array(out).reshape(-1, 2)


def cast_shadows(image: np.ndarray, camera: Camera, boxes, model: ShadowModel,
                 ground: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``image`` (H, W, 3) uint8 with the ground in the shadows of ``boxes`` darkened by the model's
    factor, and the darkened pixels (H, W) bool. ``ground``: (H, W) bool pixels that may be
    darkened (None: all of each shadow polygon); the input is not changed."""
    mask = shadow_mask(camera, boxes, model)
    if ground is not None:
        mask &= ground
    out = image.copy()
    if mask.any():
        out[mask] = np.clip(np.round(out[mask] * np.asarray(model.factor, np.float32)), 0, 255).astype(np.uint8)
    return out, mask
