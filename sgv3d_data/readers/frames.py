"""What a dataset reader lists: one :class:`FrameRef` per image, loaded later into a Sample.

Listing is cheap and sequential (it may read small text files, e.g. to fit DAIR-V2X-I
ground planes per camera); loading a frame reads its image and labels and is what the
import job runs, in parallel, per item.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from sgv3d_data.errors import Rejected
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.sample import Objects


class FrameError(Rejected):
    """A frame that cannot be imported; ``where`` names the file, ``reason`` the problem.

    A :class:`~sgv3d_data.jobs.Rejected`, so the job runner records it as it is.
    """

    def __init__(self, path, reason: str):
        super().__init__(where=str(path), reason=reason)


@dataclass(frozen=True)
class FrameRef:
    """A frame found in a dataset.

    Attributes:
        sample_id: unique id (file stem, DAIR frame id or Rope3D token).
        camera_id: physical camera (dataset name or ``camera_ids.json``); None when the dataset
            has none, and the loader fingerprints the calibration.
        split: split name, or None when the dataset does not say.
        format: reader name (``rope3d``, ``kitti``, ``dair-v2x-i``, ``v2x-seq-spd``, ``tumtraf``).
        image: path of the image file.
        labels: path of the label file, or None for unlabeled import.
        calib: reader-specific calibration sources (paths, or values fitted at listing time).
    """

    sample_id: str
    camera_id: str | None
    split: str | None
    format: str
    image: Path
    labels: Path | None
    calib: dict = field(default_factory=dict, hash=False, compare=False)


@dataclass
class DatasetListing:
    """Frames of one dataset plus notes for the user (e.g. how ground planes were obtained)."""

    format: str
    frames: list[FrameRef]
    notes: list[str] = field(default_factory=list)
    problems: list[tuple[str, str]] = field(default_factory=list)  # (path, reason) found while listing


@dataclass(frozen=True)
class LoadedFrame:
    """What a reader makes of one frame besides its image.

    Attributes:
        camera: the frame's camera in its ground frame.
        objects: its objects as ground-frame boxes (empty for unlabeled import).
        provenance: reader-specific fields for the row's provenance (ground plane, ids, times).
        ground_source: the ground plane's origin, in words, for error messages.
    """

    camera: Camera
    objects: Objects
    provenance: dict
    ground_source: str
