"""KITTI-style 3D detection evaluation (DAIR-V2X-I and Rope3D protocols); see ``docs/evaluation.md``."""
from sgv3d_data.evaluation.bootstrap import evaluate_with_intervals
from sgv3d_data.evaluation.evaluate import FRAMES, LEVELS, evaluate
from sgv3d_data.evaluation.inputs import (
    EvalFrame,
    EvalInputError,
    EvalInputSetError,
    frame_from_sample,
    load_frames,
    load_kitti_dir,
    load_shard_set,
    read_frame_list,
    restrict_frames,
)
from sgv3d_data.evaluation.protocols import PROTOCOLS, get_protocol
from sgv3d_data.evaluation.roi import RoiMasks
from sgv3d_data.evaluation.rules import RULES, EvalRules, get_rules

__all__ = [
    "FRAMES",
    "LEVELS",
    "PROTOCOLS",
    "RULES",
    "EvalFrame",
    "EvalInputError",
    "EvalInputSetError",
    "EvalRules",
    "RoiMasks",
    "evaluate",
    "evaluate_with_intervals",
    "frame_from_sample",
    "get_protocol",
    "get_rules",
    "load_frames",
    "load_kitti_dir",
    "load_shard_set",
    "read_frame_list",
    "restrict_frames",
]
