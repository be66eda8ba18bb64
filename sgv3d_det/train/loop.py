"""The training loop behind ``sgv3d train``.

Deterministic by construction: the data order of epoch e is a permutation seeded by
``(seed, e)``, each step takes the next global batch and process r its slice r; the
augmentation of a sample depends on ``(seed, e, index)`` only. So a resumed run repeats
an uninterrupted one exactly (bitwise on CPU), and N processes with batch b match one
process with batch N*b (losses are per-sample means; norms are GroupNorm or frozen BN).
"""
from __future__ import annotations

import json
import math
import shutil
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import torch

from sgv3d_det.config import DetectorConfig
from sgv3d_det.data.dataset import ShardDataset, collate
from sgv3d_det.data.pose_augment import apply_pose_augment
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.model.build import build_detector
from sgv3d_det.model.pretrained import check_backbone_weights, file_sha256
from sgv3d_det.train.checkpoint import (last_checkpoint, load_model_state, read_checkpoint, save_checkpoint,
                                       stored_config)
from sgv3d_det.train.curves import write_loss_png
from sgv3d_det.train.run_record import check_same_data, read_run_record, recorded_config, write_run_record
from sgv3d_det.train.ddp import (DistInfo, barrier, cleanup_distributed, device_for, mean_over_processes,
                                 setup_distributed)


class RunExistsError(FileExistsError):
    """RUN exists and neither ``resume`` nor ``overwrite`` was asked for."""


@dataclass
class TrainResult:
    """Summary of a run: ``run`` directory, final ``step`` and ``epoch``, last total loss,
    wall ``seconds`` of this invocation and training ``images_per_second``. ``loss`` is the
    mean total loss of the last epoch trained; ``finished_before``: a resumed run that had
    already trained all its epochs (nothing was done; ``loss`` is its last epoch's)."""

    run: str
    step: int
    epoch: int
    loss: float
    seconds: float
    images_per_second: float
    finished_before: bool = False


def lr_lambda(total_steps: int, warmup_fraction: float):
    """Linear warm-up then cosine decay to 1 % of the peak, as a LambdaLR factor of the step."""
    warmup = max(1, int(total_steps * warmup_fraction))

    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = min(1.0, (step - warmup) / max(1, total_steps - warmup))
        return 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * progress))

    return factor


def epoch_batches(n: int, epoch: int, seed: int, batch_size: int, world: int, rank: int) -> list[list[int]]:
    """This process's index batches for one epoch (drop-last; at least one step, wrapping)."""
    perm = torch.randperm(n, generator=torch.Generator().manual_seed(seed * 100003 + epoch)).tolist()
    global_batch = batch_size * world
    steps = max(1, n // global_batch)
    return [[perm[(s * global_batch + rank * batch_size + i) % n] for i in range(batch_size)] for s in range(steps)]


def epochs_for_steps(steps: int, images: int, batch_size: int = 1, world_size: int = 1) -> int:
    """Epochs that give a training set of ``images`` about ``steps`` steps (at least one epoch).

    >>> epochs_for_steps(480, 60), epochs_for_steps(480, 20), epochs_for_steps(500, 100, batch_size=2)
    (8, 24, 10)
    """
    steps_per_epoch = max(1, images // (batch_size * world_size))
    return max(1, round(steps / steps_per_epoch))


def with_step_budget(config: DetectorConfig, steps: int, shards) -> DetectorConfig:
    """``config`` with the epochs that give its training set ``shards`` about ``steps`` steps
    (:func:`epochs_for_steps`, one process)."""
    epochs = epochs_for_steps(steps, len(ShardReader(shards)), config.train.batch_size)
    return replace(config, train=replace(config.train, epochs=epochs))


class _Progress:
    """A one-line progress bar on stderr, only when it is a terminal."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = total, enabled and sys.stderr.isatty()

    def update(self, step: int, text: str) -> None:
        if self.enabled:
            done = int(30 * step / max(1, self.total))
            sys.stderr.write(f"\r[{'#' * done}{'.' * (30 - done)}] {step}/{self.total} {text}")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def initialised_from(config: DetectorConfig, checkpoint) -> DetectorConfig:
    """``config`` training from the weights of ``checkpoint`` (a ``last.pt`` of the same preset),
    its sha256 recorded (:attr:`~sgv3d_det.config.TrainConfig.init_from`). Raises CheckpointError
    for a file that is not such a checkpoint."""
    read_checkpoint(checkpoint, preset=config.preset)
    return replace(config, train=replace(config.train, init_from=str(Path(checkpoint).resolve()),
                                         init_from_sha256=file_sha256(checkpoint)))


def _prepare_run(out: Path, resume: bool, overwrite: bool, is_main: bool) -> None:
    if resume:
        if not last_checkpoint(out).is_file():
            raise FileNotFoundError(f"--resume: {last_checkpoint(out)} does not exist")
        return
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise RunExistsError(f"{out} already exists; pass --resume to continue it or --overwrite to replace it")
        if is_main:
            shutil.rmtree(out)
    if is_main:
        out.mkdir(parents=True, exist_ok=True)


def trim_metrics(path: Path, step: int, epoch: int) -> None:
    """Drop the records of ``metrics.jsonl`` written after the checkpoint of ``step`` / ``epoch``
    (the steps an interrupted run made past it, which a resumed run makes again)."""
    if not path.is_file():
        return
    kept = [line for line in path.read_text().splitlines(keepends=True) if line.strip()
            and _before(json.loads(line), step, epoch)]
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("".join(kept))
    tmp.replace(path)


def _before(record: dict, step: int, epoch: int) -> bool:
    if record.get("type") == "epoch":
        return record["epoch"] <= epoch
    return record["step"] <= step


def last_epoch_loss(path: Path) -> float:
    """The loss of the last epoch record in ``metrics.jsonl`` (NaN when there is none)."""
    loss = float("nan")
    if path.is_file():
        for line in path.read_text().splitlines():
            record = json.loads(line) if line.strip() else {}
            if record.get("type") == "epoch":
                loss = record["loss"]
    return loss


def _to(batch: dict, device) -> dict:
    return {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


def train(shards, out, config: DetectorConfig, *, resume: bool = False, overwrite: bool = False,
          progress: bool = True, device: str | None = None, stop_after_epochs: int | None = None) -> TrainResult:
    """Train a detector on shard sets ``shards`` into the run directory ``out``.

    Writes ``out/run.json`` first (config and data, :mod:`~sgv3d_det.train.run_record`),
    ``out/checkpoints/last.pt`` after every epoch, ``out/metrics.jsonl`` (one JSON object
    per step and per epoch; an epoch's loss is the mean over its steps) and
    ``out/loss.png``. With ``resume`` the run's stored config is used (only
    ``train.epochs`` is taken from ``config``); the records past the checkpoint are
    dropped; a run interrupted before its first checkpoint starts again; a run started on
    other data raises RunMismatchError; a run that has trained all its epochs returns at
    once (``finished_before``). ``stop_after_epochs`` ends this invocation early (the run
    can be resumed). A backbone that expects pretrained weights and has none raises
    :class:`~sgv3d_det.model.pretrained.MissingWeightsError` before anything is written.
    """
    out = Path(out)
    record = read_run_record(out) if resume else None
    if record is not None:
        check_same_data(out, record, shards)
        if not last_checkpoint(out).is_file():  # stopped before its first checkpoint: nothing to continue
            stored = recorded_config(record)
            config = replace(stored, train=replace(stored.train, epochs=config.train.epochs))
            resume, overwrite = False, True
    if not resume and not config.train.init_from:
        check_backbone_weights(config.backbone)
    info = setup_distributed()
    try:
        _prepare_run(out, resume, overwrite, info.is_main)
        barrier(info)
        state = None
        if resume:
            state = read_checkpoint(last_checkpoint(out))
            stored = stored_config(state, last_checkpoint(out))
            config = replace(stored, train=replace(stored.train, epochs=config.train.epochs))
            if state["epoch"] >= config.train.epochs:
                return TrainResult(str(out), state["step"], state["epoch"], last_epoch_loss(out / "metrics.jsonl"),
                                   0.0, 0.0, finished_before=True)
            if info.is_main:
                trim_metrics(out / "metrics.jsonl", state["step"], state["epoch"])
        elif info.is_main:
            write_run_record(out, config, shards)
        session = _build(shards, config, state, info, device, source=last_checkpoint(out))
        return _run(session, out, progress, stop_after_epochs)
    finally:
        cleanup_distributed()


@dataclass
class _Session:
    """Everything one training invocation holds: built by :func:`_build`, advanced by
    :func:`_train_step`, saved by :func:`_end_epoch`."""

    config: DetectorConfig
    info: DistInfo
    device: torch.device
    model: torch.nn.Module
    net: torch.nn.Module
    dataset: ShardDataset
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.LambdaLR
    total_steps: int
    step: int
    start_epoch: int
    use_amp: bool


def _build(shards, config: DetectorConfig, state: dict | None, info: DistInfo, device, source=None) -> _Session:
    """Model (from the checkpoint ``state``, read from ``source``, when resuming), data,
    optimiser and schedule."""
    tc = config.train
    dev = device_for(info, device)
    torch.manual_seed(tc.seed)
    # channels_last: 1.20x faster per tiny step on CPU (bench/train_step_layout.py); the same model in another
    # memory layout (convolutions may sum in another order: float rounding differs, nothing else)
    model = build_detector(config=config, load_weights=state is None).to(dev, memory_format=torch.channels_last)
    dataset = ShardDataset(shards, config, train=True, seed=tc.seed)
    steps_per_epoch = len(epoch_batches(len(dataset), 0, tc.seed, tc.batch_size, info.world_size, info.rank))
    total = steps_per_epoch * tc.epochs
    optimizer = torch.optim.AdamW(model.parameters(), lr=tc.peak_lr(info.world_size), weight_decay=tc.weight_decay)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lr_lambda(total, tc.warmup_fraction))
    step, start_epoch = 0, 0
    if state is None and tc.init_from:
        load_model_state(model, read_checkpoint(tc.init_from, preset=config.preset), tc.init_from)
    if state is not None:
        load_model_state(model, state, source)
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        step, start_epoch = state["step"], state["epoch"]
    net = model
    if info.world_size > 1:
        net = torch.nn.parallel.DistributedDataParallel(model, device_ids=[dev.index] if dev.type == "cuda" else None)
    return _Session(config, info, dev, model, net, dataset, optimizer, scheduler, total, step, start_epoch,
                    dev.type == "cuda" and tc.mixed_precision)


def _train_step(s: _Session, batch: dict) -> tuple[dict[str, float], float]:
    """One optimisation step on a collated batch: pose augmentation on the device, forward,
    loss, backward, clipping, AdamW, schedule. Returns the losses averaged over processes
    and the gradient norm."""
    batch = apply_pose_augment(_to(batch, s.device), s.config.augment.pose.brightness_max)
    with torch.autocast(device_type=s.device.type, dtype=torch.bfloat16, enabled=s.use_amp):
        out = s.net(**s.model.training_inputs(batch))
    losses = s.model.loss(out, batch)
    s.optimizer.zero_grad(set_to_none=True)
    losses["total"].backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(s.model.parameters(), s.config.train.grad_clip)
    s.optimizer.step()
    s.scheduler.step()
    s.step += 1
    return mean_over_processes({k: v.detach() for k, v in losses.items()}, s.info), float(grad_norm)


def _end_epoch(s: _Session, out: Path, epoch: int, metrics, epoch_loss: float) -> None:
    """Main process: checkpoint, epoch record (``epoch_loss``: the mean total loss of its
    steps), loss curve; then every process waits."""
    if s.info.is_main:
        save_checkpoint(last_checkpoint(out), s.config, s.model, s.optimizer, s.scheduler, s.step, epoch + 1)
        metrics.write(json.dumps({"type": "epoch", "epoch": epoch + 1, "step": s.step, "loss": epoch_loss}) + "\n")
        metrics.flush()
        write_loss_png(out / "metrics.jsonl", out / "loss.png")
    barrier(s.info)


def _run(s: _Session, out: Path, progress: bool, stop_after_epochs: int | None) -> TrainResult:
    tc, info = s.config.train, s.info
    bar = _Progress(s.total_steps, progress and info.is_main)
    metrics = open(out / "metrics.jsonl", "a") if info.is_main else None
    t0, images, last_loss, epoch = time.perf_counter(), 0, float("nan"), s.start_epoch
    try:
        end_epoch = tc.epochs if stop_after_epochs is None else min(tc.epochs, s.start_epoch + stop_after_epochs)
        for epoch in range(s.start_epoch, end_epoch):
            s.dataset.set_epoch(epoch)
            batches = epoch_batches(len(s.dataset), epoch, tc.seed, tc.batch_size, info.world_size, info.rank)
            loader = torch.utils.data.DataLoader(s.dataset, batch_sampler=batches, collate_fn=collate,
                                                 num_workers=tc.num_workers)
            s.model.train()
            losses = []
            for batch in loader:
                logged, grad_norm = _train_step(s, batch)
                images += len(batch["sample_id"]) * info.world_size
                losses.append(logged["total"])
                if metrics is not None:
                    rec = {"type": "step", "step": s.step, "epoch": epoch, "lr": s.scheduler.get_last_lr()[0],
                           "grad_norm": grad_norm, **{f"loss_{k}": v for k, v in logged.items()}}
                    metrics.write(json.dumps(rec) + "\n")
                bar.update(s.step, f"epoch {epoch + 1}/{tc.epochs} loss {losses[-1]:.3f}")
            last_loss = sum(losses) / len(losses)
            _end_epoch(s, out, epoch, metrics, last_loss)
    finally:
        bar.close()
        if metrics is not None:
            metrics.close()
    seconds = time.perf_counter() - t0
    epoch_done = max(s.start_epoch, epoch + 1) if images else s.start_epoch
    return TrainResult(str(out), s.step, epoch_done, last_loss, seconds, images / seconds if seconds > 0 else 0.0)
