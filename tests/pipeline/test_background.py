"""Temporal median (plain and masked) against a per-pixel loop, and the extract-bg step."""
from __future__ import annotations

import dataclasses

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.imageio import decode_rgb
from sgv3d_data.pipeline.background import BackgroundConfig, FrameStack, evenly_sampled, temporal_median
from sgv3d_data.pipeline.background_step import object_pixels, shadow_band
from sgv3d_data.pipeline.traffic_map import load_traffic_map, traffic_map_path
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .toy_world import CAM, ToyCamera, psnr, render, toy_sample


def median_by_loop(frames, masks=None):
    """Per-pixel lower median over the free frames (all frames where a pixel is never free)."""
    t, h, w, _ = frames.shape
    out = np.empty((h, w, 3), np.uint8)
    for v in range(h):
        for u in range(w):
            free = np.ones(t, bool) if masks is None else ~masks[:, v, u]
            if not free.any():
                free[:] = True
            vals = np.sort(frames[free, v, u], axis=0)
            out[v, u] = vals[(len(vals) - 1) // 2]
    return out


@pytest.mark.parametrize("t", [7, 8, 300])
@pytest.mark.parametrize("band_bytes", [1, 1 << 30])
def test_temporal_median_matches_the_loop(t, band_bytes):
    rng = np.random.default_rng(t)
    frames = rng.integers(0, 256, (t, 9, 11, 3), dtype=np.uint8)
    masks = rng.random((t, 9, 11)) < 0.45
    masks[:, 0, 0] = True  # never free: plain median there
    with FrameStack(t, 9, 11, with_masks=True) as stack:
        for i in range(t):
            stack.put(i, frames[i], masks[i])
        plain = temporal_median(stack, use_masks=False, band_bytes=band_bytes)
        masked = temporal_median(stack, use_masks=True, band_bytes=band_bytes)
    assert np.array_equal(plain.image, median_by_loop(frames))
    assert np.array_equal(masked.image, median_by_loop(frames, masks))
    assert masked.free_frames[0, 0] == 0
    assert masked.never_free_fraction == pytest.approx(((~masks).sum(axis=0) == 0).mean())
    assert np.array_equal(masked.free_frames, (~masks).sum(axis=0))


def test_frame_stack_rejects_a_frame_of_another_size():
    with FrameStack(2, 4, 5, with_masks=False) as stack, pytest.raises(ValueError, match="frame 1 is"):
        stack.put(1, np.zeros((5, 4, 3), np.uint8))


def test_evenly_sampled():
    assert evenly_sampled(5, 10).tolist() == [0, 1, 2, 3, 4]
    assert evenly_sampled(101, 5).tolist() == [0, 25, 50, 75, 100]


def moving_traffic(n_frames: int, stopped_share: float, cam: ToyCamera = CAM):
    """Frames with a car driving through and a truck stopped for ``stopped_share`` of the frames."""
    samples = []
    for t in range(n_frames):
        boxes = [[10.0 + 2.5 * t, 1.8, 0.75, 4.2, 1.8, 1.5, 0.05]]
        colours = [(200, 30, 30)]
        if t < stopped_share * n_frames:
            boxes.append([19.0, -2.5, 1.5, 7.0, 2.4, 3.0, -0.1])
            colours.append((30, 40, 220))
        samples.append(toy_sample(f"f{t:03d}", cam, boxes, colours))
    return samples


def test_extract_bg_command_masked_median_removes_a_stopped_truck(tmp_path):
    frames = write_shard_set(tmp_path / "frames", moving_traffic(10, 0.7))
    empty, _ = render(CAM)
    runner = CliRunner()
    results = {}
    settings = {"masked": ["--mask-objects"], "plain": ["--no-mask-objects", "--foreground-iterations", "0"],
                "own foreground": ["--no-mask-objects"]}
    for name, flags in settings.items():
        out = tmp_path / f"bg-{name.replace(' ', '-')}"
        res = runner.invoke(ssdg, ["extract-bg", str(frames), str(out), *flags, "--json", "--quiet"])
        assert res.exit_code == 0, res.output
        assert json.loads(res.output)["rows"] == 1
        (row,) = list(ShardSet(out))
        assert row.kind == "background" and row.camera_id == "cam0" and len(row.objects) == 0
        assert np.allclose(row.cam_from_ground, CAM.cam_from_ground)
        assert row.provenance["frames"] == [f"f{t:03d}" for t in range(10)]
        assert (out / "_previews" / "cam0.png").exists()
        results[name] = decode_rgb(row.image)
    truck = render(CAM, [[19.0, -2.5, 1.5, 7.0, 2.4, 3.0, -0.1]], [(30, 40, 220)])[1] > 0
    burnt = {name: (np.abs(image.astype(int) - empty).max(-1) > 10)[truck].mean() for name, image in results.items()}
    assert burnt["plain"] > 0.9  # the truck is in 7 of 10 frames: the plain median keeps it
    assert burnt["masked"] < 0.01
    assert burnt["own foreground"] < 0.05  # no labels: the frames' own foreground masks it
    assert psnr(results["masked"], empty) > 35


def test_the_traffic_map_is_taken_against_the_plain_median(tmp_path):
    """The foreground rounds change the background, not the traffic map (built against the plain median)."""
    frames = write_shard_set(tmp_path / "frames", moving_traffic(10, 0.7))
    maps, images = {}, {}
    for rounds in ("0", "2"):
        out = tmp_path / f"bg-{rounds}"
        res = CliRunner().invoke(ssdg, ["extract-bg", str(frames), str(out), "--no-mask-objects",
                                        "--foreground-iterations", rounds, "--json", "--quiet"])
        assert res.exit_code == 0, res.output
        maps[rounds] = load_traffic_map(traffic_map_path(out, "cam0"))
        row = next(iter(ShardSet(out)))
        images[rounds] = decode_rgb(row.image)
        # the row records the map's hash, so a changed map changes the set's manifest
        assert row.provenance["traffic_map"]["sha256"] == maps[rounds].sha256
    assert np.abs(images["0"].astype(int) - images["2"].astype(int)).max() > 60  # the stopped truck: kept vs masked
    for name in ("occupancy", "heading", "coherence", "per_frame", "front"):
        assert np.array_equal(getattr(maps["0"], name), getattr(maps["2"], name)), name
    moved = dataclasses.replace(maps["0"], occupancy=np.roll(maps["0"].occupancy, 1, axis=-1))
    assert moved.sha256 != maps["0"].sha256


def test_extract_bg_rejects_a_camera_with_frames_of_two_sizes(tmp_path):
    small = ToyCamera(width=120, height=68, fx=105, fy=102, cx=58.6, cy=33.0, height_m=6.0, pitch_deg=13.0)
    samples = moving_traffic(3, 0.0) + [toy_sample("odd", small, [], [])]
    samples += [toy_sample(f"c1-{t}", small, [], [], camera_id="cam1") for t in range(2)]
    frames = write_shard_set(tmp_path / "frames", samples)
    res = CliRunner().invoke(ssdg, ["extract-bg", str(frames), str(tmp_path / "bg"), "--quiet"])
    assert res.exit_code == 1, res.output
    rejected = [json.loads(line) for line in (tmp_path / "bg" / "_rejected.jsonl").read_text().splitlines()]
    assert len(rejected) == 1 and rejected[0]["where"] == "odd" and "120x68" in rejected[0]["reason"]
    assert [s.camera_id for s in ShardSet(tmp_path / "bg")] == ["cam1"]


def test_background_config_validates():
    with pytest.raises(ValueError, match="max_frames"):
        BackgroundConfig(max_frames=0)


def test_object_pixels_masks_only_objects_scoring_at_least_mask_score():
    boxes = [[19.0, -2.5, 0.75, 4.2, 1.8, 1.5, 0.0], [30.0, 3.0, 0.75, 4.2, 1.8, 1.5, 0.0]]
    sample = toy_sample("s", CAM, boxes, [(200, 30, 30), (30, 200, 30)], with_instance_mask=True)
    sample = sample.with_changes(objects=sample.objects.replace(score=np.array([0.9, 0.3])))
    hulls = [render(CAM, [b], [(1, 1, 1)])[1] > 0 for b in boxes]
    everything = object_pixels(sample, 0)
    confident = object_pixels(sample, 0, min_score=0.5)
    assert everything[hulls[0]].all() and everything[hulls[1]].all()
    assert confident[hulls[0]].all() and not confident[hulls[1] & ~hulls[0]].any()


def test_shadow_band_is_the_ring_around_the_mask():
    mask = np.zeros((40, 50), bool)
    mask[10:20, 10:20] = True
    band = shadow_band(mask, 5)
    assert not (band & mask).any()
    assert band[15, 24] and band[15, 5] and not band[15, 26] and not band[30, 15]
    assert not shadow_band(mask, 0).any()
