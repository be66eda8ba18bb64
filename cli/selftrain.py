"""The multi-round self-training loop (paper Sec. 3.2, STAC-style), as a sequence of library calls.

Each output below is one step: the library function behind the command named next to
it, called with the matching part of :class:`SelfTrainConfig`::

    backgrounds/labeled        extract_backgrounds(L)          ssdg extract-bg (masked by the labels)
    labeled-masked             segment_shards(L, backgrounds/labeled)        ssdg segment
    round-0/teacher            train(labeled-masked, teacher)  sgv3d train   (the first teacher)
    round-k/predictions        predict_pseudo_labels(teacher, U)  sgv3d predict --format kitti --fine-classes
    round-k/pseudo             pseudo_label_shards(U, predictions)           ssdg pseudo-label
    round-1/background-boxes   pseudo_label_shards(U, predictions, background_t_conf)  (a looser threshold)
    backgrounds/unlabeled      extract_backgrounds(background-boxes)  (round 1 only)
    round-k/pseudo-masked      segment_shards(pseudo, backgrounds/unlabeled)
    round-k/rectified          rectify_shards([labeled-masked, pseudo-masked], backgrounds/unlabeled)
                                   (--height-mode ray: every labelled camera feeds the new one; own
                                   cameras included: pseudo instances stay where they were seen)
    round-k/composed           compose_shards(rectified, backgrounds/unlabeled)  ssdg compose
    round-k/student            train(labeled-masked + composed, student)     (the next teacher;
                                   student_init="teacher" starts it from the teacher's weights)
    round-k/eval.json          evaluate(V, val-predictions)    sgv3d eval    (every model, round 0 too)

The student learns the new camera from composed images only: clean backgrounds with
every pasted instance labelled (rectified labelled ones and the teacher's confident
pseudo-labelled ones). The pseudo-labelled frames themselves hold every road user the
teacher missed, unlabelled, which teaches the student that the new camera's road users
are background; ``pseudo_frames=True`` adds them anyway (STAC-style).

The BSM learns from instance masks, so every training set is segmented first.
Every artefact lives under ``DIR``; each step is skipped when it finished before
(``<output>.done``, see :mod:`sgv3d_cli.steps`), a step interrupted halfway resumes, and a
step whose arguments or inputs changed runs again (with every step after it).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2

from sgv3d_cli.predictions import PredictConfig, predict_rows
from sgv3d_cli.sgv3d_eval import result_document
from sgv3d_cli.steps import Steps
from sgv3d_cli.viz import EVAL_CLASSES, draw_ap_per_round
from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.evaluation import evaluate, load_frames
from sgv3d_data.jobs import JobOptions
from sgv3d_data.pipeline.background import BackgroundConfig
from sgv3d_data.pipeline.background_step import extract_backgrounds
from sgv3d_data.pipeline.compose import ComposeConfig
from sgv3d_data.pipeline.compose_step import compose_shards
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig
from sgv3d_data.pipeline.pseudo_label_step import pseudo_label_shards
from sgv3d_data.pipeline.rectify import RectifyConfig
from sgv3d_data.pipeline.rectify_step import rectify_shards
from sgv3d_data.pipeline.segment_step import SegmentConfig, segment_shards
from sgv3d_det.config import DetectorConfig, without_pose_augment
from sgv3d_det.model import pretrained
from sgv3d_det.model.pretrained import with_backbone_weights
from sgv3d_det.presets import PRESETS, tiny
from sgv3d_det.train.loop import initialised_from, train, with_step_budget

#: Score threshold of the predictions the loop writes (that of ``sgv3d predict``).
PREDICTION_SCORE_THRESHOLD = 0.1
#: Files that say a folder is the output of this loop (what ``--overwrite`` may replace).
LOOP_MARKERS = ("steps.log", "config.json")


@dataclass(frozen=True)
class SelfTrainConfig:
    """Parameters of the loop: one typed config per step.

    Attributes:
        rounds: student rounds after the teacher (round 0).
        teacher: detector and training config of the teacher (round 0).
        student: detector and training config of every student; its set is larger
            (labelled + composed), so fewer epochs give it as many steps as the teacher.
        pseudo_label: pseudo-label threshold (paper T_conf).
        background_t_conf: teacher detections scoring above this are left out of the new
            camera's background median (and filled where never free). Lower than T_conf on
            purpose: a missed road user stays in every composed image as unlabelled
            background, a false box only removes a few frames from a pixel's median.
        background: background extraction (labelled and new cameras).
        segment: mask maker for every training set and the pasted instances.
        rectify: rectification into the new cameras: ``height_mode="ray"`` (measured better on
            the synthetic world, docs/ssdg.md: every labelled camera feeds the new one; ``shift``
            only sources within ``max_height_diff`` metres); own cameras included.
        compose: composition (paper T_iou, images per new-camera background and round).
        seed: seed of every SSDG step.
        pseudo_frames: also train each student on the pseudo-labelled frames themselves.
        student_init: ``"imagenet"``: every student starts from the preset's initialisation (the
            paper's self-training); ``"teacher"``: from its teacher's weights (fine-tuning).
        student_steps: None: every student trains ``student.train.epochs``; else about this many
            steps, the epochs set from the size of its training set once that is composed
            (:func:`~sgv3d_det.train.loop.with_step_budget`).
        score_threshold: the predictions of every model (for the pseudo-labels and on the
            validation set) keep boxes scoring above this (``sgv3d predict --score-threshold``).
        workers: local worker processes of every SSDG step.
        device: torch device of training and prediction (None: CUDA when available).
    """

    rounds: int = 5
    teacher: DetectorConfig = field(default_factory=tiny)
    student: DetectorConfig = field(default_factory=tiny)
    pseudo_label: PseudoLabelConfig = field(default_factory=PseudoLabelConfig)
    background_t_conf: float = 0.3
    background: BackgroundConfig = field(default_factory=BackgroundConfig)
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    rectify: RectifyConfig = field(default_factory=lambda: RectifyConfig(include_own_camera=True))
    compose: ComposeConfig = field(default_factory=ComposeConfig)
    seed: int = 0
    pseudo_frames: bool = False
    student_init: str = "imagenet"
    student_steps: int | None = None
    score_threshold: float = PREDICTION_SCORE_THRESHOLD
    workers: int = 1
    device: str | None = None

    def __post_init__(self):
        if self.student_init not in STUDENT_INITS:
            raise ValueError(f"student_init must be one of {STUDENT_INITS}, got {self.student_init!r}")


#: Where each student's weights start (:attr:`SelfTrainConfig.student_init`).
STUDENT_INITS = ("imagenet", "teacher")


def detector_config(preset: str, *, epochs: int | None = None, seed: int | None = 0, bsm: bool = True,
                    t_fg: float | None = None, backbone_weights=None, from_scratch: bool = False,
                    pose_aug: bool = True, bsm_rule: str = "predicted", batch_size: int | None = None,
                    lr: float | None = None) -> DetectorConfig:
    """The preset's config with the loop's overrides; ``t_fg`` and ``bsm_rule`` apply only with
    the BSM; ``backbone_weights`` / ``from_scratch`` as ``sgv3d train --backbone-weights /
    --from-scratch``; ``pose_aug=False`` switches the camera-pose augmentation (and its
    brightness shift) off; ``epochs`` / ``seed`` / ``batch_size`` / ``lr`` None keep the preset's. ``sgv3d train`` and
    ``sgv3d selftrain`` both build their models with it.

    >>> cfg = detector_config("tiny", epochs=3, bsm=False, t_fg=0.4)
    >>> cfg.train.epochs, cfg.bsm.enabled, cfg.bsm.fg_threshold == detector_config("tiny").bsm.fg_threshold
    (3, False, True)
    """
    cfg = PRESETS[preset]()
    overrides = {k: v for k, v in dict(epochs=epochs, seed=seed, batch_size=batch_size, lr=lr).items()
                 if v is not None}
    cfg = replace(cfg, train=replace(cfg.train, **overrides))
    if backbone_weights is not None:
        cfg = with_backbone_weights(cfg, backbone_weights)
    if from_scratch:
        cfg = pretrained.from_scratch(cfg)
    if not pose_aug:
        cfg = without_pose_augment(cfg)
    if not bsm:
        return replace(cfg, bsm=replace(cfg.bsm, enabled=False))
    return replace(cfg, bsm=replace(cfg.bsm, rule=bsm_rule,
                                    **({} if t_fg is None else {"fg_threshold": t_fg})))


def selftrain_config(*, rounds: int = 5, preset: str = "tiny", epochs: int | None = None,
                     student_epochs: int | None = None, t_conf: float = PseudoLabelConfig().t_conf,
                     background_t_conf: float = SelfTrainConfig.background_t_conf,
                     t_iou: float = ComposeConfig().t_iou, placement: str = ComposeConfig().placement,
                     shadow: str = ComposeConfig().shadow,
                     segmenter: str = "bgdiff", height_mode: str = RectifyConfig().height_mode,
                     max_height_diff: float = RectifyConfig().max_height_diff,
                     images_per_background: int = ComposeConfig().images_per_background,
                     seed: int = 0, bsm: bool = True, pseudo_frames: bool = False, t_fg: float | None = None,
                     workers: int = 1, device: str | None = None, backbone_weights=None,
                     from_scratch: bool = False, pose_aug: bool = True, bsm_rule: str = "predicted",
                     student_init: str = "imagenet", batch_size: int | None = None, lr: float | None = None,
                     sources_per_image: int = ComposeConfig().sources_per_image,
                     score_threshold: float = PREDICTION_SCORE_THRESHOLD,
                     student_steps: int | None = None) -> SelfTrainConfig:
    """A :class:`SelfTrainConfig` from the loop's command-line knobs (``sgv3d selftrain``).

    ``epochs`` (None: the preset's) trains the teacher, ``student_epochs`` (None: as
    ``epochs``) each student unless ``student_steps`` gives its budget in steps;
    ``bsm=False`` trains the BEVHeight baseline; ``batch_size`` and
    ``lr`` (None: the preset's) apply to every model.
    """
    def model(n_epochs):
        return detector_config(preset, epochs=n_epochs, seed=seed, bsm=bsm, t_fg=t_fg,
                               backbone_weights=backbone_weights, from_scratch=from_scratch,
                               pose_aug=pose_aug, bsm_rule=bsm_rule, batch_size=batch_size, lr=lr)

    return SelfTrainConfig(
        rounds=rounds,
        teacher=model(epochs),
        student=model(epochs if student_epochs is None else student_epochs),
        pseudo_label=PseudoLabelConfig(t_conf=t_conf),
        background_t_conf=background_t_conf,
        segment=SegmentConfig(segmenter=segmenter),
        rectify=RectifyConfig(height_mode=height_mode, max_height_diff=max_height_diff, include_own_camera=True),
        compose=ComposeConfig(t_iou=t_iou, images_per_background=images_per_background,
                              sources_per_image=sources_per_image, placement=placement,
                              shadow=shadow),
        score_threshold=score_threshold,
        seed=seed,
        pseudo_frames=pseudo_frames,
        student_init=student_init,
        student_steps=student_steps,
        workers=workers,
        device=device,
    )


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


def predict_kitti(checkpoint: Path, shards: Path, out: Path, device: str | None = None, *,
                  fine_classes: bool = False, score_threshold: float = PREDICTION_SCORE_THRESHOLD) -> int:
    """KITTI label files (``sgv3d predict --format kitti``) of ``checkpoint`` for every row of ``shards``.

    The loop's one call into prediction, the library function behind the command
    (:func:`sgv3d_cli.predictions.predict_rows`): an interrupted step resumes.
    ``fine_classes`` writes canonical names (van, truck, bus stay what they are: the
    pseudo-labels, composed images and their BSM classes keep them) instead of evaluation
    classes. Returns the job's exit code (1 when rows were rejected).
    """
    config = PredictConfig(model=str(checkpoint), format="kitti", score_threshold=score_threshold,
                           device=device, fine_classes=fine_classes)
    result, _ = predict_rows(shards, out, config, JobOptions(progress=False))
    return result.exit_code


def predict_pseudo_labels(checkpoint: Path, unlabeled: Path, out: Path, device: str | None = None,
                          score_threshold: float = PREDICTION_SCORE_THRESHOLD) -> int:
    """The teacher's predictions on the new camera, for the pseudo-labels: with fine classes, so
    vans, trucks and buses stay what they are in the pseudo-labels, the composed images and
    their BSM classes (predictions on the validation set keep the evaluation classes)."""
    return predict_kitti(checkpoint, unlabeled, out, device, fine_classes=True, score_threshold=score_threshold)


def evaluate_to_file(gt: Path, pred: Path, out_json: Path) -> int:
    """Score ``pred`` against ``gt`` (``sgv3d eval`` defaults) into ``out_json``; returns 0."""
    result = evaluate(load_frames(gt, predictions=False), load_frames(pred, predictions=True))
    write_text_atomic(out_json, result_document(result, gt, pred))
    return 0


def train_step(sources: list, run: Path, config: DetectorConfig, device: str | None):
    """A step call training ``config`` on ``sources`` into ``run``; continues an interrupted run."""
    def call(resuming: bool) -> int:
        resume = resuming and checkpoint_of(run).exists()
        result = train([str(s) for s in sources], run, config, resume=resume, overwrite=resuming and not resume,
                       progress=False, device=device)
        return 0 if result.loss == result.loss and abs(result.loss) != float("inf") else 1

    return call


def evaluate_model(steps: Steps, run: Path, val: Path | None, out_dir: Path, device: str | None,
                   score_threshold: float = PREDICTION_SCORE_THRESHOLD) -> dict:
    """Predict ``val`` with ``run``'s checkpoint and score it; returns ``{class: AP3D}`` ({} without ``val``:
    a user's own camera has no labels to score on)."""
    if val is None:
        return {}
    pred, eval_json = out_dir / "val-predictions", out_dir / "eval.json"
    steps.run("predict val", pred, lambda _: predict_kitti(checkpoint_of(run), val, pred, device,
                                                           score_threshold=score_threshold),
              {"score_threshold": score_threshold}, inputs=[run, val])
    steps.run("eval", eval_json, lambda _: evaluate_to_file(val, pred, eval_json), inputs=[val, pred])
    return read_ap(eval_json)


def self_train(labeled: Path, unlabeled: Path, val: Path | None, out: Path, config: SelfTrainConfig,
               quiet: bool = False) -> list[dict]:
    """Run (or resume) the loop; returns one ``{"round", "model", class: AP3D...}`` per round.

    Raises StepFailed when a step cannot run on its input (see ``OUT/steps.log``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "config.json", json.dumps(asdict(config), indent=2, default=str) + "\n")
    steps = Steps(out / "steps.log", quiet)
    jobs = JobOptions(seed=config.seed, workers=config.workers, progress=False)
    segmenter = config.segment.create()

    def ssdg(part) -> dict:  # what an SSDG step's output depends on besides its inputs
        return {"seed": config.seed, "config": part}

    def extract_bg(shards, bg):
        steps.run("extract-bg", bg, lambda _: extract_backgrounds(shards, bg, config.background, jobs).exit_code,
                  ssdg(config.background), inputs=[shards])

    def segment(shards, bg, masked):
        steps.run("segment", masked, lambda _: segment_shards(shards, masked, segmenter, jobs, bg).exit_code,
                  ssdg(config.segment), inputs=[shards, bg])

    bg_labeled, masked = out / "backgrounds" / "labeled", out / "labeled-masked"
    bg_labeled.parent.mkdir(exist_ok=True)
    extract_bg(labeled, bg_labeled)
    segment(labeled, bg_labeled, masked)
    teacher = out / "round-0" / "teacher"
    teacher.parent.mkdir(exist_ok=True)
    steps.run("train teacher", teacher, train_step([masked], teacher, config.teacher, config.device),
              config.teacher, inputs=[masked])
    table = [{"round": 0, "model": "teacher", **evaluate_model(steps, teacher, val, teacher.parent, config.device,
                                                               config.score_threshold)}]
    bg_new = out / "backgrounds" / "unlabeled"
    for k in range(1, config.rounds + 1):
        rd = out / f"round-{k}"
        rd.mkdir(exist_ok=True)
        pred, pseudo, pseudo_masked = rd / "predictions", rd / "pseudo", rd / "pseudo-masked"
        steps.run("predict", pred, lambda _: predict_pseudo_labels(checkpoint_of(teacher), unlabeled, pred,
                                                                   config.device, config.score_threshold),
                  {"score_threshold": config.score_threshold}, inputs=[teacher, unlabeled])
        steps.run("pseudo-label", pseudo, lambda _: pseudo_label_shards(unlabeled, pred, pseudo, config.pseudo_label,
                                                                        jobs)[0].exit_code,
                  ssdg(config.pseudo_label), inputs=[unlabeled, pred])
        if k == 1:  # the new camera's background is made once, from the first teacher's detections
            boxes = rd / "background-boxes"
            boxes_config = PseudoLabelConfig(t_conf=config.background_t_conf)
            steps.run("background boxes", boxes, lambda _: pseudo_label_shards(
                unlabeled, pred, boxes, boxes_config, jobs)[0].exit_code, ssdg(boxes_config), inputs=[unlabeled, pred])
            extract_bg(boxes, bg_new)
        segment(pseudo, bg_new, pseudo_masked)
        rectified, composed = rd / "rectified", rd / "composed"
        steps.run("rectify", rectified, lambda _: rectify_shards([masked, pseudo_masked], bg_new, rectified,
                                                                 config.rectify, jobs)[0].exit_code,
                  ssdg(config.rectify), inputs=[masked, pseudo_masked, bg_new])
        steps.run("compose", composed, lambda _: compose_shards(rectified, bg_new, composed, config.compose,
                                                                jobs)[0].exit_code,
                  ssdg(config.compose), inputs=[rectified, bg_new])
        student = rd / "student"
        student_config = (initialised_from(config.student, checkpoint_of(teacher))
                          if config.student_init == "teacher" else config.student)
        sources = student_sources(masked, composed, pseudo_masked, config)
        if config.student_steps is not None:
            student_config = with_step_budget(student_config, config.student_steps, sources)
        steps.run("train student", student, train_step(sources, student, student_config, config.device),
                  config.student if config.student_steps is None else student_config,
                  inputs=[*sources, *([teacher] if config.student_init == "teacher" else [])])
        table.append({"round": k, "model": "student", **evaluate_model(steps, student, val, rd, config.device,
                                                                       config.score_threshold)})
        teacher = student
    steps.drop_later_steps()  # rounds of an earlier run with a higher --rounds: config.json no longer has them
    if val is not None:  # without a validation set there is nothing to plot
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
