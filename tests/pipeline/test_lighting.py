"""The new camera's light: foreground colours, the gain, and compose applying it."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.pipeline.background import FrameStack
from sgv3d_data.pipeline.compose import ComposeConfig, SourceLayer, compose_layers
from sgv3d_data.pipeline.lighting import foreground_colour, instance_colours, light_gain, with_gain

from .test_compose import CAM, SOURCES, layer
from .toy_world import render


def frames_under(light, rng, n=6, size=(60, 90)):
    """Frames of blocks with random albedos (0.3-0.9 of 255) under a per-channel ``light``, on a grey road."""
    h, w = size
    road = np.full((h, w, 3), 60.0) * np.asarray(light)
    frames, instances = [], []
    for _ in range(n):
        image, instance = road.copy(), np.zeros((h, w), np.uint16)
        for k in range(3):
            y, x = rng.integers(2, h - 14), rng.integers(2 + 28 * k, 14 + 28 * k)
            image[y:y + 12, x:x + 12] = rng.uniform(0.3, 0.9, 3) * 255 * np.asarray(light)
            instance[y:y + 12, x:x + 12] = k + 1
        frames.append(np.clip(np.round(image), 0, 255).astype(np.uint8))
        instances.append(instance)
    return frames, instances, np.round(road).astype(np.uint8)


def test_the_gain_maps_the_source_light_to_the_new_light():
    source_light, new_light = np.array([1.0, 1.0, 1.0]), np.array([0.9, 0.75, 0.6])
    src_frames, src_instances, _ = frames_under(source_light, np.random.default_rng(0))
    new_frames, _, new_road = frames_under(new_light, np.random.default_rng(0))  # the same road users
    sums = [instance_colours(f, i, [1, 2, 3]) for f, i in zip(src_frames, src_instances)]
    src_rgb = (np.sum([s["instance_rgb_sums"] for s in sums], axis=(0, 1))
               / np.sum([s["instance_pixel_counts"] for s in sums]))
    h, w = new_road.shape[:2]
    with FrameStack(len(new_frames), h, w, with_masks=False) as stack:
        for t, f in enumerate(new_frames):
            stack.put(t, f)
        total, count = foreground_colour(stack, new_road)
    gain = light_gain(total / count, src_rgb)
    np.testing.assert_allclose(gain, new_light / source_light, atol=0.01)
    # the gain takes a source road user's colours to the colours the new light gives it
    np.testing.assert_allclose(with_gain(src_frames[0], gain)[src_instances[0] > 0].astype(float),
                               new_frames[0][src_instances[0] > 0].astype(float), atol=3.0)


def test_compose_applies_the_layer_gain_and_light_none_keeps_the_colours():
    background, _ = render(CAM)
    plain = layer(*SOURCES["s0"])
    gain = np.array([0.5, 1.0, 0.8])
    lit = SourceLayer(plain.image, plain.valid, plain.instance, plain.objects, plain.depths, gain=gain)
    matched = compose_layers(background, [lit], ComposeConfig())
    paper = compose_layers(background, [lit], ComposeConfig(light="none"))
    inside = matched.instance > 0
    assert inside.any() and np.array_equal(matched.instance, paper.instance)
    assert np.array_equal(paper.image[inside], plain.image[inside])
    assert np.array_equal(matched.image[inside], with_gain(plain.image, gain)[inside])
    assert np.array_equal(matched.image[~inside], background[~inside])


def test_light_option_is_validated():
    with pytest.raises(ValueError, match="light must be one of placed, match, none"):
        ComposeConfig(light="histogram")
    res = CliRunner().invoke(ssdg, ["compose", ".", ".", "out", "--light", "histogram"])
    assert res.exit_code == 2 and "--light" in res.output
    res = CliRunner().invoke(ssdg, ["compose", ".", ".", "out", "--harmonise"])
    assert res.exit_code == 2 and "No such option" in res.output


def test_compose_summary_counts_the_skipped_instances(tmp_path):
    from .test_compose import rectified_rows
    from tests.shard_fixtures import write_shard_set
    from .toy_world import toy_sample
    rows = [r.with_changes(provenance={**r.provenance, "occluders": [[-1]] * len(r.objects),
                                       "cut": [False] * len(r.objects)}) for r in rectified_rows()]
    rect = write_shard_set(tmp_path / "rect", rows)
    bg = write_shard_set(tmp_path / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    res = CliRunner().invoke(ssdg, ["compose", str(rect), str(bg), str(tmp_path / "out"), "--images-per-background",
                                    "2", "--placement", "source", "--quiet", "--json"])
    summary = json.loads(res.output)
    assert res.exit_code == 0 and summary["skipped_hole"] > 0 and summary["skipped_cut"] == 0
