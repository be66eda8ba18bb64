"""Writing a synthetic world as the KITTI-with-denorm layout plus its exact truth.

Layout (``docs/synthetic_world.md``; ``docs/datasets.md`` for the file formats)::

    OUT/training/image_2/<id>.png|jpg     rendered frames
    OUT/training/calib/<id>.txt           P2: fx 0 cx 0 0 fy cy 0 0 0 1 0
    OUT/training/denorm/<id>.txt          a b c d (ground plane in the camera frame)
    OUT/training/label_2/<id>.txt         Rope3D label lines of the visible road users
    OUT/ImageSets/{train,unlabeled,val}.txt
    OUT/camera_ids.json                   {frame id: scene name}
    OUT/truth/instance_mask/<id>.png      16-bit, k = line k of the frame's label file
    OUT/truth/background/<scene>.png      the empty scene (no road users, no noise)
    OUT/truth/scenes.json                 cameras and looks of the scenes, scene of each frame
    OUT/truth/objects.json                every road user of every frame (ground-frame boxes, track ids)

Label files exist for every frame (held-out frames too, as truth); which frames are
labelled for training is what ``ImageSets/`` says. The folder is built under a
temporary sibling and renamed into place when complete.
"""
from __future__ import annotations

import json
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from sgv3d_data.export_kitti import denorm_text
from sgv3d_data.geometry.kitti_label import format_kitti_line, kitti_from_ground_boxes
from sgv3d_data.imageio import encode_instance_mask, encode_rgb
from sgv3d_data.interrupt import ignore_sigint, sigint_deferred, stop_pool
from sgv3d_data.outdir import staged_output_dir
from sgv3d_data.progress import Progress
from sgv3d_data.synth.config import SynthConfig
from sgv3d_data.synth.render import RenderedFrame, SceneRenderer
from sgv3d_data.synth.scene import Scene, make_scene, source_mount_height

SPLITS = ("train", "unlabeled", "val")
IMAGE_SUFFIX = {"png": ".png", "jpeg": ".jpg"}


def calib_line(K) -> str:
    """Rope3D's single calib line ``P2: fx 0 cx 0 0 fy cy 0 0 0 1 0``.

    >>> calib_line(np.array([[1000.0, 0, 480], [0, 1066.5, 270], [0, 0, 1]]))
    'P2: 1000.000000 0.000000 480.000000 0 0.000000 1066.500000 270.000000 0 0.000000 0.000000 1.000000 0'
    """
    K = np.asarray(K, dtype=np.float64).reshape(3, 3)
    rows = [" ".join(f"{v:.6f}" for v in row) + " 0" for row in K]
    return "P2: " + " ".join(rows)


def label_text(frame: RenderedFrame) -> str:
    """The frame's label file: one line per visible road user, in ``frame.objects`` order."""
    if not frame.objects:
        return ""
    boxes = np.stack([o.box for o in frame.objects])
    kitti = kitti_from_ground_boxes(boxes, frame.camera.cam_from_ground)
    lines = [format_kitti_line(o.category, o.truncation, o.occlusion, o.box2d, k)
             for o, k in zip(frame.objects, kitti)]
    return "\n".join(lines) + "\n"


def scene_record(scene: Scene, config: SynthConfig, frame_ids: list[str]) -> dict:
    """The ``truth/scenes.json`` entry of a scene: camera height (m), pitch and roll (deg), ..."""
    K, T = scene.view.K, scene.view.camera.cam_from_ground
    look = scene.look
    return {
        "domain": scene.domain,
        "split": "train" if scene.domain == "source" else "heldout",
        "K": K.tolist(),
        "cam_from_ground": T.tolist(),
        "image_size": [config.width, config.height],
        "height": scene.height_m,
        "pitch": scene.pitch_deg,
        "roll": scene.roll_deg,
        "fx_over_width": K[0, 0] / config.width,
        "fy_over_fx": K[1, 1] / K[0, 0],
        "layout": scene.layout.kind,
        "roads": [{"origin": r.origin.tolist(), "heading": r.heading, "lanes_each_way": r.lanes_each_way,
                   "lane_width": r.lane_width, "sidewalk_width": r.sidewalk_width} for r in scene.layout.roads],
        "sun_azimuth_deg": float(np.rad2deg(look.sun_azimuth)),
        "sun_elevation_deg": float(np.rad2deg(look.sun_elevation)),
        "sun": look.sun,
        "ambient": look.ambient,
        "parked_track_id": scene.traffic.parked,
        "frame_interval_s": config.traffic.frame_interval_s,
        "simulation_step_s": config.traffic.step_s,
        "frames": frame_ids,
    }


def _write_png(path: Path, image: np.ndarray) -> None:
    path.write_bytes(encode_rgb(image, "png"))


def generate(out, config: SynthConfig, *, overwrite: bool = False, progress: bool = False, workers: int = 1) -> dict:
    """Render ``config``'s world into ``out``; returns a summary dict.

    ``workers`` > 1 renders scenes in parallel processes (the output is the same bytes).
    Raises OutputExistsError when ``out`` exists and ``overwrite`` is False (before any work).
    """
    out = Path(out)
    total = config.scenes * config.frames
    with (staged_output_dir(out, overwrite=overwrite, command="ssdg synth") as tmp,
          Progress(total, "synth", enabled=progress) as bar):
        for d in _dirs(tmp).values():
            d.mkdir(parents=True)
        if workers > 1 and config.scenes > 1:
            pool = ProcessPoolExecutor(max_workers=min(workers, config.scenes), initializer=ignore_sigint)
            try:
                with sigint_deferred():  # submitting forks the workers
                    futures = [pool.submit(_render_scene, tmp, config, i) for i in range(config.scenes)]
                for future in as_completed(futures):
                    bar.update(config.frames)
                results = [f.result() for f in futures]
            except BaseException:  # Ctrl-C included: stop the workers before the folder is removed
                stop_pool(pool)
                raise
            pool.shutdown()
        else:
            results = [_render_scene(tmp, config, i, on_frame=bar.update) for i in range(config.scenes)]
        splits = {name: [] for name in SPLITS}
        camera_ids, objects, categories = {}, {}, Counter()
        for i, result in enumerate(results):
            for t, fid in enumerate(result["record"]["frames"]):
                splits[config.split(i, t)].append(fid)
                camera_ids[fid] = result["name"]
            objects.update(result["objects"])
            categories.update(result["categories"])
        (tmp / "ImageSets").mkdir()
        for name, ids in splits.items():
            (tmp / "ImageSets" / f"{name}.txt").write_text("".join(f"{fid}\n" for fid in ids))
        (tmp / "camera_ids.json").write_text(json.dumps(camera_ids, indent=1, sort_keys=True))
        scenes = {r["name"]: r["record"] for r in results}
        (tmp / "truth" / "scenes.json").write_text(json.dumps({"frames": camera_ids, "scenes": scenes}, indent=1,
                                                               sort_keys=True))
        (tmp / "truth" / "objects.json").write_text(json.dumps(objects, sort_keys=True))
    n_objects = sum(categories.values())
    return {
        "command": "ssdg synth",
        "out": str(out),
        "items": total,
        "rows": total,
        "rejected": 0,
        "scenes": config.scenes,
        "heldout_scenes": config.heldout_scenes,
        "objects": n_objects,
        "objects_per_category": dict(sorted(categories.items())),
        "splits": {name: len(ids) for name, ids in splits.items()},
        "extra": f"{config.scenes} scenes ({config.heldout_scenes} held out), {n_objects} labelled objects",
    }


def _dirs(root: Path) -> dict[str, Path]:
    dirs = {name: root / "training" / name for name in ("image_2", "calib", "denorm", "label_2")}
    dirs.update(mask=root / "truth" / "instance_mask", background=root / "truth" / "background")
    return dirs


def world_scene(config: SynthConfig, i: int) -> Scene:
    """Scene ``i`` of the world ``config`` (held-out cameras on a source camera's pole height)."""
    domain = config.domain(i)
    sources = config.scenes - config.heldout_scenes
    mount = (source_mount_height(config.seed, (i - sources) % sources, config.width, config.height)
             if domain == "target" and sources > 0 else None)
    return make_scene(i, domain=domain, seed=config.seed, width=config.width, height=config.height,
                      frames=config.frames, traffic=config.traffic, mount_height_m=mount)


def _render_scene(root: Path, config: SynthConfig, i: int, on_frame=None) -> dict:
    """Render and write scene ``i``'s frames and background under ``root``; returns its records."""
    dirs = _dirs(root)
    scene = world_scene(config, i)
    renderer = SceneRenderer(scene)
    _write_png(dirs["background"] / f"{scene.name}.png", renderer.background.image(scene.look))
    ids, objects, categories = [], {}, Counter()
    for t in range(config.frames):
        fid = config.frame_id(i, t)
        frame = renderer.render(t)
        _write_frame(dirs, fid, frame, config.image_format)
        ids.append(fid)
        objects[fid] = _objects_record(frame, scene.name, t)
        categories.update(o.category for o in frame.objects)
        if on_frame is not None:
            on_frame()
    return {"name": scene.name, "record": scene_record(scene, config, ids), "objects": objects,
            "categories": categories}


def _write_frame(dirs: dict, fid: str, frame: RenderedFrame, image_format: str) -> None:
    (dirs["image_2"] / f"{fid}{IMAGE_SUFFIX[image_format]}").write_bytes(encode_rgb(frame.image, image_format))
    (dirs["calib"] / f"{fid}.txt").write_text(calib_line(frame.camera.K))
    (dirs["denorm"] / f"{fid}.txt").write_text(denorm_text(frame.camera.cam_from_ground).strip())
    (dirs["label_2"] / f"{fid}.txt").write_text(label_text(frame))
    (dirs["mask"] / f"{fid}.png").write_bytes(encode_instance_mask(frame.instance))


def _objects_record(frame: RenderedFrame, scene_name: str, t: int) -> dict:
    """``truth/objects.json`` entry: every road user, with its label line (1-based) if labelled."""
    line_of = {o.track_id: k for k, o in enumerate(frame.objects, start=1)}
    by_track = {o.track_id: o for o in frame.objects}
    actors = []
    for track_id, category, box in frame.actors:
        entry = {"track_id": track_id, "category": category, "box": [round(float(v), 9) for v in box],
                 "label_line": line_of.get(track_id)}
        if track_id in by_track:
            o = by_track[track_id]
            entry.update(visible_pixels=o.visible_pixels, silhouette_pixels=o.silhouette_pixels)
        actors.append(entry)
    return {"scene": scene_name, "t": t, "objects": actors}
