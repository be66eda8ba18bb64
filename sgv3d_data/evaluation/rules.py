"""Evaluation rules: this toolkit's behaviour, or the official DAIR-V2X-I / Rope3D one.

Two things differ between the numbers this toolkit reports by default and the numbers
the official BEVHeight / SGV3D pipelines print:

* **ground-truth truncation.** The official Rope3D -> KITTI converter
  (``scripts/data_converter/rope2kitti.py``) writes ``truncated = 0`` for every object,
  so no object is ignored for truncation; here the stored truncation is used (KITTI
  limits 0.15 / 0.30 / 0.50 per level).
* **prediction scores.** The official ``evaluators/result2kitti.py`` writes only
  detections with ``score > 0.45``; here every detection given is scored (the
  predictor itself keeps scores above 0.1).

``official`` applies both; ``toolkit`` (the default) neither. Every result carries
:meth:`EvalRules.stamp`.

>>> RULES["official"].min_score_exclusive, RULES["toolkit"].gt_truncation_zero
(0.45, False)
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sgv3d_data.evaluation.inputs import EvalFrame


@dataclass(frozen=True)
class EvalRules:
    """How inputs are treated before scoring.

    Attributes:
        name: ``toolkit`` or ``official``, stamped into every result.
        gt_truncation_zero: set every ground-truth truncation to 0 (no object is ignored
            for truncation), as the official Rope3D converter writes its labels.
        min_score_exclusive: drop predictions scoring ``<=`` this (None: keep all), as the
            official result writer does with 0.45.
    """

    name: str
    gt_truncation_zero: bool
    min_score_exclusive: float | None

    def stamp(self) -> dict:
        """JSON description of the rules (``result["rules"]``)."""
        return {
            "name": self.name,
            "gt_truncation": "set to 0 (no object ignored for truncation)" if self.gt_truncation_zero
            else "as stored (ignored above 0.15 / 0.30 / 0.50)",
            "prediction_score": f"kept when > {self.min_score_exclusive}" if self.min_score_exclusive is not None
            else "every prediction kept",
        }

    def apply(self, gt_frames: dict, pred_frames: dict) -> tuple[dict, dict]:
        """``(gt, pred)`` frames with the rules applied (new frames; the inputs are not changed)."""
        gt = gt_frames if not self.gt_truncation_zero else {
            fid: dataclasses.replace(f, truncated=np.zeros_like(f.truncated)) for fid, f in gt_frames.items()}
        pred = pred_frames if self.min_score_exclusive is None else {
            fid: select_objects(f, f.score > self.min_score_exclusive) for fid, f in pred_frames.items()}
        return gt, pred


def select_objects(frame: EvalFrame, keep) -> EvalFrame:
    """The frame with only the objects where ``keep`` (N,) bool is true, in their order."""
    keep = np.asarray(keep, dtype=bool)
    idx = np.flatnonzero(keep)
    return dataclasses.replace(
        frame, names=[frame.names[i] for i in idx], truncated=frame.truncated[idx], occluded=frame.occluded[idx],
        alpha=frame.alpha[idx], box2d=frame.box2d[idx], hwl_xyz_ry=frame.hwl_xyz_ry[idx], score=frame.score[idx])


RULES = {
    "toolkit": EvalRules("toolkit", gt_truncation_zero=False, min_score_exclusive=None),
    "official": EvalRules("official", gt_truncation_zero=True, min_score_exclusive=0.45),
}


def get_rules(name: str) -> EvalRules:
    """The rules called ``name`` (``toolkit`` or ``official``)."""
    try:
        return RULES[name]
    except KeyError:
        raise ValueError(f"unknown evaluation rules {name!r}; choose one of {sorted(RULES)}") from None
