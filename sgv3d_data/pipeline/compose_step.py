"""``ssdg compose``: composed images per background camera from rectified sources.

Work items, in order: one per unusable rectified source (no instance mask, or a size
other than its camera's background: each is rejected with the reason), one per
background camera without sources (rejected), then ``images_per_background`` images per
camera with sources. Sources without objects (a frame where the teacher found nothing)
would fill source slots with nothing: they are left out of the pools and counted. Image j
of a camera draws its sources and shuffles its candidates with the item's generator, so
it depends only on ``--seed`` and its index.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from sgv3d_data.errors import DataError, Rejected
from sgv3d_data.imageio import encode_instance_mask, encode_rgb
from sgv3d_data.jobs import ItemContext, JobOptions, JobResult, run_shard_job
from sgv3d_data.pipeline.compose import ComposeConfig, SourceLayer, compose_layers
from sgv3d_data.pipeline.lighting import layer_gain, source_colours
from sgv3d_data.pipeline.masks import object_depths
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
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet

COMMAND = "ssdg compose"


@dataclass(frozen=True)
class ComposeItem:
    """One work item: an image to compose (``index`` >= 0, drawing from ``pool``) or an input
    to reject (``problem``). The images of a camera share one ``pool`` tuple."""

    camera_id: str
    index: int = -1
    where: str = ""
    problem: str = ""
    pool: tuple[RowLocation, ...] = ()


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


def plan_items(sources: list[RowLocation], backgrounds: BackgroundRows, config: ComposeConfig) -> ComposePlan:
    """The work items, each image with its camera's usable sources (see the module docstring)."""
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
        n = config.images_per_background or -(-len(pools[cam]) // config.sources_per_image)
        pool = tuple(pools[cam])
        items += [ComposeItem(cam, index=j, pool=pool) for j in range(n)]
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


def compose_image(background: Sample, sources: list[Sample], config: ComposeConfig, rng, index: int,
                  background_image: np.ndarray | None = None, source_rgb: dict | None = None) -> Sample:
    """The ``kind=composed`` row made of ``sources`` pasted onto ``background``.

    ``background_image`` is ``background`` decoded, when the caller already has it;
    ``source_rgb`` the mean instance colour per source camera (``lighting.source_colours``).
    """
    layers, gains = [], []
    for s in sources:
        gains.append(layer_gain(background, s, source_rgb or {}) if config.light == "match" else None)
        try:
            layers.append(layer_of(s, gains[-1]))
        except DataError as err:
            raise Rejected(s.sample_id, str(err)) from None
    if background_image is None:
        background_image = decoded_image(background)
    comp = compose_layers(background_image, layers, config, rng, background.camera)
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
            "sources": [s.sample_id for s in sources],
            "parents": [background.sample_id] + [s.sample_id for s in sources],
            "t_iou": config.t_iou,
            "sources_per_image": config.sources_per_image,
            "feather_px": config.feather_px,
            "light": config.light,
            "light_gains": [None if g is None else [round(float(v), 4) for v in g] for g in gains],
            "rejected_iou": comp.rejected_iou,
            "rejected_bev": comp.rejected_bev,
            "whole_instances": config.whole_instances,
            "skipped_cut": comp.skipped_cut,
            "skipped_hole": comp.skipped_hole,
        },
    )


@dataclass(frozen=True)
class ComposeWork:
    """The per-item work of ``ssdg compose``: one composed image, or one rejected input.

    Attributes:
        backgrounds: the cameras' background rows.
        config: the composition settings.
        source_rgb: mean instance colour (3,) per source camera (``lighting.source_colours``).
        decoded: memo of decoded backgrounds, per process (not configuration).
    """

    backgrounds: BackgroundRows
    config: ComposeConfig
    source_rgb: dict = field(default_factory=dict)
    decoded: Memo = field(default_factory=lambda: Memo(capacity=4), compare=False, repr=False)

    def __call__(self, item: ComposeItem, ctx: ItemContext) -> list[Sample]:
        if item.problem:
            raise Rejected(item.where, item.problem)
        pool = item.pool
        picked = ctx.rng.choice(len(pool), size=min(self.config.sources_per_image, len(pool)), replace=False)
        sources = [read_row(pool[i]) for i in sorted(picked)]
        background = self.backgrounds.row(item.camera_id)
        image = self.decoded.get(item.camera_id, lambda: decoded_image(background))
        return [compose_image(background, sources, self.config, ctx.rng, item.index, image, self.source_rgb)]

    def describe(self, item: ComposeItem) -> str:
        return item.where or f"{item.camera_id} image {item.index}"


def compose_shards(rectified, backgrounds_path, out, config: ComposeConfig,
                   options: JobOptions) -> tuple[JobResult, ComposePlan]:
    """Compose images from the rectified shard set onto each background; write ``out``."""
    backgrounds = BackgroundRows.open(backgrounds_path)
    plan = plan_items(row_index(ShardSet(rectified)), backgrounds, config)
    work = ComposeWork(backgrounds, config, source_colours(rectified) if config.light == "match" else {})
    arguments = {"rectified": str(rectified), "backgrounds": str(backgrounds_path), "t_iou": config.t_iou,
                 "sources_per_image": config.sources_per_image,
                 "images_per_background": config.images_per_background, "feather_px": config.feather_px,
                 "light": config.light, "image_format": config.image_format,
                 "whole_instances": config.whole_instances}
    result = run_shard_job(out, plan.items, work, options=options, command=COMMAND, arguments=arguments,
                           describe=work.describe)
    return result, plan
