"""Training / prediction samples from shard sets: image, geometry, head and BSM targets.

Each item is a dict of tensors (collate with :func:`collate`):

- ``image`` (3, h, w) float32 in [0, 1], RGB, the network input
- ``K`` (3, 3), ``cam_from_ground`` (4, 4), ``input_from_image`` (3, 3) float32 (augment.py)
- ``semantic`` (h, w) int64 BSM class ids at input resolution, -1 everywhere for rows
  without an instance mask (their segmentation loss is skipped)
- ``has_mask`` () bool; head targets ``heatmap``, ``index``, ``mask``, ``regression``
- ``pose_params`` (6,) float32 random camera-pose / brightness parameters applied on the
  batch by :func:`sgv3d_det.data.pose_augment.apply_pose_augment` (all "off" when not training)
- ``sample_id`` str, ``gt_boxes`` (N, 7) float64 and ``gt_categories`` for evaluation
"""
from __future__ import annotations

import warnings

import numpy as np
import torch

from sgv3d_det.config import DetectorConfig
from sgv3d_det.data.augment import random_input_from_image, resize_matrix, warp
from sgv3d_det.data.pose_augment import no_pose_params, sample_pose_params
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.data.targets import build_head_targets, semantic_map
from sgv3d_det.model.lift import check_sees_ground

#: BSM semantic class of each canonical category (``docs/conventions.md``); others are background.
SEMANTIC_CLASS = {"car": 1, "van": 2, "truck": 3, "bus": 4, "pedestrian": 5,
                  "cyclist": 6, "motorcyclist": 6, "tricyclist": 6}
#: Categories folded into another head class.
HEAD_ALIASES = {"motorcyclist": "cyclist", "tricyclist": "cyclist"}


def head_labels(categories: list[str], classes: tuple[str, ...]) -> np.ndarray:
    """(N,) head class index of each canonical category, -1 when not predicted."""
    lookup = {c: i for i, c in enumerate(classes)}
    return np.array([lookup.get(HEAD_ALIASES.get(c, c), -1) for c in categories], np.int64)


class ShardDataset(torch.utils.data.Dataset):
    """Samples of one or more shard sets, augmented when ``train`` is True.

    Augmentation randomness is a function of ``(seed, epoch, index)`` only (call
    :meth:`set_epoch`), so data are identical across resumes and process counts.
    """

    def __init__(self, paths, config: DetectorConfig, train: bool, seed: int = 0):
        self.reader = ShardReader(paths)
        self.config = config
        self.train = train
        self.seed = seed
        self.epoch = 0
        self._warned: set[str] = set()

    def __len__(self) -> int:
        return len(self.reader)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            warnings.warn(message, stacklevel=3)

    def __getitem__(self, index: int) -> dict:
        row = self.reader[index]
        cfg = self.config
        dst_hw = (cfg.image.height, cfg.image.width)
        src_hw = row.image.shape[:2]
        check_sees_ground(row.K, row.cam_from_ground, src_hw[1], src_hw[0])
        aspect_change = (src_hw[1] / src_hw[0]) / (dst_hw[1] / dst_hw[0])
        if abs(aspect_change - 1) > 0.05:
            self._warn_once("aspect", f"sample {row.sample_id}: image {src_hw[1]}x{src_hw[0]} is resized to "
                            f"{dst_hw[1]}x{dst_hw[0]} with a different aspect ratio; the geometry stays exact "
                            "(input_from_image carries the resize)")
        if self.train:
            rng = np.random.default_rng([self.seed, self.epoch, index])
            input_from_image = random_input_from_image(rng, src_hw, dst_hw, cfg.augment)
            pose_params = sample_pose_params(rng, cfg.augment.pose)
        else:
            input_from_image = resize_matrix(src_hw, dst_hw)
            pose_params = no_pose_params()
        image = warp(row.image, input_from_image, dst_hw)
        classes = np.array([SEMANTIC_CLASS.get(c, 0) for c in row.categories], np.int64)
        if row.instance_mask is not None:
            sem = semantic_map(row.instance_mask, classes).astype(np.uint8)
            semantic = warp(sem, input_from_image, dst_hw, nearest=True).astype(np.int64)
        else:
            if cfg.bsm.enabled and self.train:
                self._warn_once("mask", f"sample {row.sample_id} has no instance_mask: its segmentation loss is "
                                "skipped (warned once; other rows without masks are skipped too)")
            semantic = np.full(dst_hw, -1, np.int64)
        targets = build_head_targets(row.boxes, head_labels(row.categories, cfg.head.classes), cfg.bev,
                                     len(cfg.head.classes), cfg.head.min_radius, cfg.head.min_overlap,
                                     regression_radius=cfg.head.regression_radius)
        return {
            "image": torch.from_numpy(image).permute(2, 0, 1).float() / 255.0,  # (h, w, 3) -> (3, h, w)
            "K": torch.from_numpy(row.K).float(),
            "cam_from_ground": torch.from_numpy(row.cam_from_ground).float(),
            "input_from_image": torch.from_numpy(input_from_image).float(),
            "semantic": torch.from_numpy(semantic),
            "has_mask": torch.tensor(row.instance_mask is not None),
            "pose_params": torch.from_numpy(pose_params).float(),
            "heatmap": torch.from_numpy(targets.heatmap),
            "index": torch.from_numpy(targets.index),
            "mask": torch.from_numpy(targets.mask),
            "regression": torch.from_numpy(targets.regression),
            "sample_id": row.sample_id,
            "gt_boxes": row.boxes,
            "gt_categories": row.categories,
        }


def collate(items: list[dict]) -> dict:
    """Stack tensors; keep strings, ground-truth boxes and categories as lists."""
    out = {}
    for key in items[0]:
        vals = [it[key] for it in items]
        out[key] = torch.stack(vals) if isinstance(vals[0], torch.Tensor) else vals
    return out
