"""Quality of the SSDG steps on the synthetic world, scored against its rendered truth.

Prints, side by side, the figures of docs/ssdg.md:

1. background PSNR and ghost share (pixels more than 30 grey levels off the rendered empty
   road) of the new camera per method (plain median, masked median, filled), with the
   world's truth given as pseudo-labels at score 0.9, and without labels;
2. mean mask IoU per segmenter;
3. height transfer per ``--height-mode`` (shift, ray) against a render of the same scene
   from a camera at another height: label corner error (px), mask IoU and PSNR inside the
   object masks;
4. composed images: background residue (pixels outside the pasted masks more than 30
   levels off the rendered empty road, i.e. road users no label covers) per background
   method, and the compose invariants.

The world is ``ssdg synth --scenes 3 --frames 30 --size 640x360 --seed 5`` by default
(scene2 is the new camera); every SSDG step runs as its ``ssdg`` command::

    nice .venv/bin/python bench/ssdg_quality.py [--size 640x360] [--frames 30] [--seed 5] [--images DIR]

``--images DIR`` also writes the two pictures of docs/ssdg.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.evaluation.ssdg_diagnostics import GHOST_LEVELS, background_ghost_share, load_rgb, truth_background_path
from sgv3d_data.geometry.boxes import bev_footprints, box_corners
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.imageio import decode_instance_mask, decode_rgb
from sgv3d_data.pipeline.compose import HULL_TOLERANCE_PX
from sgv3d_data.pipeline.masks import grown_hull_in_window, hull_masks
from sgv3d_data.pipeline.overlap import box_iou, footprints_overlap
from sgv3d_data.pipeline.rectify import rectify_arrays
from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import create_segmenter
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.synth import SceneRenderer, SynthConfig, generate, make_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root, for the test helpers
from tests.pipeline.synth_frames import frame_sample, moved_view, turned_view  # noqa: E402
from tests.pipeline.toy_world import iou, psnr  # noqa: E402

NEW_CAMERA = "scene2"
BACKGROUND_METHODS = {"plain": ["--no-mask-objects"], "masked": ["--no-fill"], "filled": []}


def ssdg_run(*args) -> dict:
    res = CliRunner().invoke(ssdg, [str(a) for a in args] + ["--quiet", "--json"])
    if res.exit_code != 0:
        raise SystemExit(f"ssdg {args[0]} failed ({res.exit_code}): {res.output}")
    return json.loads(res.output)


def make_world(root: Path, width: int, height: int, frames: int, seed: int) -> dict[str, Path]:
    """The world on disk and its shard sets; the teacher is the truth at score 0.9."""
    world = root / "world"
    generate(world, SynthConfig(scenes=3, frames=frames, width=width, height=height, seed=seed))
    paths = {name: root / name for name in ("labeled", "unlabeled", "pseudo", "predictions")}
    ssdg_run("import", world, paths["labeled"], "--split", "train", "--allow-empty-labels")
    ssdg_run("import", world, paths["unlabeled"], "--split", "unlabeled", "--kind", "unlabeled")
    paths["predictions"].mkdir()
    for sid in (world / "ImageSets" / "unlabeled.txt").read_text().split():
        lines = (world / "training" / "label_2" / f"{sid}.txt").read_text().splitlines()
        (paths["predictions"] / f"{sid}.txt").write_text("".join(f"{line} 0.9\n" for line in lines))
    ssdg_run("pseudo-label", paths["unlabeled"], paths["predictions"], paths["pseudo"])
    paths["world"] = world
    return paths


def background_report(paths: dict[str, Path], root: Path) -> dict[str, np.ndarray]:
    truth = load_rgb(truth_background_path(paths["world"], NEW_CAMERA))
    images = {}
    print(f"[background] new camera {NEW_CAMERA}, ghost = more than {GHOST_LEVELS} levels off the empty road")
    for method, flags in BACKGROUND_METHODS.items():
        out = root / f"bg-{method}"
        ssdg_run("extract-bg", paths["pseudo"], out, *flags)
        (row,) = [s for s in ShardSet(out) if s.camera_id == NEW_CAMERA]
        images[method] = decode_rgb(row.image)
        p = row.provenance
        ghost = background_ghost_share(images[method], truth)
        print(f"  truth as pseudo-labels (0.9), {method:7s}: PSNR {psnr(images[method], truth):5.1f} dB, ghost "
              f"{100 * ghost:.3f} %  (never free {100 * p['never_free_fraction']:.2f} %, "
              f"filled {100 * p.get('filled_fraction', 0.0):.2f} %)")
    ssdg_run("extract-bg", paths["unlabeled"], root / "bg-nolabel")
    (row,) = [s for s in ShardSet(root / "bg-nolabel") if s.camera_id == NEW_CAMERA]
    image = decode_rgb(row.image)
    print(f"  no labels (every method is the plain median): PSNR {psnr(image, truth):5.1f} dB, ghost "
          f"{100 * background_ghost_share(image, truth):.3f} %")
    images["truth"] = truth
    return images


def segmenter_report(width: int, height: int, frames: int):
    scene = make_scene(0, domain="source", seed=0, width=width, height=height, frames=frames)
    ren = SceneRenderer(scene)
    rendered = [ren.render(t) for t in range(frames)]
    bg = ren.background.image(scene.look)
    for name in ("hull", "bgdiff", "grabcut"):
        ious = []
        for f in rendered:
            objs = frame_sample(f, "x", "x").objects
            inst, _, _ = segment_arrays(create_segmenter(name), f.image, objs, f.camera, bg)
            ious += [iou(inst == k + 1, f.instance == k + 1) for k, o in enumerate(f.objects)
                     if o.occlusion == 0 and o.truncation == 0 and o.visible_pixels >= 150]
        print(f"[masks] {name:8s} mean IoU {np.mean(ious):.3f} over {len(ious)} unoccluded objects >= 150 px")


def object_of(frame, track_id: int):
    """(index, FrameObject) of ``track_id`` in a render, or None when it is not fully visible there."""
    for k, o in enumerate(frame.objects):
        if o.track_id == track_id:
            return (k, o) if o.occlusion == 0 and o.truncation == 0 else None
    return None


def transfer_scores(rect, j: int, truth_frame, k: int, truth_bg: np.ndarray, label_uv, truth_uv):
    """Corner error (px), mask IoU and PSNR inside the union of the masks of one transferred object."""
    mine, true = rect.instance == j + 1, truth_frame.instance == k + 1
    others = (truth_frame.instance > 0) & ~true
    union = (mine | true) & ~others
    pasted = np.where(mine[..., None], rect.image, truth_bg)
    return np.abs(label_uv - truth_uv).max(), iou(mine, true), psnr(pasted, truth_frame.image, union)


def height_report(width: int, height: int, frames: int, images_dir: Path | None):
    """Shift vs ray against renders from a camera at another height (same foot, pitched +3 deg, zoom 1.1)."""
    scene = make_scene(0, domain="source", seed=0, width=width, height=height, frames=frames)
    ren = SceneRenderer(scene)
    picture = None
    print("[height] transfer into a camera dH higher (pitch +3 deg, focal x1.1); fully visible objects >= 150 px;"
          " truth = the road user standing on the road where the label puts it, rendered")
    for dh in (0.0, 0.3, 1.0, -1.0, 2.0):
        K2 = scene.view.K @ np.diag([1.1, 1.1, 1.0])
        view_b = moved_view(turned_view(scene.view, K2, pitch_deg=3.0, roll_deg=0.0, width=width, height=height),
                            [0.0, 0.0, dh])
        ren_b = SceneRenderer(scene, view_b)
        bg_b = ren_b.background.image(scene.look)
        scores = {"shift": [], "ray": []}
        for t in range(0, frames, max(1, frames // 4)):
            a = ren.render(t)
            truth_b = ren_b.render(t)
            src = frame_sample(a, "x", "x")
            for mode in scores:
                rect = rectify_arrays(a.image, np.ones((height, width), bool), a.instance, src.objects, a.camera,
                                      view_b.camera, height_mode=mode, content="instances")
                for j, k_src in enumerate(rect.kept):
                    o = a.objects[k_src]
                    if o.occlusion or o.truncation or o.visible_pixels < 150:
                        continue
                    label_uv, _ = view_b.camera.project_ground(box_corners(rect.objects.boxes[j:j + 1]))
                    if mode == "shift":  # the road user stays where it was: seen by B at its own place
                        hit = object_of(truth_b, o.track_id)
                        if hit is None:
                            continue
                        truth_frame, truth_cam, bg = truth_b, view_b.camera, bg_b
                    else:  # moved along its ray by t: render it from B shifted by (1 - t) (x, y)
                        scale = rect.objects.boxes[j, 0] / o.box[0]
                        view_k = moved_view(view_b, [(1 - scale) * o.box[0], (1 - scale) * o.box[1], 0.0])
                        ren_k = SceneRenderer(scene, view_k)
                        truth_frame = ren_k.render(t)
                        hit = object_of(truth_frame, o.track_id)
                        if hit is None:
                            continue
                        truth_cam, bg = view_k.camera, ren_k.background.image(scene.look)
                    k, true_obj = hit
                    truth_uv, _ = truth_cam.project_ground(box_corners(true_obj.box[None]))
                    scores[mode].append(transfer_scores(rect, j, truth_frame, k, bg, label_uv, truth_uv))
                    if images_dir is not None and dh == 1.0 and picture is None and mode == "ray" \
                            and o.visible_pixels > 1500:
                        picture = (rect, j, truth_frame, k, bg, a, k_src, dh)
        for mode, rows in scores.items():
            err, ious, psnrs = np.array(rows).T
            print(f"  dH {dh:+.1f} m, {mode:5s}: label corner error mean {err.mean():6.2f} px (max {err.max():6.2f}), "
                  f"mask IoU {ious.mean():.3f}, PSNR in the masks {psnrs.mean():5.1f} dB over {len(rows)} objects")
    if picture is not None:
        write_transfer_picture(images_dir / "ssdg_ray_transfer.png", picture)


def write_transfer_picture(path: Path, picture):
    rect, j, truth_frame, k, bg, src_frame, k_src, dh = picture
    ys, xs = np.nonzero((rect.instance == j + 1) | (truth_frame.instance == k + 1))
    pad = 12
    y0, y1 = max(0, ys.min() - pad), ys.max() + pad
    x0, x1 = max(0, xs.min() - pad), xs.max() + pad
    pasted = np.where((rect.instance == j + 1)[..., None], rect.image, bg)
    sy, sx = np.nonzero(src_frame.instance == k_src + 1)
    src_crop = src_frame.image[max(0, sy.min() - pad):sy.max() + pad, max(0, sx.min() - pad):sx.max() + pad]
    crops = [src_crop, pasted[y0:y1, x0:x1], truth_frame.image[y0:y1, x0:x1]]
    hmax = max(c.shape[0] for c in crops)
    row = np.concatenate([np.pad(c, ((0, hmax - c.shape[0]), (0, 4), (0, 0)), constant_values=255) for c in crops],
                         axis=1)
    scale = max(1, 240 // hmax)
    row = cv2.resize(row, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(path), cv2.cvtColor(row, cv2.COLOR_RGB2BGR))
    print(f"  wrote {path} (source camera | ray-transferred into a camera {dh:.1f} m higher, on its empty road "
          f"| the true render)")


def compose_report(paths: dict[str, Path], root: Path, truth: np.ndarray):
    """Background residue of composed images per background method, and the compose invariants."""
    ssdg_run("extract-bg", paths["labeled"], root / "bg-labeled")
    ssdg_run("segment", paths["labeled"], root / "labeled-masked", "--segmenter", "bgdiff",
             "--backgrounds", root / "bg-labeled")
    ssdg_run("segment", paths["pseudo"], root / "pseudo-masked", "--segmenter", "bgdiff",
             "--backgrounds", root / "bg-filled")
    ssdg_run("rectify", root / "labeled-masked", root / "pseudo-masked", root / "bg-filled", root / "rectified",
             "--include-own-camera", "--height-mode", "ray")
    for method in BACKGROUND_METHODS:
        out = root / f"composed-{method}"
        ssdg_run("compose", root / "rectified", root / f"bg-{method}", out, "--images-per-background", "12")
        residue, pasted, objects = [], [], 0
        bad_bev = bad_iou = outside = outside_polygon = 0
        for row in ShardSet(out):
            image, inst = decode_rgb(row.image), decode_instance_mask(row.instance_mask)
            residue.append(background_ghost_share(image, truth, where=inst == 0))
            pasted.append((inst > 0).mean())
            objects += len(row.objects)
            feet = bev_footprints(row.objects.boxes)
            hulls = hull_masks(row.camera, row.objects.boxes)
            proj = project_boxes(row.camera, row.objects.boxes)
            for m in range(len(row.objects)):
                rest = [i for i in range(len(row.objects)) if i != m]
                bad_bev += int(footprints_overlap(feet[m], feet[rest]).any())
                bad_iou += int((box_iou(row.objects.box2d[m], row.objects.box2d[rest]) >= 0.25).any())
                grown = cv2.dilate(hulls[m].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
                outside += int(((inst == m + 1) & ~grown).sum())
                polygon = grown_hull_in_window(proj.corners_uv[m], slice(0, inst.shape[0]), slice(0, inst.shape[1]),
                                               HULL_TOLERANCE_PX)
                outside_polygon += int(((inst == m + 1) & ~polygon).sum())
        print(f"[compose] on the {method:6s} background: residue {100 * np.mean(residue):.3f} % of the pixels outside "
              f"the pasted masks (max {100 * np.max(residue):.3f} %), {len(residue)} images, {objects} objects, "
              f"{100 * np.mean(pasted):.1f} % of the image pasted; BEV overlaps {bad_bev}, visible-box IoU >= 0.25 "
              f"{bad_iou}; mask pixels outside the projected box: {outside} beyond its pixels dilated by 1, "
              f"{outside_polygon} beyond its polygon grown by {HULL_TOLERANCE_PX} px (what compose clips to)")


def write_background_picture(path: Path, images: dict[str, np.ndarray]):
    h, w = images["truth"].shape[:2]
    top = slice(0, h // 2)
    tiles = [images[name][top] for name in ("masked", "filled", "truth")]
    sheet = np.concatenate([np.pad(t, ((0, 4), (0, 0), (0, 0)), constant_values=255) for t in tiles], axis=0)
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    print(f"  wrote {path} (upper half of the new camera's background: masked median | filled | truth)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--images", type=Path, default=None, help="write the pictures of docs/ssdg.md here")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    with tempfile.TemporaryDirectory(prefix="ssdg-quality-") as tmp:
        root = Path(tmp)
        paths = make_world(root, width, height, args.frames, args.seed)
        images = background_report(paths, root)
        if args.images is not None:
            write_background_picture(args.images / "ssdg_background_fill.png", images)
        segmenter_report(width, height, args.frames)
        height_report(width, height, args.frames, args.images)
        compose_report(paths, root, images["truth"])


if __name__ == "__main__":
    main()
