"""Dataset readers: DAIR-V2X-I, V2X-Seq SPD, TUMTraf Intersection, Rope3D (raw) and KITTI-with-denorm.

``list_dataset(root, ...)`` finds the frames; ``load_frame(ref, ...)`` turns one into a
:class:`~sgv3d_data.sample.Sample` (original image bytes, validated calibration,
ground-frame boxes), raising :class:`FrameError` with the file and the problem.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sgv3d_data.geometry.ground import ground_gap_m, plane_in_cam_from_cam_from_ground
from sgv3d_data.imageio import ImageDecodeError, decode_rgb, probe_image
from sgv3d_data.readers.camera_ids import calibration_fingerprint
from sgv3d_data.readers.dair import list_dair, load_dair_frame
from sgv3d_data.readers.frames import DatasetListing, FrameError, FrameRef, LoadedFrame
from sgv3d_data.readers.kitti import kitti_data_dir, list_kitti, list_rope3d
from sgv3d_data.readers.labels import camera_from_files, read_kitti_objects
from sgv3d_data.readers.splits import resolve_split
from sgv3d_data.readers.tumtraf import find_tumtraf_groups, list_tumtraf, load_tumtraf_frame
from sgv3d_data.readers.v2x_seq import is_v2x_seq_spd, list_v2x_seq_spd
from sgv3d_data.sample import Objects, Sample

FORMATS = ("dair-v2x-i", "v2x-seq-spd", "tumtraf", "rope3d", "kitti")
#: Frames whose box bottoms lie further than this (m, median) from their ground are reported.
WARN_GROUND_GAP_M = 1.0


def detect_format(root: Path) -> str:
    """Guess a dataset's layout from its folders; raise FileNotFoundError when none fits."""
    root = Path(root)
    if is_v2x_seq_spd(root):
        return "v2x-seq-spd"
    if (root / "data_info.json").exists() or (root / "calib" / "camera_intrinsic").is_dir():
        return "dair-v2x-i"
    if any(root.glob("training-image_2*")) or (root / "validation-image_2").is_dir():
        return "rope3d"
    if kitti_data_dir(root) is not None:
        return "kitti"
    if find_tumtraf_groups(root):  # last: it looks two folders down
        return "tumtraf"
    raise FileNotFoundError(
        f"{root}: not a DAIR-V2X-I, V2X-Seq SPD, TUMTraf, Rope3D or KITTI-with-denorm dataset "
        "(see docs/datasets.md for the layouts)"
    )


@dataclass(frozen=True)
class ImportConfig:
    """How frames are read.

    Attributes:
        format: one of :data:`FORMATS`, or ``auto``.
        split: ``--split`` value (see ``readers/splits.py``), or None for every frame.
        kind: ``labeled`` (read labels) or ``unlabeled`` (images and calibration only).
        unknown_as_other: keep unknown class names as ``other`` instead of rejecting the frame.
        allow_empty_labels: accept label files without objects.
        verify_images: fully decode every image (slower) instead of checking its structure.
        max_ground_gap_m: reject a frame whose boxes' bottoms lie further than this (m,
            median over its boxes) from its ground plane; None: keep such frames (the
            import warns above :data:`WARN_GROUND_GAP_M`).
    """

    format: str = "auto"
    split: str | None = None
    kind: str = "labeled"
    unknown_as_other: bool = False
    allow_empty_labels: bool = False
    verify_images: bool = False
    max_ground_gap_m: float | None = None

    def __post_init__(self):
        if self.max_ground_gap_m is not None and not self.max_ground_gap_m > 0:
            raise ValueError(f"max_ground_gap_m must be > 0, got {self.max_ground_gap_m}")


def list_dataset(root: Path, config: ImportConfig) -> DatasetListing:
    """The frames of ``root`` selected by ``config.split`` (dataset order kept)."""
    fmt = detect_format(root) if config.format == "auto" else config.format
    labeled = config.kind == "labeled"
    if fmt == "dair-v2x-i":
        listing = list_dair(Path(root), labeled=labeled, unknown_as_other=config.unknown_as_other)
    elif fmt == "v2x-seq-spd":
        listing = list_v2x_seq_spd(Path(root), labeled=labeled, unknown_as_other=config.unknown_as_other)
    elif fmt == "tumtraf":
        listing = list_tumtraf(Path(root), labeled=labeled)
    elif fmt == "rope3d":
        listing = list_rope3d(Path(root), labeled=labeled)
    elif fmt == "kitti":
        listing = list_kitti(Path(root), labeled=labeled)
    else:
        raise ValueError(f"unknown format {fmt!r}; expected one of {FORMATS} or auto")
    wanted = resolve_split(config.split, Path(root))
    if wanted is not None:
        found = {f.sample_id for f in listing.frames}
        reported = {Path(where).stem for where, _ in listing.problems}  # e.g. its label without an image
        listing.problems += [(i, "listed in the split but no image found") for i in wanted
                             if i not in found and i not in reported]
        listing.frames = [FrameRef(f.sample_id, f.camera_id, wanted[f.sample_id], f.format, f.image, f.labels, f.calib)
                          for f in listing.frames if f.sample_id in wanted]
    return listing


#: The principal point must lie within this share of the image size from its centre (each axis).
PRINCIPAL_POINT_SPREAD = 0.2


def check_principal_point(K, width: int, height: int, image) -> None:
    """FrameError naming ``image`` when K's principal point lies far from the image centre
    (beyond :data:`PRINCIPAL_POINT_SPREAD` of the size on either axis): a calibration made for
    another image size (for 320x180 on a 640x360 image it sits at a quarter of the width).
    The Rope3D and KITTI calibrations of the tests and benchmarks have it within 3 % of the centre.

    >>> import numpy as np
    >>> check_principal_point(np.array([[300., 0, 322], [0, 300, 178], [0, 0, 1]]), 640, 360, "a.jpg")
    >>> check_principal_point(np.array([[150., 0, 160], [0, 150, 90], [0, 0, 1]]), 640, 360, "a.jpg")
    Traceback (most recent call last):
    ...
    sgv3d_data.readers.frames.FrameError: a.jpg: the image is 640x360 but its calibration's principal point (160, 90) is far from the image centre: the calibration looks made for a 320x180 image
    """
    cx, cy = float(K[0, 2]), float(K[1, 2])
    if abs(cx - width / 2) > PRINCIPAL_POINT_SPREAD * width or abs(cy - height / 2) > PRINCIPAL_POINT_SPREAD * height:
        raise FrameError(image, f"the image is {width}x{height} but its calibration's principal point ({cx:.0f}, "
                                f"{cy:.0f}) is far from the image centre: the calibration looks made for a "
                                f"{2 * cx:.0f}x{2 * cy:.0f} image")


def load_frame(ref: FrameRef, config: ImportConfig) -> Sample:
    """Read one frame into a Sample; raise FrameError naming the bad file."""
    if not ref.image.exists():
        raise FrameError(ref.image, "image file not found")
    data = ref.image.read_bytes()
    try:
        fmt, width, height = probe_image(data)
        if config.verify_images:
            decode_rgb(data)
    except ImageDecodeError as err:
        raise FrameError(ref.image, str(err)) from None
    loaded = _load_geometry(ref, width, height, config)
    camera, objects = loaded.camera, loaded.objects
    provenance = {"command": "ssdg import", "format": ref.format, "source": str(ref.image), **loaded.provenance}
    check_principal_point(camera.K, width, height, ref.image)
    gap = ground_gap_m(objects.boxes)
    if config.max_ground_gap_m is not None and gap > config.max_ground_gap_m:
        raise FrameError(ref.labels, f"box bottoms lie {gap:.2f} m from {loaded.ground_source} (median over "
                                     f"{len(objects)} boxes; --max-ground-gap {config.max_ground_gap_m} m)")
    return Sample(
        sample_id=ref.sample_id, kind=config.kind, split=ref.split,
        camera_id=ref.camera_id or calibration_fingerprint(camera.K, plane_in_cam_from_cam_from_ground(camera.cam_from_ground)),
        image=data, image_format=fmt, width=width, height=height, K=camera.K,
        cam_from_ground=camera.cam_from_ground, objects=objects, provenance=provenance,
    )


def _load_geometry(ref: FrameRef, width: int, height: int, config: ImportConfig) -> LoadedFrame:
    """The frame's camera, objects and reader provenance, by format."""
    options = {"unknown_as_other": config.unknown_as_other, "allow_empty": config.allow_empty_labels}
    if ref.format in ("dair-v2x-i", "v2x-seq-spd"):
        return load_dair_frame(ref, width, height, **options)
    if ref.format == "tumtraf":
        return load_tumtraf_frame(ref, width, height, **options)
    camera = camera_from_files(ref.calib["calib"], ref.calib["denorm"], width, height)
    objects = (read_kitti_objects(ref.labels, camera, truncation_is_level=ref.format == "rope3d", **options)
               if ref.labels else Objects())
    return LoadedFrame(camera, objects, {}, f"the ground plane of {ref.calib['denorm']}")


__all__ = ["FORMATS", "WARN_GROUND_GAP_M", "DatasetListing", "FrameError", "FrameRef", "ImportConfig", "detect_format",
           "list_dataset", "load_frame"]
