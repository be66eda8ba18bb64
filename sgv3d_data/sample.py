"""In-memory form of one shard row: an image, its camera and its objects.

Everything geometric follows ``docs/conventions.md``: ``K`` (3, 3) in pixels,
``cam_from_ground`` (4, 4) mapping ground-frame points into the OpenCV camera frame,
object boxes (N, 7) ``(x, y, z, l, w, h, yaw)`` in that ground frame with geometric
centres.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np

from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import camera_height

#: Row kinds of the shard schema.
KINDS = ("labeled", "unlabeled", "pseudo", "background", "rectified", "composed")


def _frozen_array(value, dtype, shape: tuple) -> np.ndarray:
    """A read-only copy of ``value`` as ``dtype`` with ``shape`` (-1 = any length)."""
    array = np.array(value, dtype=dtype).reshape(shape)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class Objects:
    """N objects of one image, as parallel arrays; immutable.

    The arrays are read-only copies, the lists the object's own copies, and the
    fields cannot be reassigned: derive a changed set with :meth:`replace` (one or more fields), :meth:`select` (a subset) or
    :meth:`concatenate`, each of which validates the result again.

    Attributes:
        category: canonical categories (N,) (``categories.CATEGORIES``).
        source_category: the dataset's own class names (N,).
        boxes: (N, 7) float64 ground-frame boxes.
        score: (N,) confidence, 1.0 for manual labels.
        box2d: (N, 4) xmin, ymin, xmax, ymax in pixels.
        truncated: (N,) fraction in [0, 1].
        occluded: (N,) KITTI level 0, 1 or 2.
        origin: (N,) ``source_sample_id#index`` for pasted objects, else None.

    >>> two = Objects(category=["car", "van"], source_category=["Car", "Van"], boxes=np.ones((2, 7)))
    >>> two.replace(score=[0.9, 0.4]).select([1]).score.tolist(), two.score.tolist()
    ([0.4], [0.0, 0.0])
    """

    category: list[str] = field(default_factory=list)
    source_category: list[str] = field(default_factory=list)
    boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    score: np.ndarray | None = None
    box2d: np.ndarray | None = None
    truncated: np.ndarray | None = None
    occluded: np.ndarray | None = None
    origin: list[str | None] = field(default_factory=list)

    def __post_init__(self):
        boxes = _frozen_array(self.boxes, np.float64, (-1, 7))
        n = len(boxes)
        fields = {
            "boxes": boxes,
            "score": _frozen_array(np.zeros(n) if self.score is None else self.score, np.float64, (n,)),
            "box2d": _frozen_array(np.zeros((n, 4)) if self.box2d is None else self.box2d, np.float64, (n, 4)),
            "truncated": _frozen_array(np.zeros(n) if self.truncated is None else self.truncated, np.float64, (n,)),
            "occluded": _frozen_array(np.zeros(n) if self.occluded is None else self.occluded, np.int8, (n,)),
            "category": list(self.category),
            "source_category": list(self.source_category),
            "origin": list(self.origin) if self.origin else [None] * n,
        }
        for name, value in fields.items():
            object.__setattr__(self, name, value)
        for name in ("category", "source_category", "origin"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"Objects.{name} has {len(getattr(self, name))} entries for {n} boxes")

    def replace(self, **changes) -> "Objects":
        """A copy with the named fields replaced (validated like a new ``Objects``)."""
        return replace(self, **changes)

    def __len__(self) -> int:
        return len(self.boxes)

    def select(self, keep) -> "Objects":
        """The objects at boolean mask or index array ``keep``, in that order."""
        idx = np.flatnonzero(keep) if np.asarray(keep).dtype == bool else np.asarray(keep, dtype=int)
        return Objects(
            category=[self.category[i] for i in idx],
            source_category=[self.source_category[i] for i in idx],
            boxes=self.boxes[idx],
            score=self.score[idx],
            box2d=self.box2d[idx],
            truncated=self.truncated[idx],
            occluded=self.occluded[idx],
            origin=[self.origin[i] for i in idx],
        )

    @staticmethod
    def concatenate(parts: list["Objects"]) -> "Objects":
        """All objects of ``parts``, in order."""
        if not parts:
            return Objects()
        return Objects(
            category=[c for p in parts for c in p.category],
            source_category=[c for p in parts for c in p.source_category],
            boxes=np.concatenate([p.boxes for p in parts]),
            score=np.concatenate([p.score for p in parts]),
            box2d=np.concatenate([p.box2d for p in parts]),
            truncated=np.concatenate([p.truncated for p in parts]),
            occluded=np.concatenate([p.occluded for p in parts]),
            origin=[o for p in parts for o in p.origin],
        )


@dataclass
class Sample:
    """One image row of a shard set (``docs/shard_schema.md``).

    ``image``, ``instance_mask`` and ``valid_mask`` hold *encoded* bytes; use
    :mod:`sgv3d_data.imageio` to decode them. ``provenance`` is a JSON-able dict.
    """

    sample_id: str
    camera_id: str
    kind: str
    image: bytes
    image_format: str
    width: int
    height: int
    K: np.ndarray
    cam_from_ground: np.ndarray
    objects: Objects = field(default_factory=Objects)
    split: str | None = None
    instance_mask: bytes | None = None
    valid_mask: bytes | None = None
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        self.K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        self.cam_from_ground = np.asarray(self.cam_from_ground, dtype=np.float64).reshape(4, 4)

    @property
    def camera_height(self) -> float:
        """Camera height (m) implied by ``cam_from_ground``."""
        return camera_height(self.cam_from_ground)

    @property
    def camera(self) -> Camera:
        """The sample's :class:`Camera` (validates the calibration)."""
        return Camera(self.K, self.cam_from_ground, self.width, self.height)

    def provenance_json(self) -> str:
        return json.dumps(self.provenance, sort_keys=True)

    def with_changes(self, **changes) -> "Sample":
        """A copy with some fields replaced."""
        return replace(self, **changes)

    @staticmethod
    def in_camera_of(camera_row: "Sample", **fields) -> "Sample":
        """A new row seen by ``camera_row``'s camera: its camera id, image size, ``K`` and
        ``cam_from_ground``, with the other ``fields`` (sample_id, kind, image, ...) given."""
        return Sample(camera_id=camera_row.camera_id, width=camera_row.width, height=camera_row.height,
                      K=camera_row.K, cam_from_ground=camera_row.cam_from_ground, **fields)
