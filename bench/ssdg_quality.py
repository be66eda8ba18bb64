"""Quality of the SSDG steps on the synthetic world, scored against its rendered truth.

Prints the figures of docs/ssdg.md: background PSNR (moving traffic; a car parked for
70 % of the frames), per-segmenter mean mask IoU, rectification PSNR and label corner
error on a rotated camera pair, and compose invariants::

    nice .venv/bin/python bench/ssdg_quality.py [--size 960x540] [--frames 40]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import bev_footprints, box_corners
from sgv3d_data.pipeline.background import FrameStack, temporal_median
from sgv3d_data.pipeline.compose import ComposeConfig, SourceLayer, compose_layers
from sgv3d_data.pipeline.masks import hull_masks, object_depths
from sgv3d_data.pipeline.overlap import box_iou, footprints_overlap
from sgv3d_data.pipeline.rectify import dst_pix_from_src_pix, rectify_arrays
from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import create_segmenter
from sgv3d_data.sample import Objects
from sgv3d_data.synth import SceneRenderer, TrafficConfig, make_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root, for the test helpers
from tests.pipeline.synth_frames import frame_sample, turned_view  # noqa: E402
from tests.pipeline.toy_world import iou, psnr  # noqa: E402


def objects_of(frame) -> Objects:
    return frame_sample(frame, "x", "x").objects


def median(frames, mask_objects=True):
    h, w = frames[0].image.shape[:2]
    with FrameStack(len(frames), h, w, with_masks=mask_objects) as stack:
        for t, f in enumerate(frames):
            mask = None
            if mask_objects:
                mask = hull_masks(f.camera, objects_of(f).boxes).any(axis=0)
                mask = cv2.dilate(mask.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
            stack.put(t, f.image, mask)
        return temporal_median(stack, use_masks=mask_objects).image


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    n = args.frames

    scene = make_scene(0, domain="source", seed=0, width=w, height=h, frames=n)
    ren = SceneRenderer(scene)
    frames = [ren.render(t) for t in range(n)]
    truth_bg = ren.background.image(scene.look)
    bg = median(frames)
    print(f"[background] moving traffic, {n} frames {w}x{h}: PSNR masked {psnr(bg, truth_bg):.1f} dB, "
          f"plain {psnr(median(frames, False), truth_bg):.1f} dB")

    parked_scene = make_scene(1, domain="source", seed=2, width=w, height=h, frames=n,
                              traffic=TrafficConfig(stopped_vehicle_fraction=0.7))
    pren = SceneRenderer(parked_scene)
    pframes = [pren.render(t) for t in range(n)]
    held = int(round(0.7 * n))
    pixels = np.zeros((h, w), bool)
    for f in pframes[:held]:
        pixels |= np.isin(f.instance, [k + 1 for k, o in enumerate(f.objects) if o.track_id == parked_scene.traffic.parked])
    ptruth = pren.background.image(parked_scene.look).astype(int)
    for label, est in (("masked", median(pframes)), ("plain", median(pframes, False))):
        burnt = (np.abs(est.astype(int) - ptruth).max(-1) > 25)[pixels].mean()
        print(f"[background] car parked for 70 % of frames ({pixels.sum()} px): {label} median leaves "
              f"{100 * burnt:.2f} % of its pixels")

    for name in ("hull", "bgdiff", "grabcut"):
        ious = []
        for f in frames:
            inst, _, _ = segment_arrays(create_segmenter(name), f.image, objects_of(f), f.camera, bg)
            ious += [iou(inst == k + 1, f.instance == k + 1) for k, o in enumerate(f.objects)
                     if o.occlusion == 0 and o.truncation == 0 and o.visible_pixels >= 150]
        print(f"[masks] {name:8s} mean IoU {np.mean(ious):.3f} over {len(ious)} unoccluded objects >= 150 px")

    for zoom in (1.04, 1.27):  # focal length of the second camera / the first's
        K2 = scene.view.K @ np.diag([zoom, zoom * 0.98, 1.0])
        K2[:2, 2] += (0.02 * w, -0.01 * h)
        view2 = turned_view(scene.view, K2, pitch_deg=3.0, roll_deg=-1.5, width=w + w // 10, height=h + h // 20)
        ren2 = SceneRenderer(scene, view2)
        psnrs, errs = [], []
        for t in range(0, n, max(1, n // 5)):
            a, b = frames[t], ren2.render(t)
            objs = objects_of(a)
            rect = rectify_arrays(a.image, np.ones((h, w), bool), a.instance, objs, a.camera, b.camera)
            psnrs.append(psnr(rect.image, b.image, rect.valid))
            hom = dst_pix_from_src_pix(a.camera, b.camera)
            uv, _ = a.camera.project_ground(box_corners(objs.boxes[rect.kept]))
            p = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], -1) @ hom.T
            uv2, _ = b.camera.project_ground(box_corners(rect.objects.boxes))
            errs.append(np.abs(p[..., :2] / p[..., 2:] - uv2).max(initial=0))
        print(f"[rectify] rotated camera (pitch +3, roll -1.5 deg, focal x{zoom}, other size): PSNR on the valid "
              f"region {np.mean(psnrs):.1f} dB (min {np.min(psnrs):.1f}); max label corner error {np.max(errs):.2e} px")

    layers = []
    bg2 = ren2.background.image(scene.look)
    for f in frames[::2]:
        inst, objs, _ = segment_arrays(create_segmenter("bgdiff"), f.image, objects_of(f), f.camera, bg)
        r = rectify_arrays(f.image, np.ones((h, w), bool), inst, objs, f.camera, view2.camera)
        layers.append(SourceLayer(r.image, r.valid, r.instance, r.objects, object_depths(view2.camera, r.objects.boxes)))
    config = ComposeConfig()
    bad_bev = bad_iou = empty = outside = changed = placed = 0
    images = 20
    for i in range(images):
        rng = np.random.default_rng(i)
        pick = rng.choice(len(layers), 3, replace=False)
        comp = compose_layers(bg2, [layers[j] for j in pick], config, rng, view2.camera)
        feet = bev_footprints(comp.objects.boxes)
        hulls = hull_masks(view2.camera, comp.objects.boxes)
        boxes = np.array([layers[pick[j]].objects.box2d[o] for j, o in comp.placed]).reshape(-1, 4)
        for k in range(len(comp.objects)):
            rest = [j for j in range(len(comp.objects)) if j != k]
            bad_bev += int(footprints_overlap(feet[k], feet[rest]).any())
            bad_iou += int((box_iou(boxes[k], boxes[rest]) >= config.t_iou).any())
            mine = comp.instance == k + 1
            empty += int(not mine.any())
            grown = cv2.dilate(hulls[k].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # 1 px tolerance
            outside += int((mine & ~grown).sum())
        changed += int((comp.image[comp.instance == 0] != bg2[comp.instance == 0]).any())
        placed += len(comp.objects)
    print(f"[compose] {images} images, {placed} objects: BEV overlaps {bad_bev}, IoU >= {config.t_iou} {bad_iou}, "
          f"invisible {empty}, mask pixels outside the projected box {outside}, "
          f"images with background changed elsewhere {changed}")


if __name__ == "__main__":
    main()
