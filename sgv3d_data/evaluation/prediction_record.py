"""Prediction records: several runs' per-frame predictions in one compressed file.

A benchmark that trains for hours on a small machine may measure its seeds in separate
invocations (or on separate machines). To score them together, with the same bootstrap
draws over the same frames, it keeps each seed's predictions: every method's
``{frame_id: EvalFrame}`` (:class:`~sgv3d_data.evaluation.inputs.EvalFrame`, KITTI
camera-frame columns) in one ``.npz`` file, beside a JSON file with whatever the run
needs to decide whether the record matches (settings) and to report it (diagnostics).

Layout of the ``.npz`` (N = objects of every frame of a method, in frame order)::

    <method>/frame_ids      (F,) str     frames of the method, in order
    <method>/counts         (F,) int64   objects per frame
    <method>/names          (N,) str     class names as predicted
    <method>/truncated      (N,) float32
    <method>/occluded       (N,) int8
    <method>/alpha          (N,) float32 observation angle (rad)
    <method>/box2d          (N, 4) float32  xmin ymin xmax ymax (px)
    <method>/hwl_xyz_ry     (N, 7) float32  KITTI box columns (m, rad)
    <method>/score          (N,) float32 confidences

and they are read back as float64 (int64 for ``occluded``), as prediction files are read.

Ground planes and intrinsics are not kept: prediction files carry none (the ground
truth, which does, is read from its own source when the record is scored).
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from sgv3d_data.evaluation.inputs import EvalFrame, EvalInputError

#: The per-object arrays of a record, with their stored dtype and trailing shape. Single
#: precision is close enough (prediction files write 6 decimals; float32 keeps 7 digits), and
#: a record scores as its folders did (``tests/evaluation/test_prediction_record.py``).
OBJECT_ARRAYS = {"truncated": (np.float32, ()), "occluded": (np.int8, ()), "alpha": (np.float32, ()),
                 "box2d": (np.float32, (4,)), "hwl_xyz_ry": (np.float32, (7,)), "score": (np.float32, ())}


def _method_arrays(method: str, frames: dict[str, EvalFrame]) -> dict[str, np.ndarray]:
    if "/" in method:
        raise ValueError(f"method name {method!r} must not contain '/'")
    ids = list(frames)
    arrays = {"frame_ids": np.array(ids, dtype=str),
              "counts": np.array([len(frames[i]) for i in ids], dtype=np.int64),
              "names": np.array([str(n) for i in ids for n in frames[i].names], dtype=str)}
    for key, (dtype, tail) in OBJECT_ARRAYS.items():
        parts = [np.asarray(getattr(frames[i], key), dtype=dtype).reshape((-1, *tail)) for i in ids]
        arrays[key] = np.concatenate(parts) if parts else np.zeros((0, *tail), dtype)
    return {f"{method}/{key}": value for key, value in arrays.items()}


def save_prediction_record(path, predictions: dict[str, dict[str, EvalFrame]], info: dict) -> None:
    """Write ``predictions`` (``{method: {frame_id: EvalFrame}}``) to ``PATH`` (``.npz``) and
    ``info`` (JSON-serialisable) to ``PATH`` with suffix ``.json``; each through a temporary
    name, renamed into place (the JSON last, so a record with its JSON is whole)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for method, frames in predictions.items():
        arrays.update(_method_arrays(method, frames))
    tmp = path.with_name(f".{path.name}.tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)
    info_path = path.with_suffix(".json")
    tmp_info = info_path.with_name(f".{info_path.name}.tmp")
    tmp_info.write_text(json.dumps({**info, "methods": sorted(predictions)}, indent=2) + "\n")
    os.replace(tmp_info, info_path)


def load_prediction_record(path) -> tuple[dict[str, dict[str, EvalFrame]], dict]:
    """``(predictions, info)`` of a record written by :func:`save_prediction_record`.

    Raises EvalInputError naming the file when it or its JSON is missing or malformed.
    """
    path = Path(path)
    info_path = path.with_suffix(".json")
    try:
        info = json.loads(info_path.read_text())
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (OSError, ValueError) as exc:
        raise EvalInputError(f"{path}: unreadable prediction record ({exc})") from exc
    predictions = {}
    for method in info.get("methods", []):
        try:
            own = {key[len(method) + 1:]: value for key, value in arrays.items() if key.startswith(f"{method}/")}
            predictions[method] = _frames_of(path, method, own)
        except KeyError as exc:
            raise EvalInputError(f"{path}: method {method!r} lacks array {exc}") from exc
    return predictions, info


def _frames_of(path: Path, method: str, arrays: dict[str, np.ndarray]) -> dict[str, EvalFrame]:
    counts = arrays["counts"]
    if len(arrays["names"]) != int(counts.sum()) or len(arrays["frame_ids"]) != len(counts):
        raise EvalInputError(f"{path}: method {method!r}: object counts do not match its arrays")
    ends = np.cumsum(counts)
    frames = {}
    for frame_id, start, end in zip(arrays["frame_ids"], ends - counts, ends):
        frame_id = str(frame_id)
        frames[frame_id] = EvalFrame(
            frame_id=frame_id, source=f"{path}#{method}/{frame_id}",
            names=[str(n) for n in arrays["names"][start:end]],
            **{key: arrays[key][start:end].astype(np.int64 if key == "occluded" else np.float64)
               for key in OBJECT_ARRAYS})
    return frames
