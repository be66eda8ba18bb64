"""The multi-round self-training loop (paper Sec. 3.2, STAC-style), built from the CLI steps.

::

    backgrounds/labeled        ssdg extract-bg L      (masked by the labels)
    labeled-masked             ssdg segment L --backgrounds backgrounds/labeled
    round-0/teacher            sgv3d train labeled-masked            (the first teacher)
    round-k/predictions        sgv3d predict teacher U --format kitti --fine-classes
    round-k/pseudo             ssdg pseudo-label U predictions --t-conf
    backgrounds/unlabeled      ssdg extract-bg pseudo (masked by pseudo boxes; round 1 only)
    round-k/pseudo-masked      ssdg segment pseudo --backgrounds backgrounds/unlabeled
    round-k/rectified          ssdg rectify labeled-masked pseudo-masked backgrounds/unlabeled
                                   --include-own-camera --height-mode ray  (pseudo instances stay
                                   where they were seen; every labelled camera feeds the new one)
    round-k/composed           ssdg compose rectified backgrounds/unlabeled --t-iou
    round-k/student            sgv3d train labeled-masked composed   (the next teacher)
    round-k/eval.json          sgv3d eval V                          (every model, round 0 too)

The student learns the new camera from composed images only: clean backgrounds with
every pasted instance labelled (rectified labelled ones and the teacher's confident
pseudo-labelled ones). The pseudo-labelled frames themselves hold every road user the
teacher missed, unlabelled, which teaches the student that the new camera's road users
are background; ``pseudo_frames=True`` adds them anyway (STAC-style).

The BSM learns from instance masks, so every training set is segmented first.
Every artefact lives under ``DIR``; each step is skipped when it finished before.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np

from sgv3d_cli.steps import run_step

EVAL_CLASSES = ("Car", "Pedestrian", "Cyclist")
RESUME, OVERWRITE = ("--resume",), ("--overwrite",)


@dataclass(frozen=True)
class SelfTrainConfig:
    """Parameters of the loop.

    Attributes:
        rounds: student rounds after the teacher (round 0).
        preset: detector preset of every model.
        epochs: training epochs of the teacher (None: the preset's default).
        student_epochs: training epochs of each student (None: as ``epochs``); a student's
            set is larger (labelled + composed), so fewer epochs give it as many steps as
            the teacher.
        t_conf: pseudo-label confidence threshold (paper T_conf).
        t_iou: compose 2D-IoU gate (paper T_iou).
        segmenter: mask maker for the pasted instances.
        height_mode: how rectify moves objects into a new camera: "ray" (measured better on the
            synthetic world, docs/ssdg.md; every labelled camera feeds the new one) or "shift" (Eq. 11).
        max_height_diff: with "shift", largest |H_bg - H_src| (m) of a source rectified into a new camera.
        images_per_background: composed images per new-camera background and round.
        seed: seed of every step.
        bsm: train with the background-suppression module (off = the BEVHeight baseline).
        pseudo_frames: also train each student on the pseudo-labelled frames themselves.
        t_fg: BSM foreground threshold of every model (paper T_fg; None: the preset's).
    """

    rounds: int = 5
    preset: str = "tiny"
    epochs: int | None = None
    student_epochs: int | None = None
    t_conf: float = 0.7
    t_iou: float = 0.25
    segmenter: str = "bgdiff"
    height_mode: str = "ray"
    max_height_diff: float = 0.5
    images_per_background: int = 40
    seed: int = 0
    bsm: bool = True
    pseudo_frames: bool = False
    t_fg: float | None = None


def train_arguments(sources, out: Path, config: SelfTrainConfig, epochs: int | None) -> list:
    args = ["train", *sources, "--out", out, "--preset", config.preset, "--seed", config.seed, "--quiet"]
    if epochs is not None:
        args += ["--epochs", epochs]
    if not config.bsm:
        args.append("--no-bsm")
    elif config.t_fg is not None:
        args += ["--fg-threshold", config.t_fg]
    return args


def predict_arguments(checkpoint: Path, unlabeled: Path, out: Path, config: SelfTrainConfig) -> list:
    """``sgv3d predict`` of the teacher on the new camera: KITTI files with fine classes (van, truck,
    bus stay what they are in the pseudo-labels, the composed images and their BSM classes)."""
    return ["predict", checkpoint, unlabeled, out, "--format", "kitti", "--fine-classes", "--quiet"]


def student_sources(labeled_masked: Path, composed: Path, pseudo_masked: Path, config: SelfTrainConfig) -> list:
    """The shard sets a student trains on: labelled + composed (+ pseudo-labelled frames)."""
    return [labeled_masked, composed, *([pseudo_masked] if config.pseudo_frames else [])]


def checkpoint_of(run: Path) -> Path:
    """The final checkpoint of a training run."""
    return Path(run) / "checkpoints" / "last.pt"


def read_ap(eval_json: Path, metric: str = "AP3D", thresholds: str = "loose", difficulty: str = "moderate") -> dict:
    """``{class: AP}`` from an ``sgv3d eval --out`` file."""
    result = json.loads(Path(eval_json).read_text())
    return {c: float(result[metric][c][thresholds][difficulty]) for c in EVAL_CLASSES if c in result[metric]}


def evaluate_model(sgv3d, run: Path, val: Path, out_dir: Path, log: Path, quiet: bool) -> dict:
    """Predict ``val`` with ``run``'s checkpoint and score it; returns ``{class: AP3D}``."""
    pred = out_dir / "val-predictions"
    run_step(sgv3d, ["predict", checkpoint_of(run), val, pred, "--format", "kitti", "--quiet"], pred, log, quiet,
             OVERWRITE)
    eval_json = out_dir / "eval.json"
    run_step(sgv3d, ["eval", "--gt", val, "--pred", pred, "--out", eval_json], eval_json, log, quiet)
    return read_ap(eval_json)


def self_train(labeled: Path, unlabeled: Path, val: Path, out: Path, config: SelfTrainConfig,
               quiet: bool = False) -> list[dict]:
    """Run (or resume) the loop; returns one ``{"round", "model", class: AP3D...}`` per round."""
    # Imported here: the `sgv3d` group registers the selftrain command, which imports this module.
    from sgv3d_cli.sgv3d import sgv3d
    from sgv3d_cli.ssdg import ssdg

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(asdict(config), indent=2) + "\n")
    log = out / "steps.log"
    seed = ["--seed", config.seed]
    bg_labeled, masked = out / "backgrounds" / "labeled", out / "labeled-masked"
    bg_labeled.parent.mkdir(exist_ok=True)
    segment = ["--segmenter", config.segmenter, "--quiet"]
    run_step(ssdg, ["extract-bg", labeled, bg_labeled, "--quiet"], bg_labeled, log, quiet)
    run_step(ssdg, ["segment", labeled, masked, "--backgrounds", bg_labeled, *segment], masked, log, quiet)
    teacher = out / "round-0" / "teacher"
    teacher.parent.mkdir(exist_ok=True)
    run_step(sgv3d, train_arguments([masked], teacher, config, config.epochs), teacher, log, quiet, RESUME)
    table = [{"round": 0, "model": "teacher", **evaluate_model(sgv3d, teacher, val, teacher.parent, log, quiet)}]
    bg_new = out / "backgrounds" / "unlabeled"
    for k in range(1, config.rounds + 1):
        rd = out / f"round-{k}"
        rd.mkdir(exist_ok=True)
        pred, pseudo, pseudo_masked = rd / "predictions", rd / "pseudo", rd / "pseudo-masked"
        run_step(sgv3d, predict_arguments(checkpoint_of(teacher), unlabeled, pred, config), pred, log, quiet,
                 OVERWRITE)
        run_step(ssdg, ["pseudo-label", unlabeled, pred, pseudo, "--t-conf", config.t_conf, "--quiet"],
                 pseudo, log, quiet)
        run_step(ssdg, ["extract-bg", pseudo, bg_new, "--quiet"], bg_new, log, quiet)
        run_step(ssdg, ["segment", pseudo, pseudo_masked, "--backgrounds", bg_new, *segment], pseudo_masked, log,
                 quiet)
        rectified, composed = rd / "rectified", rd / "composed"
        run_step(ssdg, ["rectify", masked, pseudo_masked, bg_new, rectified, "--include-own-camera",
                        "--height-mode", config.height_mode, "--max-height-diff", config.max_height_diff,
                        "--quiet", *seed], rectified, log, quiet)
        run_step(ssdg, ["compose", rectified, bg_new, composed, "--t-iou", config.t_iou,
                        "--images-per-background", config.images_per_background, "--quiet", *seed],
                 composed, log, quiet)
        student = rd / "student"
        student_epochs = config.epochs if config.student_epochs is None else config.student_epochs
        run_step(sgv3d, train_arguments(student_sources(masked, composed, pseudo_masked, config), student, config,
                                    student_epochs), student, log, quiet, RESUME)
        table.append({"round": k, "model": "student", **evaluate_model(sgv3d, student, val, rd, log, quiet)})
        teacher = student
    (out / "ap_per_round.json").write_text(json.dumps(table, indent=2) + "\n")
    cv2.imwrite(str(out / "ap_per_round.png"), draw_ap_per_round(table))
    return table


def format_ap_table(table: list[dict]) -> str:
    """A terminal table: one line per round, AP3D|R40 moderate (loose IoU) per class."""
    head = f"{'round':>5}  {'model':<8}" + "".join(f"{c:>12}" for c in EVAL_CLASSES)
    lines = [head, "-" * len(head)]
    for row in table:
        lines.append(f"{row['round']:>5}  {row['model']:<8}" + "".join(f"{row.get(c, float('nan')):12.2f}"
                                                                       for c in EVAL_CLASSES))
    return "\n".join(lines)


def draw_ap_per_round(table: list[dict], size=(720, 420)) -> np.ndarray:
    """(H, W, 3) BGR line chart of AP3D per round and class (linear axes, 0-100)."""
    w, h = size
    left, right, top, bottom = 60, 150, 30, 50
    img = np.full((h, w, 3), 255, np.uint8)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), (0, 0, 0), 1)
    rounds = [r["round"] for r in table]
    span = max(max(rounds), 1)

    def px(k, ap):
        return (int(left + k / span * (w - left - right)), int(h - bottom - ap / 100 * (h - top - bottom)))

    for ap in range(0, 101, 20):
        _, y = px(0, ap)
        cv2.line(img, (left - 4, y), (w - right, y), (225, 225, 225), 1)
        cv2.putText(img, str(ap), (20, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for k in rounds:
        x, _ = px(k, 0)
        cv2.putText(img, str(k), (x - 4, h - bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "round (0 = teacher)", (w // 2 - 90, h - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                cv2.LINE_AA)
    cv2.putText(img, "AP3D|R40 moderate, loose IoU", (left, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                cv2.LINE_AA)
    colours = {"Car": (40, 40, 200), "Pedestrian": (40, 160, 40), "Cyclist": (200, 90, 30)}
    for n, cls in enumerate(EVAL_CLASSES):
        pts = [px(r["round"], r[cls]) for r in table if np.isfinite(r.get(cls, np.nan))]
        for p in pts:
            cv2.circle(img, p, 4, colours[cls], -1, cv2.LINE_AA)
        if len(pts) > 1:
            cv2.polylines(img, [np.array(pts, np.int32)], False, colours[cls], 2, cv2.LINE_AA)
        cv2.putText(img, cls, (w - right + 12, top + 20 + 22 * n), cv2.FONT_HERSHEY_SIMPLEX, 0.55, colours[cls], 1,
                    cv2.LINE_AA)
    return img
