"""``sgv3d export-onnx``: a trained detector as one ONNX file that serves every camera.

1. The model is copied to the CPU in eval mode, at the requested input size.
2. :class:`~sgv3d_det.export.graph.DetectorGraph` is exported with torch's ONNX exporter
   (``torch.onnx.export(dynamo=True)``, which needs onnxscript), batch dimension dynamic,
   height and width fixed.
3. The metadata (``METADATA_*`` keys) carries the format tag, the class names, the
   input size, the score threshold, the head's decoding settings (``HeadConfig``) and
   its BEV grid (``BevGrid``), and the result of step 4.
4. The export checks itself: onnxruntime and PyTorch run a batch of two random cameras
   (:func:`random_camera`) and random images; each output's largest difference must be
   within ``atol + rtol * max |torch output|``. Only then is the file renamed into place; otherwise
   ExportCheckError and no file. The check's session runs on one thread: onnxruntime's
   multi-threaded scatter-add (the voxel pooling) sums in a varying order: for the test
   suite's tiny model (48 height bins) the check's largest heatmap difference ranged from
   0.0002 to 0.04 over repeated runs of the same export, beyond the tolerance in half of
   them; on one thread the session repeats itself exactly.
"""
from __future__ import annotations

import copy
import json
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from sgv3d_det import __version__
from sgv3d_det.config import ImageSize
from sgv3d_det.export.extra import require
from sgv3d_det.export.graph import INPUT_NAMES, OUTPUT_NAMES, DetectorGraph

ONNX_FORMAT = "sgv3d_det.onnx/1"
DEFAULT_OPSET = 20
MIN_OPSET = 18  # the oldest opset torch's dynamo exporter writes
METADATA_FORMAT = "sgv3d.format"
METADATA_HEAD = "sgv3d.head"
METADATA_BEV = "sgv3d.bev"
METADATA_CLASSES = "sgv3d.classes"
METADATA_IMAGE_SIZE = "sgv3d.image_size"
METADATA_SCORE_THRESHOLD = "sgv3d.score_threshold"
METADATA_CHECK = "sgv3d.export_check"
DEFAULT_TOLERANCE = (1e-3, 1e-3)  # (atol, rtol): max |diff| <= atol + rtol * max |output|, per output
#: What :func:`export_onnx` reports to ``on_stage``, in order.
EXPORT_STAGES = ("1/3 tracing and exporting the graph", "2/3 checking onnxruntime against PyTorch",
                 "3/3 writing the file")


def is_sgv3d_onnx(path) -> bool:
    """True when ``path`` is an ONNX file this module wrote (its ``sgv3d.format`` metadata is
    :data:`ONNX_FORMAT`): what ``sgv3d export-onnx --overwrite`` may replace. Reads the file's
    metadata with ``onnx`` (the ``[onnx]`` extra); False for anything it cannot parse."""
    onnx, = require("onnx", purpose="sgv3d export-onnx")
    try:
        proto = onnx.load(str(path), load_external_data=False)
    except Exception:  # noqa: BLE001 - any parse failure means "not our file"
        return False
    return any(p.key == METADATA_FORMAT and p.value == ONNX_FORMAT for p in proto.metadata_props)


class ExportSettingsError(ValueError):
    """An input size or opset the export cannot use."""


class ExportCheckError(RuntimeError):
    """onnxruntime's outputs differ from PyTorch's beyond the tolerance."""


@dataclass(frozen=True)
class ExportReport:
    """What ``export_onnx`` wrote and measured.

    Attributes:
        path: the ONNX file.
        image_size: input size ``HxW`` of the graph.
        opset: ONNX opset.
        bytes: file size.
        max_abs_diff: largest |onnxruntime - PyTorch| per output on the check batch.
        atol, rtol: the tolerance the check applied.
        seconds: export and check time.
    """

    path: str
    image_size: str
    opset: int
    bytes: int
    max_abs_diff: dict
    atol: float
    rtol: float
    seconds: float


def size_text(size: ImageSize) -> str:
    """``"352x640"`` (height x width), as ``--image-size`` takes it."""
    return f"{size.height}x{size.width}"


def random_camera(rng: np.random.Generator, size: ImageSize) -> tuple[np.ndarray, np.ndarray]:
    """K (3, 3) and cam_from_ground (4, 4) of a random roadside camera for an image of ``size``.

    Height 4-9 m, pitch 8-20 deg down, roll -3..3 deg, focal 0.6-1.4 x width, principal
    point within 5 % of the centre. Frames (see ``docs/conventions.md``): G x forward, y
    left, z up; C OpenCV. With pitch p the optical axis in G is (cos p, 0, -sin p), the
    camera's x axis (right) is -y_G rolled about the optical axis by the roll angle.
    """
    h_m = rng.uniform(4.0, 9.0)
    p, r = np.deg2rad(rng.uniform(8.0, 20.0)), np.deg2rad(rng.uniform(-3.0, 3.0))
    z_c = np.array([np.cos(p), 0.0, -np.sin(p)])
    x_level = np.array([0.0, -1.0, 0.0])
    y_level = np.cross(z_c, x_level)
    x_c, y_c = np.cos(r) * x_level + np.sin(r) * y_level, -np.sin(r) * x_level + np.cos(r) * y_level
    rot = np.stack([x_c, y_c, z_c])  # rows: camera axes in G
    T = np.eye(4)
    T[:3, :3] = rot
    T[:3, 3] = -rot @ np.array([0.0, 0.0, h_m])
    f = rng.uniform(0.6, 1.4) * size.width
    cx, cy = ((np.array([size.width, size.height]) - 1) / 2) * (1 + rng.uniform(-0.05, 0.05, 2))
    K = np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
    return K, T


def random_inputs(rng: np.random.Generator, size: ImageSize, batch: int) -> dict[str, np.ndarray]:
    """A batch of random images (uniform in [0, 1]) with :func:`random_camera` calibrations."""
    cams = [random_camera(rng, size) for _ in range(batch)]
    return {"image": rng.random((batch, 3, size.height, size.width), dtype=np.float32),
            "K": np.stack([K for K, _ in cams]).astype(np.float32),
            "cam_from_ground": np.stack([T for _, T in cams]).astype(np.float32)}


def _export_copy(model):
    """The model on the CPU in eval mode, ready for tracing (the trained model is left as it is)."""
    return copy.deepcopy(model).cpu().eval()


def _metadata(model, size: ImageSize, check: dict) -> dict[str, str]:
    head = model.head.config
    return {
        METADATA_FORMAT: ONNX_FORMAT,
        "sgv3d.version": __version__,
        METADATA_CLASSES: json.dumps(list(head.classes)),
        METADATA_IMAGE_SIZE: size_text(size),
        METADATA_SCORE_THRESHOLD: repr(float(head.score_threshold)),
        METADATA_HEAD: json.dumps(asdict(head), sort_keys=True),
        METADATA_BEV: json.dumps(asdict(model.bev), sort_keys=True),
        "sgv3d.inputs": "image (B,3,H,W) float32 RGB in [0,1]; K (B,3,3) float32 intrinsics of that image; "
                        "cam_from_ground (B,4,4) float32, p_C = cam_from_ground @ p_G",
        "sgv3d.outputs": "heatmap (B,num_classes,Nx,Ny) logits; regression (B,8,Nx,Ny); decode with sgv3d_det",
        METADATA_CHECK: json.dumps(check, sort_keys=True),
    }


def compare_outputs(graph: DetectorGraph, session, inputs: dict[str, np.ndarray], atol: float,
                    rtol: float) -> tuple[dict, bool]:
    """Run both on ``inputs``: ``({output: max |diff|}, ok)``.

    ``ok`` when every output's largest difference is within ``atol + rtol * max |torch|``
    of that output: float32 rounding grows with the magnitude of the values, so the bound
    scales with each output's range (a deep randomly initialised backbone has large ones).
    """
    with torch.no_grad():
        expected = [t.numpy() for t in graph(*(torch.from_numpy(inputs[n]) for n in INPUT_NAMES))]
    got = session.run(list(OUTPUT_NAMES), {n: inputs[n] for n in INPUT_NAMES})
    diffs = {name: float(np.abs(g - e).max()) for name, g, e in zip(OUTPUT_NAMES, got, expected)}
    ok = all(diffs[name] <= atol + rtol * float(np.abs(e).max()) for name, e in zip(OUTPUT_NAMES, expected))
    return diffs, ok


def to_onnx_proto(graph: DetectorGraph, example: dict[str, np.ndarray], opset: int):
    """``torch.onnx.export`` (dynamo) of ``graph`` traced on ``example``, batch dimension dynamic -> ModelProto."""
    batch = torch.export.Dim("batch", min=1, max=1024)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = torch.onnx.export(graph, tuple(torch.from_numpy(example[n]) for n in INPUT_NAMES), dynamo=True,
                                    opset_version=opset, input_names=list(INPUT_NAMES),
                                    output_names=list(OUTPUT_NAMES), verbose=False,
                                    dynamic_shapes={n: {0: batch} for n in INPUT_NAMES})
    return program.model_proto


def export_onnx(model, path, *, image_size: ImageSize | None = None, opset: int = DEFAULT_OPSET,
                tolerance: tuple[float, float] = DEFAULT_TOLERANCE, seed: int = 0,
                on_stage: Callable[[str], None] | None = None) -> ExportReport:
    """Export ``model`` (a Detector) to the ONNX file ``path`` and check it (module docstring).

    ``image_size`` defaults to the model's input size; height and width must be
    multiples of 32. ``on_stage`` (if given) is called with the name of each stage as it
    starts (:data:`EXPORT_STAGES`): the progress of a command that takes a minute. Raises OnnxUnavailable without the ``[onnx]`` extra, ExportSettingsError for
    a bad size or opset, ExportCheckError when onnxruntime disagrees with PyTorch.
    """
    onnx, ort, _ = require("onnx", "onnxruntime", "onnxscript", purpose="sgv3d export-onnx")
    size = image_size or ImageSize(*model.input_hw)
    if size.height % 32 or size.width % 32 or min(size.height, size.width) < 32:
        raise ExportSettingsError(f"image size {size_text(size)}: height and width must be positive multiples of 32")
    if opset < MIN_OPSET:
        raise ExportSettingsError(f"opset {opset}: torch's ONNX exporter writes opset {MIN_OPSET} or newer")
    stage = on_stage or (lambda _: None)
    start = time.perf_counter()
    stage(EXPORT_STAGES[0])
    net = _export_copy(model)
    graph = DetectorGraph(net).eval()
    rng = np.random.default_rng(seed)
    example = random_inputs(rng, size, 2)  # batch 2: torch.export would specialise a batch of 1
    proto = to_onnx_proto(graph, example, opset)
    stage(EXPORT_STAGES[1])
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1  # a fixed summation order (module docstring, step 4)
    session = ort.InferenceSession(proto.SerializeToString(), options, providers=["CPUExecutionProvider"])
    atol, rtol = tolerance
    diffs, ok = compare_outputs(graph, session, random_inputs(rng, size, 2), atol, rtol)
    if not ok:
        raise ExportCheckError(f"onnxruntime differs from PyTorch beyond {atol:g} + {rtol:g} * max|x| on random "
                               f"cameras and images (max |diff| {diffs}); {path} was not written")
    check = {"max_abs_diff": diffs, "atol": atol, "rtol": rtol, "cameras": 2, "seed": seed}
    stage(EXPORT_STAGES[2])
    onnx.helper.set_model_props(proto, _metadata(net, size, check))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        onnx.save(proto, str(tmp))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return ExportReport(path=str(path), image_size=size_text(size), opset=opset, bytes=path.stat().st_size,
                        max_abs_diff=diffs, atol=atol, rtol=rtol, seconds=round(time.perf_counter() - start, 2))
