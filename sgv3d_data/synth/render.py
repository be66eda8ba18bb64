"""Rendering a scene: the empty background once per view, then every frame's road users.

Per view, :class:`SceneRenderer` ray-casts the ground plane analytically (every pixel
below the horizon meets z = 0 in W) and rasterises the static scenery over it; the
result (colour, depth, and which pixels show the ground) is the scene's *background*.
Per frame it rasterises the road users' meshes against that depth buffer, darkens the
ground under their sun shadows, then blurs and adds sensor noise.

Shading is flat: ``albedo * tint * (ambient + sun * max(0, n . l))`` in linear light,
shown with a 1/1.8 gamma. Colour values are (H, W, 3) RGB.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import wrap_angle
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.synth.actors import actor_mesh, tight_box
from sgv3d_data.synth.labels import FrameObject, label_objects
from sgv3d_data.synth.layout import ground_albedo
from sgv3d_data.synth.look import Look
from sgv3d_data.synth.meshes import Mesh, pose
from sgv3d_data.synth.raster import Fragments, rasterize, resolve
from sgv3d_data.synth.scene import Scene, View

#: Triangles are clipped at this camera depth (m).
NEAR_M = 0.2
#: The ground is drawn up to this distance (m) from the camera foot; beyond it is sky.
GROUND_REACH_M = 1500.0
_GAMMA = 1.0 / 1.8


def to_display(linear: np.ndarray) -> np.ndarray:
    """Linear light in [0, 1] -> display values in [0, 255] (float)."""
    return 255.0 * np.clip(linear, 0.0, 1.0) ** _GAMMA


def shade(albedo: np.ndarray, normals: np.ndarray, look: Look) -> np.ndarray:
    """Linear RGB (N, 3) of faces with ``albedo`` (N, 3) and unit ``normals`` (N, 3) in W."""
    lambert = np.clip(normals @ look.sun_direction, 0.0, None)
    return albedo * look.tint * (look.ambient + look.sun * lambert)[:, None]


def shadow_factor(look: Look) -> float:
    """Display-value factor of ground in shadow (direct light reduced by ``look.shadow_strength``)."""
    direct = look.sun * max(look.sun_direction[2], 0.0)
    return float(((look.ambient + direct * (1 - look.shadow_strength)) / (look.ambient + direct)) ** _GAMMA)


def sun_shadow(look: Look) -> tuple[float, float, float]:
    """Where the look's shadows fall, as ``(direction, length_per_m, factor)``: the direction
    on the ground (rad in W, from +x toward +y, away from the sun), the shadow length per
    metre of height (cot of the sun's elevation) and :func:`shadow_factor` (the truth that
    :class:`~sgv3d_data.pipeline.shadows.ShadowModel` estimates; W is the main view's ground frame).

    >>> from dataclasses import replace
    >>> from sgv3d_data.synth.look import draw_look
    >>> d, k, _ = sun_shadow(replace(draw_look(np.random.default_rng(0), "source"), sun_azimuth=0.0,
    ...                              sun_elevation=np.pi / 4))
    >>> round(float(np.degrees(d)), 6), round(k, 6)
    (180.0, 1.0)
    """
    return (float((look.sun_azimuth + np.pi) % (2 * np.pi)), float(1.0 / np.tan(look.sun_elevation)),
            shadow_factor(look))


def add_haze(display: np.ndarray, depth: np.ndarray, look: Look) -> np.ndarray:
    """Blend display colours (N, 3) at camera depths (N,) toward the horizon colour."""
    keep = np.exp(-depth / look.haze_m)[:, None]
    return display * keep + to_display(look.sky_horizon) * (1.0 - keep)


def face_normals(triangles: np.ndarray) -> np.ndarray:
    """Unit outward normals (T, 3) of counter-clockwise triangles (T, 3, 3)."""
    n = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def clip_near(tri_cam: np.ndarray, near: float = NEAR_M) -> tuple[np.ndarray, np.ndarray]:
    """Clip camera-frame triangles (T, 3, 3) at depth ``near``, keeping their winding.

    Returns ``(triangles (T', 3, 3), source (T',))``: a triangle with one vertex behind the
    plane becomes two, with two behind it becomes one smaller one, with three it is dropped.
    """
    behind = tri_cam[..., 2] < near  # (T, 3)
    count = behind.sum(axis=1)
    keep = [tri_cam[count == 0]]
    source = [np.flatnonzero(count == 0)]
    for n_behind in (1, 2):
        idx = np.flatnonzero(count == n_behind)
        if len(idx) == 0:
            continue
        flag = behind[idx] if n_behind == 1 else ~behind[idx]
        first = np.argmax(flag, axis=1)  # the lone vertex (behind for 1, in front for 2)
        order = (first[:, None] + np.arange(3)) % 3
        t = np.take_along_axis(tri_cam[idx], order[..., None], axis=1)  # lone vertex first
        a, b, c = t[:, 0], t[:, 1], t[:, 2]
        ab = a + ((near - a[:, 2]) / (b[:, 2] - a[:, 2]))[:, None] * (b - a)
        ac = a + ((near - a[:, 2]) / (c[:, 2] - a[:, 2]))[:, None] * (c - a)
        if n_behind == 1:
            keep += [np.stack([ab, b, c], axis=1), np.stack([ab, c, ac], axis=1)]
            source += [idx, idx]
        else:
            keep.append(np.stack([a, ab, ac], axis=1))
            source.append(idx)
    return np.concatenate(keep), np.concatenate(source)


def project_triangles(view: View, tri_world: np.ndarray):
    """Front-facing, near-clipped triangles of ``tri_world`` (T, 3, 3) in ``view``.

    Returns ``(uv (T', 3, 2), depth (T', 3), source (T',))`` with ``source`` indexing ``tri_world``.
    """
    R, t = view.cam_from_world[:3, :3], view.cam_from_world[:3, 3]
    tri_cam = tri_world @ R.T + t  # (T, 3, 3)
    normal_cam = face_normals(tri_cam)
    front = np.einsum("ti,ti->t", normal_cam, tri_cam.mean(axis=1)) < 0
    front_idx = np.flatnonzero(front)
    clipped, src = clip_near(tri_cam[front_idx])
    uvw = clipped @ view.K.T
    return uvw[..., :2] / uvw[..., 2:3], clipped[..., 2], front_idx[src]


@dataclass(frozen=True)
class Background:
    """A view's empty scene. display: (H, W, 3) float32 in [0, 255]; depth: (H, W) camera z (m),
    inf for sky; ground: (H, W) bool, pixels showing the ground plane."""

    display: np.ndarray
    depth: np.ndarray
    ground: np.ndarray

    def image(self, look: Look) -> np.ndarray:
        """The noise-free background as (H, W, 3) uint8 RGB (blurred like the frames)."""
        return np.round(_blur(self.display, look.blur_sigma)).astype(np.uint8)


@dataclass(frozen=True)
class RenderedFrame:
    """One rendered frame of one view.

    Attributes:
        image: (H, W, 3) uint8 RGB.
        instance: (H, W) uint16; 0 = no object, k = ``objects[k - 1]``.
        objects: the visible road users (at least one visible pixel), ordered by track id.
        actors: every road user of the frame as ``(track_id, category, box (7,))`` in the view's
            ground frame, visible or not.
        camera: the view as a Camera (its ``cam_from_ground`` is the one the labels use).
        shadow: (H, W) bool ground pixels in the road users' sun shadows (those that road users
            cover included).
    """

    image: np.ndarray
    instance: np.ndarray
    objects: list[FrameObject]
    actors: list[tuple[int, str, np.ndarray]]
    camera: Camera
    shadow: np.ndarray


def _blur(display: np.ndarray, sigma: float) -> np.ndarray:
    return cv2.GaussianBlur(display, (0, 0), sigmaX=sigma, borderType=cv2.BORDER_REFLECT)


class SceneRenderer:
    """Renders frames of one scene through one view, caching that view's background."""

    def __init__(self, scene: Scene, view: View | None = None):
        self.scene = scene
        self.view = view if view is not None else scene.view
        self.camera = self.view.camera
        self.world_from_ground = np.linalg.inv(self.view.ground_from_world)
        self.background = self._render_background()
        self._meshes: dict[tuple[int, float], Mesh] = {}
        # Gaussian sensor noise: each frame reads a window of this bank at a random offset
        n = self.view.width * self.view.height * 3
        self._noise = np.random.default_rng([scene.texture_seed, 1]).standard_normal(n + (1 << 20), dtype=np.float32)

    # -- background ---------------------------------------------------------------------------
    def _render_background(self) -> Background:
        scene, view, cam = self.scene, self.view, self.camera
        h, w = view.height, view.width
        vv, uu = np.mgrid[0:h, 0:w]
        uv = np.stack([uu, vv], axis=-1).reshape(-1, 2).astype(np.float64)
        points_g, hit = cam.ground_points_of_pixels(uv)
        hit &= np.linalg.norm(points_g[:, :2], axis=1) < GROUND_REACH_M
        points_w = points_g @ self.world_from_ground[:3, :3].T + self.world_from_ground[:3, 3]
        depth = np.full(h * w, np.inf)
        depth[hit] = cam.ground_to_cam(points_g[hit])[:, 2]
        look = scene.look
        linear = np.zeros((h * w, 3))
        albedo = ground_albedo(scene.layout, look, points_w[hit, :2], scene.texture_seed)
        linear[hit] = shade(albedo, np.tile([0.0, 0.0, 1.0], (int(hit.sum()), 1)), look)
        rays = cam.pixel_rays_ground(uv[~hit])
        elevation = np.clip(rays[:, 2], 0.0, 1.0) ** 0.5
        sky = (1 - elevation)[:, None] * look.sky_horizon + elevation[:, None] * look.sky_top
        linear[~hit] = sky
        display = to_display(linear)
        mesh = scene.scenery
        if len(mesh.faces):
            tri = mesh.triangles
            uvt, dep, src = project_triangles(view, tri)
            frags = resolve(rasterize(uvt, dep, w, h))
            nearer = frags.depth < depth[frags.pixel]
            pix, tri_idx = frags.pixel[nearer], src[frags.triangle[nearer]]
            colors = to_display(shade(mesh.colors, face_normals(tri), look))
            display[pix] = colors[tri_idx]
            depth[pix] = frags.depth[nearer]
            hit[pix] = False
            sunlit_faces = face_normals(tri) @ look.sun_direction > 0
            shadow = self._shadow_mask(list(tri[sunlit_faces]))
            display[hit & shadow.reshape(-1)] *= shadow_factor(look)
        solid = np.isfinite(depth)
        display[solid] = add_haze(display[solid], depth[solid], look)
        return Background(display.reshape(h, w, 3).astype(np.float32), depth.reshape(h, w), hit.reshape(h, w))

    # -- frames -------------------------------------------------------------------------------
    def _actor_mesh(self, state) -> Mesh:
        """The road user's local mesh, built once per (track, gait phase)."""
        key = (state.track_id, state.phase)
        if key not in self._meshes:
            self._meshes[key] = actor_mesh(state.spec, state.phase)
        return self._meshes[key]

    def render(self, t: int) -> RenderedFrame:
        """Frame ``t`` of the scene through this renderer's view."""
        scene, view, look = self.scene, self.view, self.scene.look
        h, w = view.height, view.width
        states = scene.traffic.states(t)
        present = {st.track_id for st in states}
        self._meshes = {key: m for key, m in self._meshes.items() if key[0] in present}  # bound the cache
        meshes, boxes = [], []
        ground_from_world = self.view.ground_from_world
        turn = np.arctan2(ground_from_world[1, 0], ground_from_world[0, 0])
        for st in states:
            local = self._actor_mesh(st)
            centre, size = tight_box(local)
            world_from_local = pose((st.x, st.y, 0.0), yaw=st.yaw)
            meshes.append(local.transformed(world_from_local))
            c_w = world_from_local[:3, :3] @ centre + world_from_local[:3, 3]
            c_g = ground_from_world[:3, :3] @ c_w + ground_from_world[:3, 3]
            boxes.append(np.array([*c_g, *size, float(wrap_angle(st.yaw + turn))]))
        boxes = np.array(boxes).reshape(-1, 7)
        display = self.background.display.copy()
        shadow = self._draw_shadows(display, meshes)
        instance = np.zeros(h * w, dtype=np.int64)
        n_obj = len(meshes)
        silhouette = np.zeros(n_obj, dtype=np.int64)
        if n_obj:
            whole = Mesh.concatenate(meshes)
            owner = np.repeat(np.arange(n_obj), [len(m.faces) for m in meshes])
            tri = whole.triangles
            uvt, dep, src = project_triangles(view, tri)
            frags = rasterize(uvt, dep, w, h)
            silhouette = _silhouette_sizes(frags, owner[src], n_obj, w * h)
            near = resolve(frags)
            wins = near.depth < self.background.depth.reshape(-1)[near.pixel]
            pix, tri_idx = near.pixel[wins], src[near.triangle[wins]]
            colors = to_display(shade(whole.colors, face_normals(tri), look)).astype(np.float32)
            display.reshape(-1, 3)[pix] = add_haze(colors[tri_idx], near.depth[wins], look)
            instance[pix] = owner[tri_idx] + 1
        image = self._sensor(display, t)
        objects, instance_out = label_objects(self.camera, instance.reshape(h, w), silhouette, boxes,
                                              [s.track_id for s in states], [s.spec.category for s in states])
        actors = [(s.track_id, s.spec.category, b) for s, b in zip(states, boxes)]
        return RenderedFrame(image, instance_out, objects, actors, self.camera, shadow)

    def _sensor(self, display: np.ndarray, t: int) -> np.ndarray:
        """Optics and sensor: blur, Gaussian noise (different in every frame), 8-bit quantisation."""
        look = self.scene.look
        start = int(np.random.default_rng([self.scene.texture_seed, t]).integers(1 << 20))
        noise = self._noise[start:start + display.size].reshape(display.shape)
        image = cv2.scaleAdd(noise, float(look.noise_sigma), _blur(display, look.blur_sigma))
        np.clip(image, 0.0, 255.0, out=image)
        return np.rint(image, out=image).astype(np.uint8)

    def _shadow_mask(self, shapes: list[np.ndarray]) -> np.ndarray:
        """(H, W) bool: pixels where the ground lies in the sun shadow of any of ``shapes``.

        Each shape is a (K, 3) array of W points whose shadow is taken as the convex hull of
        the points' shadows (exact for a triangle; the hull of a road user's vertices for it).
        """
        sun = self.scene.look.sun_direction
        mask = np.zeros((self.view.height, self.view.width), dtype=np.uint8)
        R, t = self.view.cam_from_world[:3, :3], self.view.cam_from_world[:3, 3]
        K = self.view.K
        for points in shapes:
            on_ground = points - (points[:, 2] / max(sun[2], 0.05))[:, None] * sun
            cam = on_ground @ R.T + t
            cam = cam[cam[:, 2] > NEAR_M]
            if len(cam) < 3:
                continue
            uv = cam[:, :2] / cam[:, 2:3] * np.diag(K)[:2] + K[:2, 2]
            if np.abs(uv).max() > 1e5:
                continue
            hull = cv2.convexHull(np.round(uv * 16).astype(np.int32))
            cv2.fillConvexPoly(mask, hull, 1, lineType=cv2.LINE_8, shift=4)
        return mask > 0

    def _draw_shadows(self, display: np.ndarray, meshes: list[Mesh]) -> np.ndarray:
        """Darken ground pixels inside each road user's sun shadow, in place; returns them (H, W) bool."""
        mask = self._shadow_mask([m.vertices for m in meshes]) & self.background.ground
        display[mask] *= np.float32(shadow_factor(self.scene.look))
        return mask


def _silhouette_sizes(frags: Fragments, owner: np.ndarray, n_obj: int, n_pix: int) -> np.ndarray:
    """(n_obj,) number of distinct pixels each object covers, ignoring occlusion by anything."""
    key = np.unique(owner[frags.triangle] * n_pix + frags.pixel)
    return np.bincount(key // n_pix, minlength=n_obj)


def render_frame(scene: Scene, t: int, view: View | None = None) -> RenderedFrame:
    """Frame ``t`` of ``scene`` through ``view`` (default: its main camera).

    Renders the view's background first; to render many frames use :class:`SceneRenderer`.
    """
    return SceneRenderer(scene, view).render(t)
