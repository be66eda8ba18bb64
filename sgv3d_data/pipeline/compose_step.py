"""``ssdg compose``: composed images per background camera from rectified sources.

Work items, in order: one per unusable rectified source (no instance mask, or a size
other than its camera's background: each is rejected with the reason), one per
background camera without sources, or (``--placement traffic``) without a traffic map
(rejected), then ``images_per_background`` images per camera with sources. Sources
without objects (a frame where the teacher found nothing) would fill source slots with
nothing: they are left out of the pools and counted. Image j of a camera draws with the
item's generator, so it depends only on ``--seed`` and its index:

* ``source``: ``sources_per_image`` sources, their candidates shuffled (the paper);
* ``traffic``: its slots on the camera's traffic map and an instance for each from the
  whole pool (:func:`~sgv3d_data.pipeline.placement.plan_placements`), each turned there
  (:func:`~sgv3d_data.pipeline.relocate.relocate`); pasted pixels stay behind the
  scenery that the map found in front of the traffic. The slots are planned with the
  items (:func:`plan_items`), so the light gain can compare with the instances that
  the images will hold (:func:`placed_weights`).

With ``shadow="cast"`` both placements darken the ground in each pasted box's sun shadow,
by the shadow model of the camera's traffic map (:mod:`~sgv3d_data.pipeline.shadows`); a
camera whose map found none, or has no map (``source``), gets no shadow. Each row records
the model it used (``shadow_model``) and the darkened pixels (``shadow_pixels``).
"""
from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from sgv3d_data.errors import DataError, Rejected
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.imageio import encode_instance_mask, encode_rgb
from sgv3d_data.jobs import ItemContext, JobOptions, JobResult, run_shard_job
from sgv3d_data.pipeline.compose import (
    Candidate,
    ComposeConfig,
    Composite,
    SourceLayer,
    compose_candidates,
    compose_layers,
    lit,
)
from sgv3d_data.pipeline.lighting import layer_gain, object_colours, pooled_colours
from sgv3d_data.pipeline.masks import object_depths
from sgv3d_data.pipeline.placement import InstancePool, Placement, plan_placements
from sgv3d_data.pipeline.relocate import relocate, step_error_px, turned_boxes
from sgv3d_data.pipeline.shadows import ShadowModel
from sgv3d_data.pipeline.traffic_map import TrafficMap, load_traffic_map, traffic_map_path
from sgv3d_data.pipeline.rows import (
    BackgroundRows,
    Memo,
    RowLocation,
    decoded_image,
    decoded_instance_mask,
    decoded_valid_mask,
    read_row,
    row_index,
)
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.shards import METADATA_COLUMNS
from sgv3d_data.shards.reader import ShardSet

COMMAND = "ssdg compose"


@dataclass(frozen=True)
class ComposeItem:
    """One work item: an image to compose (``index`` >= 0, drawing from ``pool``) or an input
    to reject (``problem``). The images of a camera share one ``pool`` tuple; with
    ``--placement traffic`` an image carries its planned ``slots`` on ``instances`` and the
    objects it wants."""

    camera_id: str
    index: int = -1
    where: str = ""
    problem: str = ""
    pool: tuple[RowLocation, ...] = ()
    instances: InstancePool | None = None
    slots: tuple[Placement, ...] = ()
    wanted: int = 0


@dataclass(frozen=True)
class ComposePlan:
    """What ``ssdg compose`` makes.

    Attributes:
        items: the work items, in order (see the module docstring); each image carries
            its camera's pool of usable sources.
        sources_without_objects: rectified rows left out because they hold no object.
    """

    items: list[ComposeItem]
    sources_without_objects: int


def plan_items(sources: list[RowLocation], backgrounds: BackgroundRows, config: ComposeConfig,
               source_objects: Mapping[str, tuple] | None = None, seed: int = 0) -> ComposePlan:
    """The work items, each image with its camera's usable sources (see the module docstring).

    ``source_objects``: ``{sample_id: (objects, source camera, objects not whole (N,) bool or
    None)}`` of the rectified rows,
    needed by ``--placement traffic`` (each image then also carries its camera's
    :class:`InstancePool` and its slots, planned with the item's generator from ``seed``).
    """
    items: list[ComposeItem] = []
    pools: dict[str, list[RowLocation]] = defaultdict(list)
    without_objects = 0
    for loc in sources:
        bg = backgrounds.get(loc.camera_id)
        if bg is None:
            items.append(ComposeItem(loc.camera_id, where=loc.sample_id,
                                     problem=f"no background for its camera {loc.camera_id!r}"))
        elif not loc.has_instance_mask:
            items.append(ComposeItem(loc.camera_id, where=loc.sample_id,
                                     problem="source has no instance masks; run `ssdg segment` before rectify/compose"))
        elif (loc.width, loc.height) != (bg.width, bg.height):
            items.append(ComposeItem(loc.camera_id, where=loc.sample_id,
                                     problem=f"source is {loc.width}x{loc.height} but the background of camera "
                                             f"{loc.camera_id!r} is {bg.width}x{bg.height}"))
        elif loc.num_objects == 0:
            without_objects += 1
        else:
            pools[loc.camera_id].append(loc)
    for cam in sorted(backgrounds):
        if not pools[cam]:
            items.append(ComposeItem(cam, where=backgrounds[cam].sample_id,
                                     problem=f"no usable rectified sources with objects for camera {cam!r}"))
            continue
        pool, instances = tuple(pools[cam]), None
        if config.placement == "traffic":
            path = traffic_map_path(backgrounds.path, cam)
            if not path.is_file():
                items.append(ComposeItem(cam, where=backgrounds[cam].sample_id,
                                         problem=f"no traffic map {path} for camera {cam!r}: rerun `ssdg extract-bg` "
                                                 "(with --traffic-map) or compose with --placement source"))
                continue
            try:
                tmap = load_traffic_map(path)
            except DataError as err:
                items.append(ComposeItem(cam, where=backgrounds[cam].sample_id, problem=str(err)))
                continue
            if source_objects is None:
                raise ValueError("--placement traffic plans need the rectified rows' objects")
            instances = InstancePool.of([source_objects[loc.sample_id] for loc in pool])
            camera = backgrounds.row(cam).camera
        n = config.images_per_background or -(-len(pools[cam]) // config.sources_per_image)
        for j in range(n):
            slots, wanted = [], 0
            if instances is not None:
                slots, wanted = plan_placements(tmap, instances, config.density, ItemContext.create(len(items), seed).rng,
                                                camera, config.t_iou, config.max_step_error_px)
            items.append(ComposeItem(cam, index=j, pool=pool, instances=instances, slots=tuple(slots), wanted=wanted))
    return ComposePlan(items, without_objects)


def layer_of(sample: Sample, gain: np.ndarray | None = None) -> SourceLayer:
    """The :class:`SourceLayer` of a rectified row (decoded), its colours to be scaled by ``gain`` (3,)."""
    instance = decoded_instance_mask(sample)
    if instance is None:
        raise DataError("source has no instance masks; run `ssdg segment` before rectify/compose")
    cut = sample.provenance.get("cut")
    return SourceLayer(decoded_image(sample), decoded_valid_mask(sample), instance, sample.objects,
                       object_depths(sample.camera, sample.objects.boxes), sample.provenance.get("occluders"),
                       None if cut is None else np.asarray(cut, bool), gain)


def checked_layer(sample: Sample, background: Sample, config: ComposeConfig, source_rgb: dict) -> SourceLayer:
    """:func:`layer_of` a rectified row with its gain to ``background``'s light (unless ``--light none``),
    or :class:`Rejected` naming it when it cannot be used."""
    gain = None if config.light == "none" else layer_gain(background, sample, source_rgb)
    try:
        return layer_of(sample, gain)
    except DataError as err:
        raise Rejected(sample.sample_id, str(err)) from None


def relocated_candidates(placements: list[Placement], pool: InstancePool, layers: list[SourceLayer],
                         camera, config: ComposeConfig) -> list[Candidate]:
    """The :class:`Candidate` of each planned slot whose moved instance lands in the image.

    ``layers[i]`` is the layer of ``placements[i]``'s row; candidate ``layer`` = its pool row.
    """
    out = []
    for p, layer in zip(placements, layers):
        k = int(pool.index[p.pool_index])
        moved = relocate(layer.image, (layer.instance == k + 1) & layer.valid, layer.objects.box2d[k],
                         layer.objects.boxes[k], camera, p.theta, p.scale)
        if moved is None:
            continue
        rows, cols = np.flatnonzero(moved.mask.any(axis=1)), np.flatnonzero(moved.mask.any(axis=0))
        box2d = [moved.cols.start + cols[0], moved.rows.start + rows[0], moved.cols.start + cols[-1],
                 moved.rows.start + rows[-1]]
        objects = layer.objects.select([k]).replace(boxes=moved.box[None], box2d=np.array([box2d], np.float64),
                                                    truncated=project_boxes(camera, moved.box[None]).truncation)
        out.append(Candidate(int(pool.row[p.pool_index]), k, moved.rows, moved.cols, moved.mask,
                             lit(moved.pixels, layer, config), objects, float(layer.depths[k])))
    return out


def composed_row(background: Sample, comp: Composite, sources: list[str], config: ComposeConfig, index: int,
                 extra: dict) -> Sample:
    """The ``kind=composed`` row of ``comp`` on ``background``, made from rows ``sources``."""
    return Sample.in_camera_of(
        background,
        sample_id=f"composed@{background.camera_id}#{index:05d}",
        kind="composed",
        split="train",
        image=encode_rgb(comp.image, config.image_format),
        image_format=config.image_format,
        objects=comp.objects,
        instance_mask=encode_instance_mask(comp.instance),
        provenance={
            "command": COMMAND,
            "background": background.sample_id,
            "sources": sources,
            "parents": [background.sample_id] + sources,
            "placement": config.placement,
            "t_iou": config.t_iou,
            "sources_per_image": config.sources_per_image,
            "feather_px": config.feather_px,
            "light": config.light,
            "rejected_iou": comp.rejected_iou,
            "rejected_bev": comp.rejected_bev,
            "whole_instances": config.whole_instances,
            "skipped_cut": comp.skipped_cut,
            "skipped_hole": comp.skipped_hole,
            "shadow": config.shadow,
            "shadow_pixels": comp.shadow_pixels,
            **extra,
        },
    )


def light_gains(layers: list[SourceLayer]) -> list:
    """Each layer's light gain (3,) rounded for the provenance, None where there is none."""
    return [None if layer.gain is None else [round(float(v), 4) for v in layer.gain] for layer in layers]


def shadow_entry(shadow: ShadowModel | None, config: ComposeConfig) -> dict:
    """The provenance of the shadow model an image was composed with (None: none cast)."""
    used = shadow if config.shadow == "cast" else None
    return {"shadow_model": None if used is None else [round(float(v), 4) for v in used.as_array()]}


def compose_image(background: Sample, sources: list[Sample], config: ComposeConfig, rng, index: int,
                  background_image: np.ndarray | None = None, source_rgb: dict | None = None,
                  shadow: ShadowModel | None = None) -> Sample:
    """The ``kind=composed`` row made of ``sources`` pasted onto ``background`` (``--placement source``).

    ``background_image`` is ``background`` decoded, when the caller already has it;
    ``source_rgb`` the mean instance colour per source camera (:func:`light_references`);
    ``shadow`` the background camera's shadow model (from its traffic map, when it has one).
    """
    layers = [checked_layer(s, background, config, source_rgb or {}) for s in sources]
    if background_image is None:
        background_image = decoded_image(background)
    comp = compose_layers(background_image, layers, config, rng, background.camera, shadow)
    return composed_row(background, comp, [s.sample_id for s in sources], config, index,
                        {"light_gains": light_gains(layers), **shadow_entry(shadow, config)})


def drawn_rows(pool_size: int, config: ComposeConfig, rng) -> np.ndarray:
    """The pool rows one ``--placement source`` image draws (``sources_per_image``, without
    replacement, in draw order); the first draws from the image's generator."""
    return rng.choice(pool_size, size=min(config.sources_per_image, pool_size), replace=False)


def compose_on_traffic(background: Sample, tmap: TrafficMap, pool: InstancePool, placements: Sequence[Placement],
                       wanted: int, layer: Callable[[int], SourceLayer], sample_ids: Sequence[str],
                       config: ComposeConfig, index: int, background_image: np.ndarray | None = None) -> Sample:
    """The ``kind=composed`` row of ``--placement traffic``: pool instances turned onto ``tmap``'s spots,
    the planned ``placements`` (:func:`~sgv3d_data.pipeline.placement.plan_placements`) up to ``wanted``.

    ``layer(i)`` gives the decoded layer of pool row i (with its light gain), ``sample_ids[i]``
    its id. The provenance's ``relocation`` holds, per object, its turn (deg), range step (scale) and
    the label-corner error that step leaves (px; the turn leaves none).
    """
    if background_image is None:
        background_image = decoded_image(background)
    used = sorted({int(pool.row[p.pool_index]) for p in placements})
    layers = {i: layer(i) for i in used}
    cands = relocated_candidates(placements, pool, [layers[int(pool.row[p.pool_index])] for p in placements],
                                 background.camera, config)
    comp = compose_candidates(background_image, cands, config, background.camera, at_most=wanted,
                              front_range=tmap.front_range, shadow=tmap.shadow_model)
    sources = sorted({sample_ids[r] for r, _ in comp.placed})
    slot_of = {(int(pool.row[p.pool_index]), int(pool.index[p.pool_index])): p for p in placements}
    moves = []
    for r, k in comp.placed:  # each pasted object: its turn (deg), range step and that step's label-corner error
        p = slot_of[(r, k)]
        turned = turned_boxes(layers[r].objects.boxes[k], p.theta)[0]
        moves.append([round(float(np.degrees(p.theta)), 3), round(p.scale, 5),
                      round(step_error_px(background.camera, turned, p.scale), 4)])
    return composed_row(background, comp, sources, config, index,
                        {"density": config.density, "objects_wanted": wanted, "slots": len(placements),
                         "relocation": moves, "light_gains": light_gains([layers[r] for r, _ in comp.placed]),
                         **shadow_entry(tmap.shadow_model, config)})


@dataclass(frozen=True)
class ComposeWork:
    """The per-item work of ``ssdg compose``: one composed image, or one rejected input.

    Attributes:
        backgrounds: the cameras' background rows.
        config: the composition settings.
        source_rgb: per background camera, the mean instance colour (3,) per source camera that
            its gains compare with (:func:`light_references`).
        decoded, maps, layers: memos of decoded backgrounds, their traffic maps and decoded source
            layers, per process (not configuration).
    """

    backgrounds: BackgroundRows
    config: ComposeConfig
    source_rgb: dict = field(default_factory=dict)
    decoded: Memo = field(default_factory=lambda: Memo(capacity=4), compare=False, repr=False)
    maps: Memo = field(default_factory=lambda: Memo(capacity=4), compare=False, repr=False)
    layers: Memo = field(default_factory=lambda: Memo(capacity=48), compare=False, repr=False)

    def __call__(self, item: ComposeItem, ctx: ItemContext) -> list[Sample]:
        if item.problem:
            raise Rejected(item.where, item.problem)
        pool = item.pool
        background = self.backgrounds.row(item.camera_id)
        image = self.decoded.get(item.camera_id, lambda: decoded_image(background))
        if self.config.placement == "traffic":
            path = traffic_map_path(self.backgrounds.path, item.camera_id)
            try:
                tmap = self.maps.get(item.camera_id, lambda: load_traffic_map(path))
            except DataError as err:
                raise Rejected(background.sample_id, str(err)) from None
            def layer(i: int) -> SourceLayer:
                return self.layers.get(pool[i].sample_id, lambda: checked_layer(
                    read_row(pool[i]), background, self.config, self.source_rgb.get(item.camera_id, {})))

            return [compose_on_traffic(background, tmap, item.instances, item.slots, item.wanted, layer,
                                       [loc.sample_id for loc in pool], self.config, item.index, image)]
        picked = drawn_rows(len(pool), self.config, ctx.rng)
        sources = [read_row(pool[i]) for i in sorted(picked)]
        return [compose_image(background, sources, self.config, ctx.rng, item.index, image,
                              self.source_rgb.get(item.camera_id, {}), self.shadow_of(item.camera_id))]

    def shadow_of(self, camera_id: str) -> ShadowModel | None:
        """With ``--placement source``: the camera's shadow model from its traffic map when it has
        one and ``config.shadow`` is "cast" (None otherwise; a damaged map is rejected)."""
        path = traffic_map_path(self.backgrounds.path, camera_id)
        if self.config.shadow != "cast" or not path.is_file():
            return None
        try:
            return self.maps.get(camera_id, lambda: load_traffic_map(path)).shadow_model
        except DataError as err:
            raise Rejected(str(path), str(err)) from None

    def describe(self, item: ComposeItem) -> str:
        return item.where or f"{item.camera_id} image {item.index}"


def unwhole(sample: Sample) -> np.ndarray:
    """(N,) bool objects of a rectified row that are not whole when moved alone: cut by a source border
    inside the image, or with a source occluder (``rectify`` provenance ``cut``, ``occluders``)."""
    n = len(sample.objects)
    cut = np.asarray(sample.provenance.get("cut") or [False] * n, bool)
    occluders = sample.provenance.get("occluders") or [[] for _ in range(n)]
    return cut | np.array([bool(o) for o in occluders], bool).reshape(n)


def placed_weights(plan: ComposePlan, config: ComposeConfig, seed: int) -> dict[str, dict[str, np.ndarray]]:
    """How often compose draws each source object into each camera's images:
    ``{background camera: {rectified row id: (N,) draws of its objects}}``.

    With ``traffic`` the first ``wanted`` planned slots of each image (compose keeps the
    first ones that pass its pixel gates, so nearly these); with ``source`` every object of
    the rows each image draws, its draw replayed with the image's own generator
    (``ItemContext``), so they are its draws.
    """
    weights: dict[str, dict[str, np.ndarray]] = defaultdict(dict)
    for i, item in enumerate(plan.items):
        if item.problem:
            continue
        mine = weights[item.camera_id]
        if config.placement == "traffic":
            draws = [(int(item.instances.row[p.pool_index]), int(item.instances.index[p.pool_index]))
                     for p in item.slots[:item.wanted]]
        else:
            draws = [(int(r), k) for r in drawn_rows(len(item.pool), config, ItemContext.create(i, seed).rng)
                     for k in range(item.pool[r].num_objects)]
        for r, k in draws:
            loc = item.pool[r]
            mine.setdefault(loc.sample_id, np.zeros(loc.num_objects))[k] += 1
    return weights


def light_references(rectified, plan: ComposePlan, backgrounds: BackgroundRows, config: ComposeConfig,
                     seed: int) -> dict[str, dict[str, np.ndarray]]:
    """Per background camera, the mean instance colour (3,) per source camera that its light
    gains compare with (``lighting``): ``placed``, the objects weighted by how often this
    camera's images draw them (:func:`placed_weights`); ``match``, every object once; ``none``: {}."""
    if config.light == "none":
        return {}
    colours = object_colours(rectified)
    if config.light == "match":
        pooled = pooled_colours(colours)
        return {cam: pooled for cam in backgrounds}
    return {cam: pooled_colours(colours, w) for cam, w in placed_weights(plan, config, seed).items()}


def compose_shards(rectified, backgrounds_path, out, config: ComposeConfig,
                   options: JobOptions) -> tuple[JobResult, ComposePlan]:
    """Compose images from the rectified shard set onto each background; write ``out``."""
    backgrounds = BackgroundRows.open(backgrounds_path)
    source_objects = None
    if config.placement == "traffic":
        source_objects = {s.sample_id: (s.objects, s.provenance.get("source_camera", s.camera_id),
                                        unwhole(s) if config.whole_instances else None)
                          for s in ShardSet(rectified).iter_samples(columns=METADATA_COLUMNS)}
    plan = plan_items(row_index(ShardSet(rectified)), backgrounds, config, source_objects, options.seed)
    work = ComposeWork(backgrounds, config, light_references(rectified, plan, backgrounds, config, options.seed))
    arguments = {"rectified": str(rectified), "backgrounds": str(backgrounds_path), "t_iou": config.t_iou,
                 "sources_per_image": config.sources_per_image,
                 "images_per_background": config.images_per_background, "feather_px": config.feather_px,
                 "light": config.light, "image_format": config.image_format,
                 "whole_instances": config.whole_instances, "placement": config.placement, "density": config.density}
    result = run_shard_job(out, plan.items, work, options=options, command=COMMAND, arguments=arguments,
                           describe=work.describe)
    return result, plan
