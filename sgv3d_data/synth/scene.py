"""A synthetic roadside scene: a fixed camera, its road layout, look, scenery and traffic.

The scene's world frame W is the ground frame G of its main camera (``docs/conventions.md``):
+z up, camera foot at the origin, +x the optical axis projected on the ground. A
:class:`View` is any pinhole camera looking at the scene; its own ground frame differs
from W only by a rotation about +z (views share the ground plane), and labels are given
in each view's own ground frame.

Camera pitch and roll follow the ``denorm`` convention of ``docs/datasets.md``: with the upward ground normal
``n = (a, b, c)`` in the camera frame, pitch (down) = ``asin(-c)`` and roll = ``atan2(-a, -b)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import cam_from_ground_from_plane, plane_in_cam_from_cam_from_ground
from sgv3d_data.synth.layout import Layout, draw_layout
from sgv3d_data.synth.look import Look, draw_look
from sgv3d_data.synth.meshes import Mesh
from sgv3d_data.synth.scenery import build_scenery
from sgv3d_data.synth.traffic import Traffic, TrafficConfig

#: Camera ranges per domain: (height m, pitch deg); roll is within +-2 deg for both.
CAMERA_RANGES = {"source": ((4.5, 6.5), (8.0, 14.0)), "target": ((6.5, 8.0), (14.0, 20.0))}
#: Ratio fy / fx of the two pixel shapes seen in DAIR-V2X-I / Rope3D (4096x2160 resized to 1920x1080) and square.
PIXEL_ASPECTS = (4096 / 1920 / (2160 / 1080), 1.0)


def ground_normal_in_cam(pitch_rad: float, roll_rad: float) -> np.ndarray:
    """Upward unit ground normal (3,) in the camera frame of a camera pitched down and rolled.

    >>> np.round(ground_normal_in_cam(np.deg2rad(12.0), 0.0), 4).tolist()
    [-0.0, -0.9781, -0.2079]
    """
    cp = np.cos(pitch_rad)
    return np.array([-np.sin(roll_rad) * cp, -np.cos(roll_rad) * cp, -np.sin(pitch_rad)])


@dataclass(frozen=True)
class View:
    """A pinhole camera looking at a scene.

    Attributes:
        K: (3, 3) intrinsics (pixels). cam_from_world: (4, 4) rigid transform W -> camera frame.
        width, height: image size (pixels).
    """

    K: np.ndarray
    cam_from_world: np.ndarray
    width: int
    height: int

    @property
    def camera(self) -> Camera:
        """The view as a :class:`Camera` with its own ground frame G_v."""
        plane = plane_in_cam_from_cam_from_ground(self.cam_from_world)
        return Camera(self.K, cam_from_ground_from_plane(plane), self.width, self.height)

    @property
    def ground_from_world(self) -> np.ndarray:
        """(4, 4) G_v <- W: a rotation about +z (both frames share the ground and the camera foot)."""
        return np.linalg.inv(self.camera.cam_from_ground) @ self.cam_from_world

    def rotated(self, K, yaw_deg: float = 0.0, pitch_deg: float = 0.0, roll_deg: float = 0.0,
                width: int | None = None, height: int | None = None) -> "View":
        """The same camera centre turned in place, with intrinsics ``K`` (and optionally another size).

        ``cam2_from_cam = Rz(roll) Rx(pitch) Ry(yaw)`` acts in the camera frame (x right,
        y down, z forward): positive ``yaw_deg`` turns the view to the right, positive
        ``pitch_deg`` tilts it down, ``roll_deg`` rotates it about the optical axis.
        """
        y, p, r = np.deg2rad([yaw_deg, pitch_deg, roll_deg])
        ry = np.array([[np.cos(y), 0, -np.sin(y)], [0, 1, 0], [np.sin(y), 0, np.cos(y)]])
        rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
        rz = np.array([[np.cos(r), np.sin(r), 0], [-np.sin(r), np.cos(r), 0], [0, 0, 1]])
        cam2_from_cam = np.eye(4)
        cam2_from_cam[:3, :3] = rz @ rx @ ry
        return View(np.asarray(K, dtype=np.float64), cam2_from_cam @ self.cam_from_world,
                    width or self.width, height or self.height)


@dataclass(frozen=True)
class Scene:
    """One synthetic scene (one fixed camera).

    Attributes:
        name: ``scene<i>``. index: i. domain: ``source`` or ``target`` (see ``look.py``).
        view: the main camera (its ground frame is W).
        height_m, pitch_deg, roll_deg: the main camera's pose above the ground.
        layout, look, scenery: roads, appearance and static meshes (in W).
        traffic: the simulated road users. frames: number of frames.
        texture_seed: seed of the ground texture.
    """

    name: str
    index: int
    domain: str
    view: View
    height_m: float
    pitch_deg: float
    roll_deg: float
    layout: Layout
    look: Look
    scenery: Mesh
    traffic: Traffic
    frames: int
    texture_seed: int


def draw_camera(rng: np.random.Generator, domain: str, width: int, height: int):
    """``(K (3, 3), height_m, pitch_deg, roll_deg)`` of a random roadside camera of ``domain``."""
    (h0, h1), (p0, p1) = CAMERA_RANGES[domain]
    cam_h, pitch, roll = rng.uniform(h0, h1), rng.uniform(p0, p1), rng.uniform(-2.0, 2.0)
    fx = rng.uniform(0.9, 1.3) * width
    fy = fx * PIXEL_ASPECTS[int(rng.integers(2))]
    cx = width / 2 + rng.uniform(-0.01, 0.01) * width
    cy = height / 2 + rng.uniform(-0.01, 0.01) * height
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    return K, float(cam_h), float(pitch), float(roll)


def _central_view(view: View):
    """``in_view(xy (N, 2), strict) -> (N,) bool``: ground points seen in the central part
    of ``view``'s image (``strict``) or anywhere in it."""
    camera = view.camera

    def in_view(xy, strict: bool = True):
        uv, depth = camera.project_ground(np.column_stack([xy, np.zeros(len(xy))]))
        u, v = uv[:, 0] / view.width, uv[:, 1] / view.height
        if strict:
            return (depth > 1.0) & (u > 0.2) & (u < 0.8) & (v > 0.35) & (v < 0.9)
        return (depth > 1.0) & (u > 0.05) & (u < 0.95) & (v > 0.05) & (v < 0.95)

    return in_view


def source_mount_height(seed: int, source_index: int, width: int, height: int) -> float:
    """Camera height (m) of source scene ``source_index`` of the world drawn from ``seed``."""
    return draw_camera(np.random.default_rng([seed, source_index]), "source", width, height)[1]


def make_scene(index: int, *, domain: str, seed: int, width: int, height: int, frames: int,
               traffic: TrafficConfig = TrafficConfig(), mount_height_m: float | None = None) -> Scene:
    """Scene ``index`` of a world drawn from ``seed`` (independent of the other scenes).

    ``mount_height_m`` puts the camera on a pole of that height (+-0.2 m) instead of the
    domain's height range: held-out cameras share the source cameras' standard poles, so
    SSDG can rectify sources into them (``ssdg rectify --max-height-diff``), while their
    pitch, roll, focal length, look and light still differ.
    """
    rng = np.random.default_rng([seed, index])
    K, cam_h, pitch, roll = draw_camera(rng, domain, width, height)
    if mount_height_m is not None:
        cam_h = float(mount_height_m + rng.uniform(-0.2, 0.2))
    plane = np.concatenate([ground_normal_in_cam(np.deg2rad(pitch), np.deg2rad(roll)), [cam_h]])
    view = View(K, cam_from_ground_from_plane(plane), width, height)
    kind = "intersection" if rng.random() < 0.5 else "straight"
    layout = draw_layout(rng, kind, look_distance=cam_h / np.tan(np.deg2rad(pitch)))
    look = draw_look(rng, domain)
    scenery = build_scenery(layout, look, rng)
    sim = Traffic(layout, frames, traffic, seed=int(rng.integers(2**31)), in_view=_central_view(view))
    return Scene(f"scene{index}", index, domain, view, cam_h, pitch, roll, layout, look, scenery, sim, frames,
                 texture_seed=int(rng.integers(2**31)))
