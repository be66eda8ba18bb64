"""Quality of the SSDG steps on the synthetic world, scored against its rendered truth.

Prints, side by side, the figures of docs/ssdg.md:

1. background PSNR and ghost share (pixels more than 30 grey levels off the rendered empty
   road) of the new camera per method (plain median, masked median, filled, filled and
   masked with the frames' own foreground: the default), with the world's truth given as
   pseudo-labels at score 0.9, and without labels (plain median, own foreground);
2. mean mask IoU per segmenter;
3. height transfer per ``--height-mode`` (shift, ray) against a render of the same scene
   from a camera at another height: label corner error (px), mask IoU and PSNR inside the
   object masks;
4. composed images (``--placement source``): background residue (pixels outside the
   pasted masks more than 30 levels off the rendered empty road, i.e. road users no label
   covers) per background method, and the compose invariants.

The world of 1-4 is ``ssdg synth --scenes 3 --frames 30 --size 640x360 --seed 5`` by
default (scene2 is the new camera); every SSDG step runs as its ``ssdg`` command. The
look figures (:func:`look_report`) run the user's steps on ``ssdg synth W --scenes 3
--frames 36 --size 640x360 --seed 0 --frame-interval 10`` twice, with the paper's
settings and with the defaults (sun shadows cast), and score them against the world's truth:

5. pastes with a hole (part of the source silhouette hidden by something not pasted with
   it) or a cut edge (the source truncation exceeds the truncation in the new image);
6. the pasted colours against the same objects re-rendered under the new camera's light,
   and the gain per source camera against the true light ratio;
7. the new camera's background without a teacher (ghost share, PSNR), and the labelled
   cameras' backgrounds (labels as teacher) for what the ghost fix costs there;
8. sun shadows: the shadow model ``extract-bg`` finds for each camera against its scene's
   sun (direction, length per metre of height, darkening), shadow pixels per road-user
   pixel in the composed images against the new camera's own frames, and per pasted object
   the IoU of its drawn shadow with the true sun's.

::

    nice .venv/bin/python bench/ssdg_quality.py [--size 640x360] [--frames 30] [--seed 5] [--images DIR]
        [--parts steps,look] [--results docs/results/ssdg_look.json]

``--images DIR`` also writes the pictures of docs/ssdg.md; ``--results`` the look figures as JSON.

9. placement (``--parts placement``: ``--placement source`` against the default
   ``traffic``) on the world and steps a user runs (``ssdg synth W --scenes 3 --frames 36
   --size 640x360 --seed 0 --frame-interval 10``, imports, ``extract-bg`` of each,
   ``segment --segmenter bgdiff``, ``rectify --height-mode ray``, ``compose --t-iou
   0.25``), scored against every frame of the new camera
   (:mod:`sgv3d_data.evaluation.placement_truth`): objects on the true traffic area of
   their group, vehicles within 20 deg of the local traffic direction, objects inside the
   BEV grid, objects over nearer scenery, objects per image, class mix, share per source
   camera; and the label-corner error of relocated objects against a true render of the
   world turned about the camera's vertical. ``--placement-results FILE`` writes these
   figures as JSON (docs/results/ssdg_placement.json).
"""
from __future__ import annotations

import argparse
import dataclasses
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
from sgv3d_data.pipeline.compose import HULL_TOLERANCE_PX, ComposeConfig
from sgv3d_data.pipeline.masks import grown_hull_in_window, hull_masks
from sgv3d_data.pipeline.overlap import box_iou, footprints_overlap
from sgv3d_data.pipeline.rectify import rectify_arrays
from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import create_segmenter
from sgv3d_data.shards import METADATA_COLUMNS
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.evaluation.placement_truth import heading_error_deg, inside_grid, on_traffic_area, over_nearer_scenery
from sgv3d_data.geometry.boxes import rotation_z
from sgv3d_data.pipeline.relocate import relocate
from sgv3d_data.pipeline.shadows import ShadowModel, shadow_mask
from sgv3d_data.pipeline.traffic_map import GROUPS, group_index, load_traffic_map, traffic_map_path
from sgv3d_data.synth import SceneRenderer, SynthConfig, View, generate, make_scene
from sgv3d_data.synth.meshes import pose
from sgv3d_data.synth.raster import rasterize
from sgv3d_data.synth.render import project_triangles, sun_shadow
from sgv3d_data.synth.scene import source_mount_height
from sgv3d_data.synth.traffic import TrafficConfig, build_paths
from sgv3d_data.synth.writer import world_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root, for the test helpers
from tests.pipeline.synth_frames import frame_sample, moved_view, turned_view  # noqa: E402
from tests.pipeline.toy_world import iou, psnr  # noqa: E402

NEW_CAMERA = "scene2"
BACKGROUND_METHODS = {"plain": ["--no-mask-objects", "--foreground-iterations", "0"],
                      "masked": ["--no-fill", "--foreground-iterations", "0"], "filled": ["--foreground-iterations", "0"],
                      "default": []}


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
    for name, flags in (("plain median", ["--foreground-iterations", "0"]), ("own foreground (default)", [])):
        out = root / f"bg-nolabel-{name.split()[0]}"
        ssdg_run("extract-bg", paths["unlabeled"], out, *flags)
        (row,) = [s for s in ShardSet(out) if s.camera_id == NEW_CAMERA]
        image = decode_rgb(row.image)
        print(f"  no labels, {name}: PSNR {psnr(image, truth):5.1f} dB, ghost "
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


def compose_invariants(row, inst: np.ndarray) -> np.ndarray:
    """(4,) counts in a composed row: objects sharing the road, objects with visible-box IoU >= 0.25, mask pixels
    beyond their projected box's pixels dilated by 1, and beyond its polygon grown by ``HULL_TOLERANCE_PX``."""
    out = np.zeros(4, int)
    feet = bev_footprints(row.objects.boxes)
    hulls = hull_masks(row.camera, row.objects.boxes)
    proj = project_boxes(row.camera, row.objects.boxes)
    for m in range(len(row.objects)):
        rest = [i for i in range(len(row.objects)) if i != m]
        out[0] += int(footprints_overlap(feet[m], feet[rest]).any())
        out[1] += int((box_iou(row.objects.box2d[m], row.objects.box2d[rest]) >= 0.25).any())
        grown = cv2.dilate(hulls[m].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        out[2] += int(((inst == m + 1) & ~grown).sum())
        polygon = grown_hull_in_window(proj.corners_uv[m], slice(0, inst.shape[0]), slice(0, inst.shape[1]),
                                       HULL_TOLERANCE_PX)
        out[3] += int(((inst == m + 1) & ~polygon).sum())
    return out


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
        ssdg_run("compose", root / "rectified", root / f"bg-{method}", out, "--images-per-background", "12",
                 "--placement", "source")
        residue, pasted, objects = [], [], 0
        counts = np.zeros(4, int)
        for row in ShardSet(out):
            image, inst = decode_rgb(row.image), decode_instance_mask(row.instance_mask)
            residue.append(background_ghost_share(image, truth, where=inst == 0))
            pasted.append((inst > 0).mean())
            objects += len(row.objects)
            counts += compose_invariants(row, inst)
        bad_bev, bad_iou, outside, outside_polygon = counts.tolist()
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


PLACEMENT_WORLD = SynthConfig(scenes=3, frames=36, width=640, height=360, seed=0, image_format="jpeg",
                              traffic=TrafficConfig(frame_interval_s=10.0))


def placement_rows(rows) -> dict:
    """Figures of a list of ``(boxes (N, 7), categories, instance (H, W), camera, origins)`` in the new scene."""
    scene = world_scene(PLACEMENT_WORLD, 2)
    paths = build_paths(scene.layout)
    bg = SceneRenderer(scene).background
    scenery = np.where(~bg.ground & np.isfinite(bg.depth), bg.depth, np.inf)
    on_area, heading_ok, grid, scenery_hits, per_image, groups, origins = [], [], [], [], [], [], []
    for boxes, categories, instance, camera, origin in rows:
        g = group_index(categories)
        keep = g >= 0
        boxes, categories, g = boxes[keep], [c for c, k in zip(categories, keep) if k], g[keep]
        ids = np.flatnonzero(keep) + 1
        on_area += on_traffic_area(paths, boxes, categories).tolist()
        heading_ok += (heading_error_deg(paths, boxes[g == 0]) <= 20.0).tolist()
        grid += inside_grid(boxes).tolist()
        relabelled = np.where(np.isin(instance, ids), np.searchsorted(ids, instance) + 1, 0)
        scenery_hits += over_nearer_scenery(relabelled, boxes, camera, scenery).tolist()
        per_image.append(len(boxes))
        groups += g.tolist()
        origins += [o for o, k in zip(origin, keep) if k]
    groups = np.array(groups)
    return {"images": len(rows), "objects": int(len(groups)),
            "on_traffic_area": float(np.mean(on_area)), "vehicles_with_traffic_20deg": float(np.mean(heading_ok)),
            "inside_bev_grid": float(np.mean(grid)), "over_nearer_scenery": float(np.mean(scenery_hits)),
            "objects_per_image": float(np.mean(per_image)),
            "class_mix": {name: float(np.mean(groups == k)) for k, name in enumerate(GROUPS)},
            "origins": origins}


def relocation_error(width: int, height: int, frames: int = 12) -> dict:
    """Label-corner error (px) and mask IoU of objects turned by :func:`relocate` against a true render.

    The truth: the same frame rendered by the camera turned by -theta about the vertical
    through its centre, which sees the world as the camera sees it turned by theta.
    """
    scene = make_scene(0, domain="source", seed=0, width=width, height=height, frames=frames)
    ren, cam = SceneRenderer(scene), scene.view.camera
    rng = np.random.default_rng(0)
    errors, ious = [], []
    for t in range(frames):
        frame = ren.render(t)
        theta = float(np.deg2rad(rng.uniform(-30.0, 30.0)))
        turn = np.eye(4)
        turn[:3, :3] = rotation_z(theta)[0]
        view = View(scene.view.K, scene.view.cam_from_world @ turn, width, height)
        truth = SceneRenderer(scene, view).render(t)
        by_track = {o.track_id: (k, o) for k, o in enumerate(truth.objects)}
        src = frame_sample(frame, "x", "x")
        for k, o in enumerate(frame.objects):
            hit = by_track.get(o.track_id)
            if o.occlusion or o.truncation or o.visible_pixels < 150 or hit is None or hit[1].occlusion \
                    or hit[1].truncation:
                continue
            moved = relocate(frame.image, frame.instance == k + 1, src.objects.box2d[k], src.objects.boxes[k], cam,
                             theta)
            if moved is None:
                continue
            label_uv, _ = cam.project_ground(box_corners(moved.box[None]))
            true_uv, _ = view.camera.project_ground(box_corners(hit[1].box[None]))
            errors.append(float(np.abs(label_uv - true_uv).max()))
            mine = np.zeros((height, width), bool)
            mine[moved.rows, moved.cols] = moved.mask
            ious.append(iou(mine, truth.instance == hit[0] + 1))
    errors = np.array(errors)
    return {"objects": len(errors), "median_px": float(np.median(errors)), "p90_px": float(np.percentile(errors, 90)),
            "max_px": float(errors.max()), "mask_iou_mean": float(np.mean(ious))}


def source_share(origins: list[str], camera_of: dict[str, str]) -> dict:
    """Share of objects per source camera (``origin`` = ``source_sample_id#index``)."""
    cams = [camera_of[o.rsplit("#", 1)[0]] for o in origins]
    return {c: cams.count(c) / len(cams) for c in sorted(set(cams))} if cams else {}


#: The ``ssdg compose --max-step-error`` values the placement check compares (px; 1 is the default).
MAX_STEP_ERROR_SWEEP_PX = (0.0, 1.0, 2.0, 3.0)
#: The figures the sweep keeps of each value.
SWEEP_FIGURES = ("objects_per_image", "on_traffic_area", "vehicles_with_traffic_20deg", "inside_bev_grid",
                 "over_nearer_scenery")


def composed_figures(out: Path, camera_of: dict[str, str]) -> dict:
    """:func:`placement_rows` of a composed set, its invariants, the share of each source camera
    and, for ``--placement traffic``, its relocation moves (turn, range step, their label-corner error)."""
    rows = [(r.objects.boxes, list(r.objects.category), decode_instance_mask(r.instance_mask), r.camera,
             list(r.objects.origin)) for r in ShardSet(out)]
    figures = placement_rows(rows)
    counts = sum(compose_invariants(r, inst) for r, (_, _, inst, _, _) in zip(ShardSet(out), rows))
    figures["invariants"] = dict(zip(("bev_overlaps", "iou_over_0.25", "pixels_beyond_hull_dilated_1",
                                      "pixels_beyond_polygon"), counts.tolist()))
    figures["share_per_source_camera"] = source_share(figures.pop("origins"), camera_of)
    moves = [m for r in ShardSet(out).iter_samples(columns=METADATA_COLUMNS) for m in r.provenance.get("relocation", [])]
    if moves:
        moves = np.array(moves).reshape(-1, 3)
        figures["relocation"] = {"turn_deg_abs_median": float(np.median(np.abs(moves[:, 0]))),
                                 "range_step_abs_median": float(np.median(np.abs(moves[:, 1] - 1))),
                                 "step_error_px_median": float(np.median(moves[:, 2])),
                                 "step_error_px_p90": float(np.percentile(moves[:, 2], 90)),
                                 "step_error_px_max": float(moves[:, 2].max())}
    return figures


def placement_report(root: Path, images_dir: Path | None) -> dict:
    """Paper placement against the traffic default on the check's world (see the module docstring)."""
    world, cfg = root / "pw", PLACEMENT_WORLD
    ssdg_run("synth", world, "--scenes", cfg.scenes, "--frames", cfg.frames, "--size", f"{cfg.width}x{cfg.height}",
             "--seed", cfg.seed, "--frame-interval", cfg.traffic.frame_interval_s)
    p = {name: root / f"p-{name}" for name in ("L", "U", "BGU", "BGL", "LM", "R")}
    ssdg_run("import", world, p["L"], "--split", "train")
    ssdg_run("import", world, p["U"], "--split", "unlabeled", "--kind", "unlabeled")
    ssdg_run("extract-bg", p["U"], p["BGU"])
    ssdg_run("extract-bg", p["L"], p["BGL"])
    ssdg_run("segment", p["L"], p["LM"], "--segmenter", "bgdiff", "--backgrounds", p["BGL"])
    ssdg_run("rectify", p["LM"], p["BGU"], p["R"], "--height-mode", "ray")
    camera_of = {s.sample_id: s.camera_id for s in ShardSet(p["LM"]).iter_samples(columns=METADATA_COLUMNS)}
    results = {"world": f"ssdg synth W --scenes {cfg.scenes} --frames {cfg.frames} --size {cfg.width}x{cfg.height} "
                        f"--seed {cfg.seed} --frame-interval {cfg.traffic.frame_interval_s:g}"}
    objects = json.loads((world / "truth" / "objects.json").read_text())
    real = []
    scene = world_scene(cfg, 2)
    for fid, entry in sorted(objects.items()):
        if entry["scene"] != "scene2":
            continue
        labelled = [o for o in entry["objects"] if o["label_line"]]
        inst = decode_instance_mask((world / "truth" / "instance_mask" / f"{fid}.png").read_bytes())
        order = np.array([o["label_line"] for o in labelled], int)
        remap = np.zeros(max(order.max(initial=0), int(inst.max())) + 1, np.uint16)
        remap[order] = np.arange(1, len(order) + 1)
        real.append((np.array([o["box"] for o in labelled]).reshape(-1, 7), [o["category"] for o in labelled],
                     remap[inst], scene.view.camera, [""] * len(labelled)))
    results["real"] = {k: v for k, v in placement_rows(real).items() if k != "origins"}
    tmap = load_traffic_map(traffic_map_path(p["BGU"], "scene2"))
    results["traffic_map"] = {"per_frame": dict(zip(GROUPS, tmap.per_frame.round(3).tolist())), **tmap.provenance}
    print(f"[placement] {results['world']}; truth: every frame of scene2 ({len(real)} frames)")
    for placement in ("source", "traffic", "traffic-incomplete"):
        out = root / f"p-composed-{placement}"
        flags = ["--allow-incomplete"] if placement.endswith("incomplete") else []
        ssdg_run("compose", p["R"], p["BGU"], out, "--t-iou", "0.25", "--placement", placement.split("-")[0], *flags)
        results[placement] = composed_figures(out, camera_of)
        if images_dir is not None and placement == "traffic":
            write_composed_picture(images_dir / "ssdg_placement.png", root / "p-composed-source", out)
    results["max_step_error_sweep"] = {}
    for px in MAX_STEP_ERROR_SWEEP_PX:
        out = root / f"p-composed-step{px:g}"
        if px == ComposeConfig().max_step_error_px:
            figures = results["traffic"]
        else:
            ssdg_run("compose", p["R"], p["BGU"], out, "--t-iou", "0.25", "--max-step-error", px)
            figures = composed_figures(out, camera_of)
        results["max_step_error_sweep"][f"{px:g}"] = {k: figures[k] for k in SWEEP_FIGURES} | {
            "step_error_px_p90": figures["relocation"]["step_error_px_p90"]}
    results["relocation"] = relocation_error(cfg.width, cfg.height)
    header = f"  {'figure':46s} {'real frames':>12s} {'source':>10s} {'traffic':>10s} {'incomplete':>10s}"
    print(header)
    for key, label in (("on_traffic_area", "on the true traffic area of their group"),
                       ("vehicles_with_traffic_20deg", "vehicles within 20 deg of the traffic"),
                       ("inside_bev_grid", "inside the BEV grid"),
                       ("over_nearer_scenery", "over half their pixels over nearer scenery")):
        print(f"  {label:46s} {100 * results['real'][key]:11.1f}% {100 * results['source'][key]:9.1f}% "
              f"{100 * results['traffic'][key]:9.1f}% {100 * results['traffic-incomplete'][key]:9.1f}%")
    print(f"  {'objects per image':46s} {results['real']['objects_per_image']:12.1f} "
          f"{results['source']['objects_per_image']:10.1f} {results['traffic']['objects_per_image']:10.1f} "
          f"{results['traffic-incomplete']['objects_per_image']:10.1f}")
    for name in GROUPS:
        print(f"  {'class mix: ' + name:46s} {100 * results['real']['class_mix'][name]:11.1f}% "
              f"{100 * results['source']['class_mix'][name]:9.1f}% {100 * results['traffic']['class_mix'][name]:9.1f}% "
              f"{100 * results['traffic-incomplete']['class_mix'][name]:9.1f}%")
    for placement in ("source", "traffic", "traffic-incomplete"):
        print(f"  invariants, {placement:7s}: {results[placement]['invariants']}")
    for placement in ("source", "traffic", "traffic-incomplete"):
        share = ", ".join(f"{c} {100 * v:.1f} %" for c, v in results[placement]["share_per_source_camera"].items())
        print(f"  share per source camera, {placement:18s}: {share}")
    r = results["relocation"]
    print(f"  turned objects vs a true render of the turned world: label corner error median {r['median_px']:.3f} px, "
          f"p90 {r['p90_px']:.3f} px, max {r['max_px']:.3f} px, mask IoU {r['mask_iou_mean']:.3f} over {r['objects']} "
          f"objects")
    for placement in ("traffic", "traffic-incomplete"):
        m = results[placement]["relocation"]
        print(f"  pasted objects ({placement}): turn |theta| median {m['turn_deg_abs_median']:.1f} deg, range step "
              f"median {100 * m['range_step_abs_median']:.1f} %, its label corner error median "
              f"{m['step_error_px_median']:.3f} px, p90 {m['step_error_px_p90']:.3f} px, max "
              f"{m['step_error_px_max']:.3f} px")
    print("  --max-step-error (px): " + "; ".join(
        f"{px}: {v['objects_per_image']:.1f} objects / image, {100 * v['on_traffic_area']:.1f} % on the traffic area, "
        f"{100 * v['vehicles_with_traffic_20deg']:.1f} % of vehicles with it, step error p90 {v['step_error_px_p90']:.2f}"
        for px, v in results["max_step_error_sweep"].items()))
    print(f"  traffic map: {results['traffic_map']['blobs']} blobs in {results['traffic_map']['frames']} frames, "
          f"road users per frame {results['traffic_map']['per_frame']}, {results['traffic_map']['front_pixels']} "
          f"scenery-in-front pixels")
    if images_dir is not None:
        picture = cv2.imread(str(p["BGU"] / "_previews" / "scene2_traffic.png"))
        cv2.imwrite(str(images_dir / "ssdg_traffic_map.png"),
                    cv2.resize(picture, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA))
        print(f"  wrote {images_dir / 'ssdg_traffic_map.png'} and {images_dir / 'ssdg_placement.png'}")
    return results


def write_composed_picture(path: Path, source_dir: Path, traffic_dir: Path):
    """The first two composed images of each placement, side by side (source left, traffic right), at 3/4 size."""
    pairs = [[decode_rgb(r.image) for r in list(ShardSet(d))[:2]] for d in (source_dir, traffic_dir)]
    column = [np.concatenate([np.pad(im, ((0, 4), (0, 4), (0, 0)), constant_values=255) for im in ims], axis=0)
              for ims in pairs]
    sheet = cv2.resize(np.concatenate(column, axis=1), None, fx=0.75, fy=0.75, interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))


# --- the new camera's look: whole instances, its light, ghost-free background without a teacher -----------------

LOOK_WORLD = dict(scenes=3, frames=36, seed=0, frame_interval=10.0)
#: A paste has a hole when at least this share of its source silhouette was hidden by something not pasted with it:
#: a fifth (KITTI's occlusion level 1, what the source label calls occluded), and the stricter 5 %.
HOLE_SHARES = (0.2, 0.05)
#: A paste has a cut edge when its source truncation exceeds its truncation in the new image by more than this.
CUT_SHARE = 0.02
#: What a look the renderer re-lights a source frame with: the new camera's light, haze and sensor.
LIGHT_FIELDS = ("sun_azimuth", "sun_elevation", "sun", "ambient", "tint", "haze_m", "sky_horizon", "noise_sigma",
                "blur_sigma")
LOOK_SETTINGS = {
    "paper": {"extract-bg": ["--foreground-iterations", "0"],
              "compose": ["--allow-incomplete", "--light", "none", "--shadow", "none"]},
    "new": {"extract-bg": [], "compose": ["--shadow", "cast"]},
}


def luminance(rgb) -> np.ndarray:
    """Rec. 601 luma of RGB values (..., 3)."""
    return np.asarray(rgb, np.float64) @ np.array([0.299, 0.587, 0.114])


def look_world(root: Path, width: int, height: int) -> tuple[Path, SynthConfig, dict[str, Path]]:
    """The issue's check world, imported: ``ssdg synth W --scenes 3 --frames 36 --seed 0 --frame-interval 10``."""
    world = root / "W"
    config = SynthConfig(scenes=LOOK_WORLD["scenes"], frames=LOOK_WORLD["frames"], width=width, height=height,
                         seed=LOOK_WORLD["seed"], traffic=TrafficConfig(frame_interval_s=LOOK_WORLD["frame_interval"]))
    generate(world, config)
    paths = {"labeled": root / "lab", "unlabeled": root / "unl"}
    ssdg_run("import", world, paths["labeled"], "--split", "train", "--allow-empty-labels")
    ssdg_run("import", world, paths["unlabeled"], "--split", "unlabeled", "--kind", "unlabeled")
    return world, config, paths


def look_steps(root: Path, paths: dict[str, Path], name: str) -> dict[str, Path]:
    """The user's steps with one setting of ``LOOK_SETTINGS``: extract-bg of both sets, segment, rectify, compose."""
    flags = LOOK_SETTINGS[name]
    out = {k: root / f"{name}-{k}" for k in ("bg-lab", "bg-new", "segmented", "rectified", "composed")}
    ssdg_run("extract-bg", paths["labeled"], out["bg-lab"], *flags["extract-bg"])
    ssdg_run("extract-bg", paths["unlabeled"], out["bg-new"], *flags["extract-bg"])
    ssdg_run("segment", paths["labeled"], out["segmented"], "--segmenter", "bgdiff", "--backgrounds", out["bg-lab"])
    ssdg_run("rectify", out["segmented"], out["bg-new"], out["rectified"], "--height-mode", "ray")
    out["summary"] = ssdg_run("compose", out["rectified"], out["bg-new"], out["composed"], "--t-iou", "0.25",
                              *flags["compose"])
    return out


def world_scenes(config: SynthConfig) -> list:
    """The world's scenes, built as ``ssdg synth`` builds them (held-out cameras on the source poles)."""
    sources = config.scenes - config.heldout_scenes
    scenes = []
    for i in range(config.scenes):
        domain = config.domain(i)
        mount = (source_mount_height(config.seed, (i - sources) % sources, config.width, config.height)
                 if domain == "target" and sources > 0 else None)
        scenes.append(make_scene(i, domain=domain, seed=config.seed, width=config.width, height=config.height,
                                 frames=config.frames, traffic=config.traffic, mount_height_m=mount))
    return scenes


def relit(scene, new_scene):
    """``scene`` with ``new_scene``'s light, haze and sensor (its own surfaces and road users)."""
    look = dataclasses.replace(scene.look, **{k: getattr(new_scene.look, k) for k in LIGHT_FIELDS})
    return dataclasses.replace(scene, look=look)


def silhouette_pixels(renderer: SceneRenderer, t: int, track_id: int) -> np.ndarray:
    """(H, W) bool: every pixel road user ``track_id`` covers in frame ``t``, hidden or not (in the image)."""
    view = renderer.view
    (state,) = [s for s in renderer.scene.traffic.states(t) if s.track_id == track_id]
    mesh = renderer._actor_mesh(state).transformed(pose((state.x, state.y, 0.0), yaw=state.yaw))
    uvt, dep, _ = project_triangles(view, mesh.triangles)
    frags = rasterize(uvt, dep, view.width, view.height)
    mask = np.zeros(view.width * view.height, bool)
    mask[frags.pixel] = True
    return mask.reshape(view.height, view.width)


class SourceTruth:
    """What the world's truth says about the source objects of composed rows (``origin`` = ``sid#index``)."""

    def __init__(self, world: Path, config: SynthConfig, labeled: Path):
        self.world = world
        self.objects = json.loads((world / "truth" / "objects.json").read_text())
        self.rows = {s.sample_id: s for s in ShardSet(labeled).iter_samples(columns=METADATA_COLUMNS)}
        self.scenes = world_scenes(config)
        self.renderers = {s.name: SceneRenderer(s) for s in self.scenes}
        self.relit = {s.name: SceneRenderer(relit(s, self.scenes[-1])) for s in self.scenes[:-1]}
        self._cache: dict = {}

    def entry(self, sid: str, index: int) -> dict:
        """The ``truth/objects.json`` entry of object ``index`` of labelled row ``sid`` (label line index + 1)."""
        (entry,) = [o for o in self.objects[sid]["objects"] if o["label_line"] == index + 1]
        assert np.allclose(entry["box"], self.rows[sid].objects.boxes[index], atol=1e-3), (sid, index)
        return entry

    def instance(self, sid: str) -> np.ndarray:
        return cv2.imread(str(self.world / "truth" / "instance_mask" / f"{sid}.png"), cv2.IMREAD_UNCHANGED)

    def hidden_by(self, sid: str, index: int) -> tuple[float, set[int]]:
        """Share of the object's silhouette hidden in its source frame, and who hid it (-1: scenery)."""
        key = ("hidden", sid, index)
        if key not in self._cache:
            entry, scene = self.entry(sid, index), self.objects[sid]["scene"]
            sil = silhouette_pixels(self.renderers[scene], self.objects[sid]["t"], entry["track_id"])
            inst = self.instance(sid)
            hidden = sil & (inst != index + 1)
            owners = {int(k) - 1 if k else -1 for k in np.unique(inst[hidden])}
            self._cache[key] = (hidden.sum() / max(sil.sum(), 1), owners)
        return self._cache[key]

    def source_pixels(self, sid: str, index: int) -> np.ndarray:
        """(n, 3) the object's visible pixels in its source frame (the frame as imported)."""
        key = ("frame", sid)
        if key not in self._cache:
            self._cache[key] = load_rgb(self.world / "training" / "image_2" / f"{sid}.jpg")
        return self._cache[key][self.instance(sid) == index + 1]

    def relit_pixels(self, sid: str, index: int) -> np.ndarray:
        """(n, 3) the object's visible pixels of its source frame rendered under the new camera's light."""
        key = ("relit", sid)
        if key not in self._cache:
            self._cache[key] = self.relit[self.objects[sid]["scene"]].render(self.objects[sid]["t"]).image
        return self._cache[key][self.instance(sid) == index + 1]


def whole_scores(composed: Path, truth: SourceTruth) -> dict:
    """Shares of pasted objects with a hole (hidden >= each of HOLE_SHARES by what is not pasted) or a cut edge."""
    n = cut = 0
    hole = dict.fromkeys(HOLE_SHARES, 0)
    either = dict.fromkeys(HOLE_SHARES, 0)
    for row in ShardSet(composed).iter_samples(columns=METADATA_COLUMNS):
        pasted = set(row.objects.origin)
        for m, origin in enumerate(row.objects.origin):
            sid, index = origin.rsplit("#", 1)
            index = int(index)
            share, owners = truth.hidden_by(sid, index)
            missing = any(j < 0 or f"{sid}#{j}" not in pasted for j in owners)
            has_cut = truth.rows[sid].objects.truncated[index] - row.objects.truncated[m] > CUT_SHARE
            n += 1
            cut += has_cut
            for limit in HOLE_SHARES:
                hole[limit] += share >= limit and missing
                either[limit] += (share >= limit and missing) or has_cut
    out = {"pasted": n, "cut": cut / n}
    for limit in HOLE_SHARES:
        out[f"hole_{round(100 * limit)}pct"] = hole[limit] / n
        out[f"hole_{round(100 * limit)}pct_or_cut"] = either[limit] / n
    return out


def light_scores(composed: Path, truth: SourceTruth) -> dict:
    """Mean RGB of the pasted pixels against the same objects rendered under the new camera's light.

    Per object, its reference is the mean of its source-frame pixels re-rendered under the
    new light, weighted by its pasted pixel count. Per source camera, the same weighting of
    the object's pixels in its source frame gives the gain that pasting realised (pasted /
    source) and the true gain of these objects (re-rendered / source): the first against
    ``ssdg compose``'s gain tells whether pasting keeps the gain, the second against the true
    gain of all the camera's road users whether the pasted objects are lit like the rest.
    """
    sums: dict[str, np.ndarray] = {}  # per source camera: pasted, source-frame and re-rendered RGB sums, pixels
    for row in ShardSet(composed):
        image, inst = decode_rgb(row.image), decode_instance_mask(row.instance_mask)
        for m, origin in enumerate(row.objects.origin):
            sid, index = origin.rsplit("#", 1)
            mine = inst == m + 1
            ref = truth.relit_pixels(sid, int(index))
            if not mine.any() or not len(ref):
                continue
            n = int(mine.sum())
            acc = sums.setdefault(truth.objects[sid]["scene"], np.zeros(10))
            acc[:3] += image[mine].sum(axis=0)
            acc[3:6] += truth.source_pixels(sid, int(index)).mean(axis=0) * n
            acc[6:9] += ref.mean(axis=0) * n
            acc[9] += n
    total = sum(sums.values())
    pasted, reference = total[:3] / total[9], total[6:9] / total[9]
    return {"pasted_rgb": pasted.round(1).tolist(), "true_rgb": reference.round(1).tolist(),
            "luminance_ratio": float(luminance(pasted) / luminance(reference)),
            "rgb_ratio": (pasted / reference).round(3).tolist(),
            "per_source": {cam: {"pixels": int(a[9]), "source_rgb": (a[3:6] / a[9]).round(2).tolist(),
                                 "true_rgb": (a[6:9] / a[9]).round(2).tolist(),
                                 "pasted_over_source": (a[:3] / a[3:6]).round(3).tolist(),
                                 "true_over_source": (a[6:9] / a[3:6]).round(3).tolist()}
                           for cam, a in sorted(sums.items())}}


def luminance_ratio_with_gains(per_source: dict, gains: dict) -> float:
    """The luminance ratio (pasted / true render) :func:`light_scores`' pasted objects would have if
    each source camera's objects took the gain ``gains[camera]`` (3,) exactly."""
    pasted = sum(np.asarray(v["source_rgb"]) * np.asarray(gains[cam]) * v["pixels"] for cam, v in per_source.items())
    true = sum(np.asarray(v["true_rgb"]) * v["pixels"] for v in per_source.values())
    return float(luminance(pasted) / luminance(true))


def used_gains(composed: Path, truth: SourceTruth) -> dict[str, list]:
    """The light gain (3,) ``ssdg compose`` gave the pasted objects of each source camera (from the
    composed rows' ``light_gains``; one per source camera and background)."""
    gains: dict[str, set] = {}
    for row in ShardSet(composed).iter_samples(columns=METADATA_COLUMNS):
        for origin, gain in zip(row.objects.origin, row.provenance["light_gains"]):
            if gain is not None:
                gains.setdefault(truth.objects[origin.rsplit("#", 1)[0]]["scene"], set()).add(tuple(gain))
    assert all(len(g) == 1 for g in gains.values()), gains
    return {cam: list(next(iter(g))) for cam, g in sorted(gains.items())}


def gain_scores(truth: SourceTruth, composed: dict[str, Path], bg_new: Path, world: Path) -> dict:
    """Per source camera: the true light ratio, the gains ``ssdg compose`` used (per ``--light``
    mode in ``composed``), and a road-to-road ratio."""
    scenes = truth.scenes
    new = scenes[-1]
    (bg_row,) = list(ShardSet(bg_new))
    used = {mode: used_gains(path, truth) for mode, path in composed.items()}
    true_bg = {s.name: load_rgb(truth_background_path(world, s.name)) for s in scenes}
    frames = {s.name: [sid for sid, o in truth.objects.items() if o["scene"] == s.name] for s in scenes}

    def road(name):  # the empty road where the scene's road users stand (bottom rows of their masks)
        feet = np.zeros(true_bg[name].shape[:2], bool)
        for sid in frames[name]:
            inst = truth.instance(sid)
            below = np.zeros_like(feet)
            below[1:] = inst[:-1] > 0
            feet |= below & (inst == 0)
        return np.median(true_bg[name][feet], axis=0)

    new_own = np.concatenate([load_rgb(world / "training" / "image_2" / f"{sid}.jpg")[truth.instance(sid) > 0]
                              for sid in frames[new.name]]).mean(axis=0)
    out = {"new_camera": {"foreground_rgb_estimated": np.round(bg_row.provenance["foreground_rgb"], 1).tolist(),
                          "road_user_rgb_true": new_own.round(1).tolist(), "road_rgb": road(new.name).tolist()}}
    for s in scenes[:-1]:
        src, lit = [], []
        for sid in frames[s.name]:
            inst = truth.instance(sid) > 0
            src.append(truth.renderers[s.name].render(truth.objects[sid]["t"]).image[inst])
            lit.append(truth.relit[s.name].render(truth.objects[sid]["t"]).image[inst])
        src, lit = np.concatenate(src).mean(axis=0), np.concatenate(lit).mean(axis=0)
        out[s.name] = {"true_gain": (lit / src).round(3).tolist(),
                       **{f"{mode}_gain": np.round(g[s.name], 3).tolist() for mode, g in used.items()},
                       "road_to_road": (road(new.name) / road(s.name)).round(3).tolist()}
    return out


def shadow_model_scores(out: dict[str, Path], truth: SourceTruth) -> dict:
    """Per camera, the shadow model ``ssdg extract-bg`` found with its traffic map (no labels of the
    new camera; the labelled cameras' labels as boxes) against the scene's sun (``sun_shadow``)."""
    scenes = {s.name: s for s in truth.scenes}
    scores = {}
    for key in ("bg-new", "bg-lab"):
        for path in sorted((out[key] / "_traffic").glob("*.npz")):
            tmap = load_traffic_map(path)
            direction, length, factor = sun_shadow(scenes[tmap.camera_id].look)
            got = tmap.shadow_model
            scores[tmap.camera_id] = {"true": {"direction_deg": round(float(np.degrees(direction)), 2),
                                               "length_per_m": round(length, 3), "factor": round(factor, 4)},
                                      "found": got is not None}
            if got is not None:
                turn = abs((got.direction - direction + np.pi) % (2 * np.pi) - np.pi)
                scores[tmap.camera_id].update(
                    direction_deg=round(float(np.degrees(got.direction)), 2), direction_error_deg=round(
                        float(np.degrees(turn)), 2), length_per_m=round(got.length_per_m, 3),
                    length_ratio=round(got.length_per_m / length, 3), factor=[round(v, 4) for v in got.factor],
                    factor_ratio=round(float(np.mean(got.factor)) / factor, 4), score=round(got.score, 4),
                    baseline=round(got.baseline, 4))
    return scores


def shadow_area_scores(composed: Path, truth: SourceTruth) -> dict:
    """Shadow pixels (ground darkened, not covered by road users) per road-user pixel in the composed
    images and in the new camera's own frames (the renderer's shadows), and per pasted object the
    IoU of the shadow compose drew with the one the scene's true sun casts from the same box."""
    new = truth.scenes[-1]
    direction, length, factor = sun_shadow(new.look)
    true_model = ShadowModel(direction, length, (factor,) * 3)
    shadow = objects = 0
    ious = []
    for row in ShardSet(composed):
        inst = decode_instance_mask(row.instance_mask)
        shadow += row.provenance["shadow_pixels"]
        objects += int((inst > 0).sum())
        model = ShadowModel.from_array(row.provenance["shadow_model"] or [])
        for box in row.objects.boxes if model is not None else ():
            mine, true = (shadow_mask(row.camera, box[None], m) for m in (model, true_model))
            if true.any():
                ious.append((mine & true).sum() / (mine | true).sum())
    real_shadow = real_objects = 0
    for sid in sorted(sid for sid, o in truth.objects.items() if o["scene"] == new.name):
        frame = truth.renderers[new.name].render(truth.objects[sid]["t"])
        real_shadow += int((frame.shadow & (frame.instance == 0)).sum())
        real_objects += int((frame.instance > 0).sum())
    return {"composed_shadow_per_object_pixel": shadow / max(objects, 1),
            "real_shadow_per_object_pixel": real_shadow / max(real_objects, 1),
            "shadow_iou_with_true_sun": {"objects": len(ious), "median": float(np.median(ious)) if ious else None,
                                         "mean": float(np.mean(ious)) if ious else None}}


def ghost_scores(out: dict[str, Path], world: Path) -> dict:
    """Ghost share and PSNR of each background against the rendered empty scene."""
    scores = {}
    for key in ("bg-new", "bg-lab"):
        for row in ShardSet(out[key]):
            truth = load_rgb(truth_background_path(world, row.camera_id))
            image = decode_rgb(row.image)
            scores[row.camera_id] = {"ghost": background_ghost_share(image, truth), "psnr_db": psnr(image, truth),
                                     "teacher": key == "bg-lab"}
    return scores


def background_sweep(root: Path, paths: dict[str, Path], world: Path, new_camera: str) -> dict:
    """The new camera's background without a teacher per ``--busy-share`` (1.0: the masked median
    rounds alone) and per ``--foreground-iterations`` (at the default busy share):
    ``{"busy_share": {share: scores}, "foreground_iterations": {n: scores}}``."""
    truth = load_rgb(truth_background_path(world, new_camera))

    def scores(*flags) -> dict:
        bg = root / ("bg" + "".join(f"-{f}" for f in flags))
        ssdg_run("extract-bg", paths["unlabeled"], bg, *flags)
        image = decode_rgb(next(iter(ShardSet(bg))).image)
        return {"ghost": background_ghost_share(image, truth), "psnr_db": psnr(image, truth)}

    out = {"busy_share": {str(share): scores("--busy-share", share) for share in (0.15, 0.2, 0.25, 0.3, 1.0)},
           "foreground_iterations": {str(n): scores("--foreground-iterations", n) for n in (1, 2, 3, 4)}}
    for name, sweep in out.items():
        print(f"  no teacher, per --{name.replace('_', '-')}: " + ", ".join(
            f"{k}: {100 * v['ghost']:.3f} % / {v['psnr_db']:.2f} dB" for k, v in sweep.items()))
    return out


def write_look_pictures(images_dir: Path, runs: dict, world: Path, new_camera: str):
    """Backgrounds (paper | new | truth, upper half) and a crop of composed images (paper | new)."""
    truth = load_rgb(truth_background_path(world, new_camera))
    tiles = [decode_rgb(next(iter(ShardSet(runs[name]["bg-new"]))).image) for name in ("paper", "new")] + [truth]
    h = truth.shape[0]
    sheet = np.concatenate([np.pad(t[: h // 2], ((0, 4), (0, 0), (0, 0)), constant_values=255) for t in tiles], axis=0)
    cv2.imwrite(str(images_dir / "ssdg_background_no_teacher.png"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    composed = [decode_rgb(next(iter(ShardSet(runs[name]["composed"]))).image) for name in ("paper", "new")]
    sheet = np.concatenate([np.pad(c, ((0, 4), (0, 0), (0, 0)), constant_values=255) for c in composed], axis=0)
    cv2.imwrite(str(images_dir / "ssdg_composed_look.png"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    print(f"  wrote {images_dir}/ssdg_background_no_teacher.png (no teacher: plain median | foreground-masked | "
          f"truth) and ssdg_composed_look.png (composed image 0: paper | new)")


def look_report(width: int, height: int, images_dir: Path | None, results: Path | None) -> dict:
    """The issue's check, paper settings against the new defaults, scored against the world's truth."""
    with tempfile.TemporaryDirectory(prefix="ssdg-look-") as tmp:
        root = Path(tmp)
        world, config, paths = look_world(root, width, height)
        runs = {name: look_steps(root, paths, name) for name in LOOK_SETTINGS}
        truth = SourceTruth(world, config, paths["labeled"])
        new_camera = truth.scenes[-1].name
        report = {"world": f"ssdg synth W --scenes 3 --frames 36 --size {width}x{height} --seed 0 --frame-interval 10",
                  "settings": {k: v for k, v in LOOK_SETTINGS.items()}}
        print(f"[look] {report['world']}; paper = extract-bg --foreground-iterations 0, compose --allow-incomplete "
              f"--light none; new = the defaults with --shadow cast")
        for name, out in runs.items():
            summary = out["summary"]
            report[name] = {"background": ghost_scores(out, world), "whole": whole_scores(out["composed"], truth),
                            "light": light_scores(out["composed"], truth),
                            "shadow": shadow_area_scores(out["composed"], truth),
                            "skipped_cut": summary.get("skipped_cut", 0), "skipped_hole": summary.get("skipped_hole", 0)}
        match = root / "new-composed-match"  # the defaults' draws, every object of a source camera as the reference
        ssdg_run("compose", runs["new"]["rectified"], runs["new"]["bg-new"], match, "--t-iou", "0.25", "--light", "match")
        report["new_light_match"] = {"light": light_scores(match, truth)}
        report["gain"] = gain_scores(truth, {"placed": runs["new"]["composed"], "match": match}, runs["new"]["bg-new"],
                                     world)
        report["new"]["light"]["luminance_ratio_with_true_gain"] = luminance_ratio_with_gains(
            report["new"]["light"]["per_source"], {cam: v["true_gain"] for cam, v in report["gain"].items()
                                                   if cam != "new_camera"})
        report["shadow_models"] = shadow_model_scores(runs["new"], truth)
        report["background_sweep"] = background_sweep(root, paths, world, new_camera)
        for name in LOOK_SETTINGS:
            r = report[name]
            bg = r["background"]
            print(f"  {name:5s}: new camera without teacher: ghost {100 * bg[new_camera]['ghost']:.3f} %, "
                  f"PSNR {bg[new_camera]['psnr_db']:.2f} dB; labelled cameras (labels as teacher): " + ", ".join(
                      f"{cam} {100 * v['ghost']:.3f} % / {v['psnr_db']:.2f} dB" for cam, v in bg.items() if v["teacher"]))
            w = r["whole"]
            print(f"         {w['pasted']} pasted: {100 * w['hole_20pct_or_cut']:.1f} % with a hole (>= 20 % hidden by "
                  f"what is not pasted with it) or a cut edge (hole {100 * w['hole_20pct']:.1f} %, cut "
                  f"{100 * w['cut']:.1f} %); with holes from 5 % hidden: {100 * w['hole_5pct_or_cut']:.1f} % (hole "
                  f"{100 * w['hole_5pct']:.1f} %); compose left out {r['skipped_cut']} cut and "
                  f"{r['skipped_hole']} occluded")
            li = r["light"]
            print(f"         light: pasted RGB {tuple(li['pasted_rgb'])} vs true render under the new light "
                  f"{tuple(li['true_rgb'])}: luminance ratio {li['luminance_ratio']:.3f}, RGB ratio "
                  f"{tuple(li['rgb_ratio'])}")
            sh = r["shadow"]
            iou = sh["shadow_iou_with_true_sun"]
            print(f"         shadows: {sh['composed_shadow_per_object_pixel']:.2f} shadow pixels per pasted road-user "
                  f"pixel (the new camera's own frames: {sh['real_shadow_per_object_pixel']:.2f})" + (
                      f"; IoU with the true sun's shadow of the same box: median {iou['median']:.2f} over "
                      f"{iou['objects']} objects" if iou["objects"] else ""))
        for cam, v in report["shadow_models"].items():
            t = v["true"]
            print(f"  shadow model of {cam}: " + (
                f"direction {v['direction_deg']:.0f} deg (true {t['direction_deg']:.0f}, off by "
                f"{v['direction_error_deg']:.1f}), {v['length_per_m']:.2f} m per m of height (true "
                f"{t['length_per_m']:.2f}, x{v['length_ratio']:.2f}), factor {np.mean(v['factor']):.3f} (true "
                f"{t['factor']:.3f})" if v["found"] else f"none found (true factor {t['factor']:.3f})"))
        g = report["gain"]
        print(f"  new camera's road users: estimated from its foreground {tuple(g['new_camera']['foreground_rgb_estimated'])}"
              f", true {tuple(g['new_camera']['road_user_rgb_true'])}")
        for cam, v in g.items():
            if cam != "new_camera":
                print(f"  gain {cam} -> {new_camera}: true {tuple(v['true_gain'])}, --light placed "
                      f"{tuple(v['placed_gain'])}, --light match {tuple(v['match_gain'])}, road to road "
                      f"{tuple(v['road_to_road'])}")
                pasted = report["new"]["light"]["per_source"].get(cam)
                if pasted:
                    print(f"    its pasted objects: pasting realised {tuple(pasted['pasted_over_source'])}, their own "
                          f"true gain {tuple(pasted['true_over_source'])}")
        ml = report["new_light_match"]["light"]
        print(f"  the same draws with --light match: pasted RGB {tuple(ml['pasted_rgb'])}, luminance ratio "
              f"{ml['luminance_ratio']:.3f}, RGB ratio {tuple(ml['rgb_ratio'])}")
        print(f"  with each source camera's true gain the pasted objects would reach a luminance ratio of "
              f"{report['new']['light']['luminance_ratio_with_true_gain']:.3f}")
        if images_dir is not None:
            write_look_pictures(images_dir, runs, world, new_camera)
    if results is not None:
        results.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
        print(f"  wrote {results}")
    return report


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--images", type=Path, default=None, help="write the pictures of docs/ssdg.md here")
    parser.add_argument("--parts", default="steps,look,placement",
                        help="steps (figures 1-4), look (5-7), placement (8), or several, comma-separated")
    parser.add_argument("--results", type=Path, default=None, help="write the look figures (JSON) here")
    parser.add_argument("--placement-results", type=Path, default=None, help="write the placement figures here (JSON)")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    parts = set(args.parts.split(","))
    if "look" in parts:
        look_report(width, height, args.images, args.results)
    if "placement" in parts:
        with tempfile.TemporaryDirectory(prefix="ssdg-placement-") as tmp:
            results = placement_report(Path(tmp), args.images)
        if args.placement_results is not None:
            args.placement_results.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
            print(f"  wrote {args.placement_results}")
    if "steps" not in parts:
        return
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
