"""Composition of rectified instances onto a background (paper Eq. 13-15).

Candidates come from the rectified layers as they are (``--placement source``, the
paper) or turned onto the background's traffic map (``--placement traffic``,
:mod:`sgv3d_data.pipeline.placement`); both then go through the same gates and pasting.

All inputs are in the background's camera: rectified source images (H, W, 3) uint8,
their valid masks (H, W) bool and instance masks (H, W) uint16, objects in the
background's ground frame. An instance is *accepted* when its 2D box has IoU < T_iou
with every placed box and its BEV footprint overlaps no placed footprint (two objects
cannot share the road). Accepted instances are pasted far to near, so nearer ones
occlude farther ones; each object's visible mask, 2D box and occlusion level are then
recomputed and objects left with no visible pixel are dropped.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import bev_footprints
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.pipeline.completeness import whole_picks
from sgv3d_data.pipeline.lighting import LIGHT_MODES, with_gain
from sgv3d_data.pipeline.masks import box_window, boxes_from_instance, grown_hull_in_window, occlusion_level
from sgv3d_data.pipeline.overlap import box_iou, footprints_overlap
from sgv3d_data.pipeline.placement import MAX_STEP_ERROR_PX
from sgv3d_data.pipeline.shadows import ShadowModel, cast_shadows
from sgv3d_data.sample import Objects

#: Pasted pixels may lie this far (pixels) outside their object's projected hull (nearest-neighbour warping).
HULL_TOLERANCE_PX = 1

#: Widest allowed feathered edge (pixels): the background must stay untouched outside instances.
MAX_FEATHER_PX = 3
#: Where instances go: on the background's traffic map, or where they stood (the paper).
PLACEMENTS = ("traffic", "source")
#: Whether pasted instances cast no shadow (``none``, the paper, the default) or the background camera's sun
#: shadow (``cast``).
SHADOW_MODES = ("cast", "none")
#: Largest ``density`` (objects per image relative to the traffic map's road users per frame).
MAX_DENSITY = 10.0
#: Largest ``max_step_error_px``: beyond it a moved instance's label misses its pixels by more than
#: the p90 the composition aims for (3 px).
MAX_STEP_ERROR_LIMIT_PX = 3.0


@dataclass(frozen=True)
class ComposeConfig:
    """How ``ssdg compose`` builds each image.

    Attributes:
        t_iou: an instance is accepted only when its 2D IoU with every placed box is below this.
        sources_per_image: at most this many rectified sources (N_s) are drawn per image.
        images_per_background: images per background camera (None: one per N_s sources).
        feather_px: width of the alpha ramp at each pasted instance's inner edge (0 = hard edge).
        light: "placed" (the gain over the source instances compose places on this background)
            or "match" (over all of a source camera's instances) scales each pasted instance's
            colours by its layer's ``gain`` (the new camera's light, ``lighting``); "none" pastes
            them unchanged, as the paper does.
        image_format: encoding of the composed images ("png" keeps the background exact).
        placement: "traffic" (instances turned onto the background's traffic map,
            :mod:`sgv3d_data.pipeline.placement`) or "source" (the paper's Eq. 10/11: each
            instance stays where it stood relative to its own camera, ``sources_per_image``
            sources per image).
        density: with ``traffic``, objects per image relative to the road users per frame
            of the traffic map (1.0: as many as the camera's own frames show, the map's
            estimate: ``traffic_map.BLOB_ROAD_USERS`` per blob, one per box).
        max_step_error_px: with ``traffic``, the largest label-corner error (px) that moving an
            instance along its ray toward a spot's range may leave (the turn leaves none).
        whole_instances: paste only instances that are whole (``completeness.whole_picks``: not cut
            by a source border inside the image, their source occluders pasted with them; with
            ``traffic``, where each instance moves alone: none with a source occluder);
            False pastes every accepted instance, as the paper does.
        shadow: "none" pastes instances without shadow, as the paper does; "cast" darkens the
            ground in each pasted box's sun shadow, by the background camera's shadow model
            (:mod:`sgv3d_data.pipeline.shadows`, found by ``ssdg extract-bg`` with its traffic map;
            none is cast where it found none). Not the default: on the convergence benchmark it
            did not change the loop's student (docs/results.md).
    """

    t_iou: float = 0.25
    sources_per_image: int = 3
    images_per_background: int | None = 40
    feather_px: int = 0
    light: str = "placed"
    image_format: str = "png"
    placement: str = "traffic"
    density: float = 1.0
    max_step_error_px: float = MAX_STEP_ERROR_PX
    whole_instances: bool = True
    shadow: str = "none"

    def __post_init__(self):
        if not 0.0 < self.t_iou <= 1.0:
            raise ValueError(f"t_iou must be in (0, 1], got {self.t_iou}")
        if self.sources_per_image < 1:
            raise ValueError(f"sources_per_image must be >= 1, got {self.sources_per_image}")
        if self.images_per_background is not None and self.images_per_background < 1:
            raise ValueError(f"images_per_background must be >= 1, got {self.images_per_background}")
        if not 0 <= self.feather_px <= MAX_FEATHER_PX:
            raise ValueError(f"feather_px must be in [0, {MAX_FEATHER_PX}], got {self.feather_px}")
        if self.image_format not in ("png", "jpeg"):
            raise ValueError(f"image_format must be png or jpeg, got {self.image_format!r}")
        if self.light not in LIGHT_MODES:
            raise ValueError(f"light must be one of {', '.join(LIGHT_MODES)}, got {self.light!r}")
        if self.shadow not in SHADOW_MODES:
            raise ValueError(f"shadow must be one of {', '.join(SHADOW_MODES)}, got {self.shadow!r}")
        if self.placement not in PLACEMENTS:
            raise ValueError(f"placement must be traffic or source, got {self.placement!r}")
        if not 0.0 < self.density <= MAX_DENSITY:
            raise ValueError(f"density must be in (0, {MAX_DENSITY}], got {self.density}")
        if not 0.0 <= self.max_step_error_px <= MAX_STEP_ERROR_LIMIT_PX:
            raise ValueError(f"max_step_error_px must be in [0, {MAX_STEP_ERROR_LIMIT_PX:g}], got {self.max_step_error_px}")


@dataclass(frozen=True)
class SourceLayer:
    """One rectified source in the background's camera.

    Attributes:
        image: (H, W, 3) uint8.
        valid: (H, W) bool real-content pixels.
        instance: (H, W) uint16, id k = ``objects[k - 1]``.
        objects: its objects (background ground frame).
        depths: (N,) distance of each object from the camera (m).
        occluders: per object, the objects of this layer hiding part of it in its source
            (-1: one that cannot be pasted); None when unknown.
        cut: (N,) bool objects cut by their source's edge inside this image; None when unknown.
        gain: (3,) per-channel colour gain to the new camera's light (``lighting``); None: none.
    """

    image: np.ndarray
    valid: np.ndarray
    instance: np.ndarray
    objects: Objects
    depths: np.ndarray
    occluders: list[list[int]] | None = None
    cut: np.ndarray | None = None
    gain: np.ndarray | None = None


@dataclass(frozen=True)
class Composite:
    """A composed image.

    Attributes:
        image: (H, W, 3) uint8.
        instance: (H, W) uint16, id k = ``objects[k - 1]``.
        objects: the visible placed objects, ``box2d`` from their visible pixels.
        placed: (source index, object index) of each object in ``objects``.
        rejected_iou, rejected_bev: candidates refused by each gate.
        skipped_cut, skipped_hole: accepted instances left out as cut by a source border, or
            as pasted without their source occluder (``whole_instances``).
        shadow_pixels: background pixels darkened by the pasted objects' shadows.
    """

    image: np.ndarray
    instance: np.ndarray
    objects: Objects
    placed: list[tuple[int, int]]
    rejected_iou: int
    rejected_bev: int
    skipped_cut: int = 0
    skipped_hole: int = 0
    shadow_pixels: int = 0


def accept_instances(boxes2d, footprints, t_iou: float) -> tuple[np.ndarray, int, int]:
    """Greedy gate over candidates in the given order (Eq. 13-15).

    boxes2d: (M, 4) xyxy; footprints: (M, 4, 2) BEV polygons. Returns the accepted
    indices and the numbers refused by the IoU gate and by the BEV gate.
    """
    boxes2d = np.asarray(boxes2d, dtype=np.float64).reshape(-1, 4)
    footprints = np.asarray(footprints, dtype=np.float64).reshape(-1, 4, 2)
    accepted: list[int] = []
    n_iou = n_bev = 0
    for i in range(len(boxes2d)):
        if accepted and (box_iou(boxes2d[i], boxes2d[accepted]) >= t_iou).any():
            n_iou += 1
        elif accepted and footprints_overlap(footprints[i], footprints[accepted]).any():
            n_bev += 1
        else:
            accepted.append(i)
    return np.array(accepted, dtype=int), n_iou, n_bev


def _alpha(mask: np.ndarray, feather_px: int) -> np.ndarray:
    """(h, w) float32 paste weights: 1 inside ``mask``, ramping down over its inner ``feather_px`` edge, 0 outside.

    ``mask`` must have a margin of at least one False pixel where the object's edge lies.
    """
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 3)
    return np.clip(dist / (feather_px + 1), 0.0, 1.0) * mask


@dataclass(frozen=True)
class Candidate:
    """One object to paste, with its pixels in a window of the image.

    Attributes:
        layer, index: which source layer and which of its objects it comes from.
        rows, cols: the window (slices of the (H, W) image) around its 2D box.
        mask: (h', w') bool, its pixels inside the window.
        pixels: (h', w', 3) uint8, its colours in the window (of the layer's image, or the
            relocated ones), in the new camera's light when compose matches it.
        objects: the object (one row; background ground frame, ``box2d`` bounding ``mask``).
        depth: its distance from the camera centre (m).
    """

    layer: int
    index: int
    rows: slice
    cols: slice
    mask: np.ndarray
    pixels: np.ndarray
    objects: Objects
    depth: float


def lit(pixels: np.ndarray, layer: SourceLayer, config: ComposeConfig) -> np.ndarray:
    """``pixels`` (h, w, 3) uint8 of ``layer`` in the new camera's light (``config.light``, the layer's gain)."""
    if config.light != "none" and layer.gain is not None:
        return with_gain(pixels, layer.gain)
    return pixels


def candidates(layers: list[SourceLayer], h: int, w: int, margin: int, config: ComposeConfig,
               rng: np.random.Generator | None = None) -> list[Candidate]:
    """Stage 1 (``--placement source``): every object of every layer with at least one valid mask pixel.

    In layer-then-object order, shuffled by ``rng`` when given. Windows reach ``margin``
    pixels beyond each 2D box (room for a feathered edge); pixels in the light ``config`` asks for.
    """
    out = []
    for j, layer in enumerate(layers):
        for k in range(len(layer.objects)):
            rows, cols = box_window(layer.objects.box2d[k], h, w, margin)
            mask = (layer.instance[rows, cols] == k + 1) & layer.valid[rows, cols]  # (h', w') crop
            if mask.any():
                out.append(Candidate(j, k, rows, cols, mask, lit(layer.image[rows, cols], layer, config),
                                     layer.objects.select([k]), float(layer.depths[k])))
    if rng is not None:
        out = [out[i] for i in rng.permutation(len(out))]
    return out


def accepted(cands: list[Candidate], t_iou: float) -> tuple[list[Candidate], int, int]:
    """Stage 2: the candidates passing the IoU and BEV gates (:func:`accept_instances`), in order.

    Also returns the numbers refused by each gate.
    """
    boxes2d = np.array([c.objects.box2d[0] for c in cands]).reshape(-1, 4)
    feet = bev_footprints(np.array([c.objects.boxes[0] for c in cands]).reshape(-1, 7))
    keep, n_iou, n_bev = accept_instances(boxes2d, feet, t_iou)
    return [cands[i] for i in keep], n_iou, n_bev


def clipped_to_hulls(cands: list[Candidate], camera: Camera) -> list[Candidate]:
    """Stage 3: each mask clipped to its object's projected hull grown by ``HULL_TOLERANCE_PX``.

    So no pasted pixel lies outside its 3D box. Objects reaching behind the near plane
    keep their masks.
    """
    out = []
    for c in cands:
        proj = project_boxes(camera, c.objects.boxes)
        if (proj.depth[0] > NEAR_PLANE_M).all():
            c = replace(c, mask=c.mask & grown_hull_in_window(proj.corners_uv[0], c.rows, c.cols, HULL_TOLERANCE_PX))
        out.append(c)
    return out


def behind_scenery(cands: list[Candidate], front_range: np.ndarray, margin_m: float = 2.0) -> list[Candidate]:
    """Stage 3b: each mask without the pixels of static scenery standing in front of it.

    ``front_range`` (H, W) float: per pixel the range (m, on the ground from the camera
    foot) of the nearest traffic seen passing behind static scenery there, inf where no
    scenery is known to stand in front (:class:`~sgv3d_data.pipeline.traffic_map.TrafficMap`).
    An object at ground range r loses the pixels where ``front_range < r + margin_m``: it
    is at least about as far as traffic that was hidden there.
    """
    out = []
    for c in cands:
        r = float(np.hypot(*c.objects.boxes[0, :2]))
        hidden = front_range[c.rows, c.cols] < r + margin_m
        out.append(replace(c, mask=c.mask & ~hidden) if hidden.any() else c)
    return out


def far_to_near(cands: list[Candidate]) -> list[Candidate]:
    """The candidates sorted by decreasing distance from the camera (stable)."""
    return sorted(cands, key=lambda c: -c.depth)


def pasted(background: np.ndarray, picks: list[Candidate],
           config: ComposeConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage 4: ``picks`` pasted onto a copy of ``background`` in the given order (far to near).

    Returns the image (H, W, 3) uint8, the instance mask (H, W) uint16 with id p + 1 where
    ``picks[p]`` stays on top, and each pick's pasted pixel count (P,).
    """
    h, w = background.shape[:2]
    image = background.copy()
    instance = np.zeros((h, w), np.uint16)
    full = np.zeros(len(picks), np.int64)
    for p, c in enumerate(picks):
        full[p] = c.mask.sum()
        dst, src = image[c.rows, c.cols], c.pixels  # view / crop (h', w', 3)
        if config.feather_px:
            a = _alpha(c.mask, config.feather_px)[..., None]
            dst[c.mask] = np.round(dst * (1 - a) + src * a)[c.mask].astype(np.uint8)
        else:
            dst[c.mask] = src[c.mask]
        instance[c.rows, c.cols][c.mask] = p + 1
    return image, instance, full


def visible_objects(instance: np.ndarray, picks: list[Candidate],
                    full: np.ndarray) -> tuple[np.ndarray, Objects, list[Candidate]]:
    """Stage 5: the picks left with visible pixels, their 2D boxes and occlusion recomputed.

    Returns the instance mask renumbered to the kept objects, the kept objects and their
    picks. An object's occlusion level is the larger of its source level (its mask already
    lacks what hid it there) and the level left by nearer pastes and scenery.
    """
    box2d, visible = boxes_from_instance(instance, len(picks))
    keep = np.flatnonzero(visible > 0)
    remap = np.zeros(len(picks) + 1, np.uint16)
    remap[keep + 1] = np.arange(1, len(keep) + 1)
    objects = Objects.concatenate([c.objects for c in picks]).select(keep) if picks else Objects()
    objects = objects.replace(box2d=box2d[keep],
                              occluded=np.maximum(objects.occluded, occlusion_level(visible[keep], full[keep])))
    return remap[instance], objects, [picks[i] for i in keep]


def shadowed(image: np.ndarray, instance: np.ndarray, objects: Objects, camera: Camera, shadow: ShadowModel,
             front_range: np.ndarray | None) -> tuple[np.ndarray, int]:
    """Stage 6: ``image`` with the ground in the sun shadows of the visible ``objects`` darkened
    (:func:`~sgv3d_data.pipeline.shadows.cast_shadows`) where no pasted object lies
    (``instance`` 0) and no scenery stands in front of the traffic (``front_range`` finite),
    and the number of darkened pixels. So no shadow falls on a pasted object, and an object
    hidden by nearer ones casts none."""
    ground = instance == 0
    if front_range is not None:
        ground &= ~np.isfinite(front_range)
    image, mask = cast_shadows(image, camera, objects.boxes, shadow, ground)
    return image, int(mask.sum())


def composed(background: np.ndarray, picks: list[Candidate], config: ComposeConfig, camera: Camera | None,
             front_range: np.ndarray | None, counts: tuple[int, int, int, int],
             shadow: ShadowModel | None = None) -> Composite:
    """Stages 3-6 for accepted ``picks``: :func:`clipped_to_hulls` (with ``camera``, the background's)
    -> :func:`far_to_near` -> :func:`behind_scenery` (with ``front_range``) -> :func:`pasted` ->
    :func:`visible_objects` -> :func:`shadowed` (with ``shadow`` and ``camera``, when
    ``config.shadow`` is "cast"). Full pixel counts (the occlusion reference) are taken after
    clipping to the hull, before scenery and nearer pastes hide parts. ``counts``: refused
    by the IoU and BEV gates, skipped as cut and as with a hole."""
    if camera is not None:
        picks = clipped_to_hulls(picks, camera)
    picks = far_to_near(picks)
    full = np.array([c.mask.sum() for c in picks], np.int64)
    if front_range is not None:
        picks = behind_scenery(picks, front_range)
    image, instance, _ = pasted(background, picks, config)
    instance, objects, placed = visible_objects(instance, picks, full)
    darkened = 0
    if config.shadow == "cast" and shadow is not None and camera is not None and len(objects):
        image, darkened = shadowed(image, instance, objects, camera, shadow, front_range)
    return Composite(image, instance, objects, [(c.layer, c.index) for c in placed], *counts, darkened)


def compose_candidates(background: np.ndarray, cands: list[Candidate], config: ComposeConfig,
                       camera: Camera | None = None, at_most: int | None = None,
                       front_range: np.ndarray | None = None, shadow: ShadowModel | None = None) -> Composite:
    """Paste ``cands`` (in their order of preference; whole ones, ``--placement traffic``) onto ``background``.

    :func:`accepted` by the IoU and BEV gates (the first ``at_most`` of them when given),
    then :func:`composed` (casting ``shadow``). The inputs are not changed.
    """
    picks, n_iou, n_bev = accepted(cands, config.t_iou)
    if at_most is not None:
        picks = picks[:at_most]
    return composed(background, picks, config, camera, front_range, (n_iou, n_bev, 0, 0), shadow)


def compose_layers(background: np.ndarray, layers: list[SourceLayer], config: ComposeConfig,
                   rng: np.random.Generator | None = None, camera: Camera | None = None,
                   shadow: ShadowModel | None = None) -> Composite:
    """Paste the accepted instances of ``layers`` onto ``background`` (H, W, 3) uint8 (``--placement source``).

    :func:`candidates` (shuffled by ``rng`` when given) -> :func:`accepted` by the IoU and
    BEV gates (then only whole instances, with ``config.whole_instances``) -> :func:`composed`
    (casting ``shadow``). The inputs are not changed.
    """
    h, w = background.shape[:2]
    cands = candidates(layers, h, w, config.feather_px + 1, config, rng)
    picks, n_iou, n_bev = accepted(cands, config.t_iou)
    n_cut = n_hole = 0
    if config.whole_instances:
        keep, n_cut, n_hole = whole_picks([(c.layer, c.index) for c in picks], [layer.occluders for layer in layers],
                                          [layer.cut for layer in layers])
        picks = [picks[p] for p in keep]
    return composed(background, picks, config, camera, None, (n_iou, n_bev, n_cut, n_hole), shadow)
