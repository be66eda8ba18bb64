"""Rope3D's ROI-mask filter: keep only objects whose 2D-box centre lies on the camera's mask.

The official Rope3D evaluation (``eval_tools/roi_filter.py`` of the Rope3D dataset tools,
run on the ground truth and on the predictions before scoring) does, per label file:

1. the camera's mask is ``glob("mask/" + fx + "*.jpg")[0]``, ``fx`` the second
   whitespace token of the first line of ``calib/<frame>.txt`` (the ``P2:`` line's
   focal length, as text); mask files are named ``<fx>_..._mask.jpg``;
2. an object (any class) is kept when its 2D-box centre ``u = int((xmin + xmax) / 2)``,
   ``v = int((ymin + ymax) / 2)`` lies inside the mask image, ``v >= 200``, and the mask
   pixel at ``(u, v)`` is exactly white ``(255, 255, 255)``.

Predictions use the ground truth's calibration (the tool reads one calib folder for
both). Here the mask is the one whose leading number equals the frame's ``fx`` within
:data:`FX_TOLERANCE_PX` (a numeric match: the official text prefix match misses a mask
named ``2188.50836_...`` for a calib written ``2188.508360``); a centre left of the image
(``u < 0``) is outside. Masks are decoded with OpenCV (the tool uses PIL: JPEG decoders
may differ by a grey level at mask edges, which only matters where a centre falls on an edge).

>>> import numpy as np
>>> white = np.zeros((400, 400), dtype=bool); white[:, 200:] = True  # right half of a 400 x 400 mask
>>> centres_on_mask(np.array([[250, 250, 350, 350], [0, 250, 100, 350], [250, 0, 350, 100]]), white).tolist()
[True, False, False]
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgv3d_data.evaluation.inputs import EvalFrame, EvalInputError, EvalInputSetError
from sgv3d_data.evaluation.rules import select_objects
from sgv3d_data.imageio import ImageDecodeError, decode_rgb

#: Centres above this image row are dropped (``center_y < 200`` in the official tool).
MIN_CENTRE_V = 200
#: Largest |fx(calib) - fx(mask name)| (px) of a match.
FX_TOLERANCE_PX = 1e-4
MASK_SUFFIXES = (".jpg", ".jpeg", ".png")


def centres_on_mask(box2d: np.ndarray, white: np.ndarray) -> np.ndarray:
    """(N,) bool: 2D boxes (N, 4) ``xmin ymin xmax ymax`` (px) whose centre is kept by ``white`` (H, W) bool."""
    box2d = np.asarray(box2d, dtype=np.float64).reshape(-1, 4)
    u = np.trunc((box2d[:, 0] + box2d[:, 2]) / 2).astype(np.int64)  # int() of the official tool
    v = np.trunc((box2d[:, 1] + box2d[:, 3]) / 2).astype(np.int64)
    height, width = white.shape
    inside = (u >= 0) & (u < width) & (v >= MIN_CENTRE_V) & (v < height)
    keep = np.zeros(len(box2d), dtype=bool)
    keep[inside] = white[v[inside], u[inside]]
    return keep


def _mask_fx(path: Path) -> float | None:
    """The focal length a mask file is named after (``2173.237993_camera7_mask.jpg``), or None."""
    try:
        return float(path.stem.split("_")[0])
    except ValueError:
        return None


@dataclass
class RoiMasks:
    """The per-camera mask images of a folder, decoded on first use.

    Attributes:
        folder: where the masks are.
        by_fx: ``{fx (px): mask file}`` from the file names ``<fx>_*.jpg|png``.
    """

    folder: Path
    by_fx: dict
    _white: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_folder(cls, folder) -> "RoiMasks":
        """Index ``folder``'s mask files; error when none is named ``<fx>_...`` or two share an fx."""
        folder = Path(folder)
        if not folder.is_dir():
            raise EvalInputSetError(f"{folder}: ROI mask folder not found")
        by_fx = {}
        for path in sorted(p for p in folder.iterdir() if p.suffix.lower() in MASK_SUFFIXES):
            fx = _mask_fx(path)
            if fx is None:
                continue
            twin = next((other for f, other in by_fx.items() if abs(f - fx) <= FX_TOLERANCE_PX), None)
            if twin is not None:
                raise EvalInputSetError(f"{path}: same focal length as {twin.name}; one mask per camera")
            by_fx[fx] = path
        if not by_fx:
            raise EvalInputSetError(f"{folder}: no mask images named <fx>_*.jpg (e.g. 2173.237993_camera7_mask.jpg)")
        return cls(folder, by_fx)

    def mask_for(self, fx: float, source: str) -> tuple[Path, np.ndarray]:
        """``(file, white (H, W) bool)`` of the camera with focal length ``fx``; ``source`` names the frame."""
        match = [(abs(f - fx), f) for f in self.by_fx if abs(f - fx) <= FX_TOLERANCE_PX]
        if not match:
            raise EvalInputError(f"{source}: no ROI mask for fx {fx:.6f} in {self.folder} "
                                 f"({len(self.by_fx)} masks, fx {min(self.by_fx):.2f} .. {max(self.by_fx):.2f})")
        key = min(match)[1]
        if key not in self._white:
            path = self.by_fx[key]
            try:
                rgb = decode_rgb(path.read_bytes())
            except (OSError, ImageDecodeError) as err:
                raise EvalInputSetError(f"{path}: unreadable ROI mask ({err})") from None
            self._white[key] = (rgb == 255).all(axis=2)
        return self.by_fx[key], self._white[key]


def apply_roi_masks(gt_frames: dict, pred_frames: dict, masks: RoiMasks) -> tuple[dict, dict, dict]:
    """``(gt, pred, summary)``: both sides filtered by the mask of each frame's camera.

    The camera is the ground-truth frame's (``EvalFrame.K``, fx = ``K[0, 0]``); a
    prediction for a frame the ground truth lacks is left for :func:`evaluate` to report.
    ``summary`` counts kept and dropped objects and names the mask of each camera.
    """
    counts = {"gt_kept": 0, "gt_dropped": 0, "pred_kept": 0, "pred_dropped": 0}
    used = {}
    gt_out, pred_out = {}, dict(pred_frames)
    for fid, frame in gt_frames.items():
        if frame.K is None:
            raise EvalInputError(f"{frame.source}: no intrinsics for the ROI filter (put calib/<frame>.txt "
                                 "beside label_2, or use a shard set)")
        fx = float(frame.K[0, 0])
        path, white = masks.mask_for(fx, frame.source)
        used[f"{fx:.6f}"] = path.name
        gt_out[fid] = _filtered(frame, white, counts, "gt")
        if fid in pred_frames:
            pred_out[fid] = _filtered(pred_frames[fid], white, counts, "pred")
    summary = {"masks": str(masks.folder), "cameras": dict(sorted(used.items())), **counts,
               "rule": f"2D-box centre on a white mask pixel and v >= {MIN_CENTRE_V} (Rope3D roi_filter.py)"}
    return gt_out, pred_out, summary


def _filtered(frame: EvalFrame, white: np.ndarray, counts: dict, side: str) -> EvalFrame:
    keep = centres_on_mask(frame.box2d, white)
    counts[f"{side}_kept"] += int(keep.sum())
    counts[f"{side}_dropped"] += int((~keep).sum())
    return select_objects(frame, keep)
