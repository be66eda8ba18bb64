"""Readers of the KITTI-with-denorm layout and of Rope3D's raw layout.

KITTI-with-denorm (SGV3D's ``rope3d-kitti``, what ``ssdg export-kitti`` and ``ssdg synth``
write; also MonoUNI's flat Rope3D copy without ``training/``)::

    ROOT/[training/]{image_2/<id>.jpg|png, calib/<id>.txt, denorm/<id>.txt, label_2/<id>.txt}
    ROOT/ImageSets/*.txt   ROOT/camera_ids.json (optional: sample id -> camera id)

Rope3D raw (``docs/datasets.md``)::

    ROOT/training/{calib,denorm,label_2}/<token>.txt   ROOT/training-image_2{a,b,c,d}/<token>.jpg
    ROOT/validation/{calib,denorm,label_2}/<token>.txt ROOT/validation-image_2/<token>.jpg
"""
from __future__ import annotations

from pathlib import Path


from sgv3d_data.readers.camera_ids import camera_id_overrides, rope3d_camera_name
from sgv3d_data.readers.frames import DatasetListing, FrameRef
from sgv3d_data.readers.splits import splits_from_imagesets

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


def kitti_data_dir(root: Path, *, calibrated: bool = False) -> Path | None:
    """The folder holding ``image_2`` and ``denorm`` (``root/training`` or ``root``), if any.

    ``calibrated``: one calibration file serves every frame (``ssdg import --calib``), so
    ``image_2`` alone is enough; the frames' own ``calib/`` and ``denorm/`` are not read.
    """
    for base in (Path(root) / "training", Path(root)):
        if (base / "image_2").is_dir() and (calibrated or (base / "denorm").is_dir()):
            return base
    return None


def _images_in(folder: Path) -> dict[str, Path]:
    return {p.stem: p for p in sorted(folder.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES} if folder.is_dir() else {}


def _camera_id(sample_id: str, overrides: dict[str, str], rope3d: bool) -> str | None:
    """The camera id the dataset gives, or None: the loader then fingerprints the calibration."""
    if sample_id in overrides:
        return overrides[sample_id]
    return rope3d_camera_name(sample_id) if rope3d else None


def _refs(images: dict[str, Path], base: Path, split_of, overrides, fmt: str, labeled: bool,
          default_split: str | None, rope3d: bool) -> tuple[list[FrameRef], list[tuple[str, str]]]:
    frames, problems = [], []
    label_dir = base / "label_2"
    for sample_id, image in images.items():
        split = split_of.get(sample_id, default_split)
        frames.append(FrameRef(
            sample_id=sample_id, camera_id=_camera_id(sample_id, overrides, rope3d), split=split,
            format=fmt, image=image, labels=label_dir / f"{sample_id}.txt" if labeled else None,
            calib={"calib": base / "calib" / f"{sample_id}.txt", "denorm": base / "denorm" / f"{sample_id}.txt"},
        ))
    if labeled and label_dir.is_dir():
        for label in sorted(label_dir.glob("*.txt")):
            if label.stem not in images:
                problems.append((str(label), f"label without an image (no {label.stem}.jpg, .jpeg or .png "
                                             "among the dataset's images)"))
    return frames, problems


def list_kitti(root: Path, *, labeled: bool, calibrated: bool = False) -> DatasetListing:
    """Every frame of a KITTI-with-denorm dataset; splits from ``ImageSets/``.

    ``calibrated``: see :func:`kitti_data_dir`.
    """
    base = kitti_data_dir(root, calibrated=calibrated)
    if base is None:
        wanted = "an image_2/ folder" if calibrated else "image_2/ and denorm/ folders"
        raise FileNotFoundError(f"{root}: no {wanted} (KITTI-with-denorm layout)")
    frames, problems = _refs(_images_in(base / "image_2"), base, splits_from_imagesets(root),
                             camera_id_overrides(root), "kitti", labeled, None, rope3d=False)
    return DatasetListing("kitti", frames, problems=problems)


def list_rope3d(root: Path, *, labeled: bool) -> DatasetListing:
    """Every frame of a raw Rope3D download (training and validation)."""
    root = Path(root)
    overrides, split_of = camera_id_overrides(root), splits_from_imagesets(root)
    frames, problems = [], []
    parts = (("training", sorted(root.glob("training-image_2*")), "train"),
             ("validation", [root / "validation-image_2"], "val"))
    for folder, image_dirs, default_split in parts:
        images: dict[str, Path] = {}
        for d in image_dirs:
            images.update(_images_in(d))
        if (root / folder).is_dir():
            f, p = _refs(images, root / folder, split_of, overrides, "rope3d", labeled, default_split, rope3d=True)
            frames += f
            problems += p
    if not frames:
        raise FileNotFoundError(f"{root}: no Rope3D images (training-image_2*/ or validation-image_2/)")
    frames.sort(key=lambda f: f.sample_id)
    return DatasetListing("rope3d", frames, problems=problems)
