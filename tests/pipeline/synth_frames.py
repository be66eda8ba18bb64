"""Shard rows made straight from ``sgv3d_data.synth`` renders, with the render's truth kept aside."""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.imageio import encode_rgb
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.synth import RenderedFrame, View


def frame_sample(frame: RenderedFrame, sample_id: str, camera_id: str, kind: str = "labeled") -> Sample:
    """A shard row of a rendered frame: its image, calibration and visible road users as labels."""
    objs = frame.objects
    n = len(objs)
    objects = Objects(
        category=[o.category for o in objs], source_category=[o.category for o in objs],
        boxes=np.array([o.box for o in objs]).reshape(-1, 7), score=np.ones(n),
        box2d=np.array([o.box2d for o in objs]).reshape(-1, 4), truncated=[o.truncation for o in objs],
        occluded=[o.occlusion for o in objs],
    )
    cam = frame.camera
    return Sample(sample_id=sample_id, camera_id=camera_id, kind=kind, image=encode_rgb(frame.image),
                  image_format="png", width=cam.width, height=cam.height, K=cam.K,
                  cam_from_ground=cam.cam_from_ground, objects=objects, split="train")


def background_sample(image: np.ndarray, frame: RenderedFrame, camera_id: str) -> Sample:
    """A ``kind=background`` row of ``image`` with ``frame``'s calibration."""
    cam = frame.camera
    return Sample(sample_id=f"background@{camera_id}", camera_id=camera_id, kind="background",
                  image=encode_rgb(image), image_format="png", width=cam.width, height=cam.height, K=cam.K,
                  cam_from_ground=cam.cam_from_ground)


def turned_view(view: View, K, pitch_deg: float, roll_deg: float, width: int, height: int) -> View:
    """``view`` turned in place about its ground frame's y axis (pitch) and then its optical axis (roll).

    Unlike pitching about the camera's own x axis (``View.rotated``), this keeps the
    ground frame's x axis (the optical axis projected on the ground) when the camera is
    rolled, so both views share one ground frame, as rectification assumes.
    """
    cam = view.camera
    y_ground_in_cam = cam.cam_from_ground[:3, 1]
    pitch, _ = cv2.Rodrigues(np.deg2rad(pitch_deg) * y_ground_in_cam)  # (3, 3) in the camera frame
    roll, _ = cv2.Rodrigues(np.deg2rad(roll_deg) * np.array([0.0, 0.0, 1.0]))
    cam2_from_cam = np.eye(4)
    cam2_from_cam[:3, :3] = roll @ pitch.T
    return View(np.asarray(K, dtype=np.float64), cam2_from_cam @ view.cam_from_world, width, height)


def moved_view(view: View, offset_world) -> View:
    """``view`` with its camera centre moved by ``offset_world`` (3,) metres in W, turned the same way.

    Moving straight up changes the camera height and keeps the ground foot and ground axes
    (what rectification assumes); moving sideways gives a camera whose ground frame is the
    original one shifted by the offset.
    """
    world_from_moved = np.eye(4)
    world_from_moved[:3, 3] = np.asarray(offset_world, dtype=np.float64)
    return View(view.K, view.cam_from_world @ np.linalg.inv(world_from_moved), view.width, view.height)
