"""Checkpoints: ``RUN/checkpoints/last.pt`` holds everything to resume or predict.

Keys: ``format`` (:data:`CHECKPOINT_FORMAT`), ``version`` (package), ``config`` (resolved,
plain data), ``model``, ``optimizer``, ``scheduler``, ``step``, ``epoch``. Written to a
temporary name and renamed, so a crash never leaves a half-written ``last.pt``.
"""
from __future__ import annotations

import os
import warnings
from pathlib import Path

import torch

from sgv3d_det.errors import InputError
from sgv3d_det import __version__
from sgv3d_det.config import config_from_dict, config_to_dict
from sgv3d_det.model.state_dict import load_strict

CHECKPOINT_FORMAT = "sgv3d_det.checkpoint/1"


class CheckpointError(InputError):
    """A file that is not a usable detector checkpoint for the request."""


def last_checkpoint(run) -> Path:
    """``RUN/checkpoints/last.pt``: the checkpoint training writes after every epoch."""
    return Path(run) / "checkpoints" / "last.pt"


def save_checkpoint(path, config, model, optimizer, scheduler, step: int, epoch: int) -> None:
    """Atomically write a checkpoint of ``model`` (unwrapped, built from ``config``) and its
    training state."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {"format": CHECKPOINT_FORMAT, "version": __version__, "config": config_to_dict(config),
             "model": model.state_dict(), "optimizer": optimizer.state_dict(),
             "scheduler": scheduler.state_dict(), "step": step, "epoch": epoch}
    tmp = path.with_name(f".{path.name}.tmp")  # hidden: a Ctrl-C while saving leaves nothing visible
    try:
        torch.save(state, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def describe_file(path) -> str:
    """What a file that torch cannot load looks like, in a few words (for error messages).

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "notes.pt"; _ = p.write_text("hello\\n")
    >>> describe_file(p)
    "a text file beginning 'hello'"
    """
    path = Path(path)
    with path.open("rb") as f:
        head = f.read(256)
    if not head:
        return "an empty file"
    if head.startswith(b"PK"):
        return "a ZIP archive that torch cannot load (damaged, or not written by torch.save)"
    if head[:1] == b"\x80":
        return "a pickle that torch cannot load safely (not written by sgv3d train)"
    try:
        first = head.decode("utf-8").strip().splitlines()
    except UnicodeDecodeError:
        return f"a {path.stat().st_size}-byte binary file of unknown format"
    return f"a text file beginning {first[0][:40]!r}" if first else "a text file of blank lines"


def read_checkpoint(path, preset: str | None = None) -> dict:
    """Load and check a checkpoint dict; ``preset`` (if given) must match the stored one.

    Raises CheckpointError for a foreign file or another preset; warns when the package
    version differs (the state dict is still checked key by key on load).
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # noqa: BLE001 - any unpickling failure means "not a checkpoint"
        raise CheckpointError(f"{path} is not a detector checkpoint: it is {describe_file(path)}; pass the "
                              "checkpoints/last.pt that `sgv3d train` wrote") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not an sgv3d_det checkpoint (format "
                              f"{state.get('format') if isinstance(state, dict) else type(state).__name__!r}, "
                              f"expected {CHECKPOINT_FORMAT!r})")
    stored = state["config"].get("preset")
    if preset is not None and stored != preset:
        raise CheckpointError(f"{path} was trained with preset {stored!r}, not {preset!r}")
    if state.get("version") != __version__:
        warnings.warn(f"{path} was written by sgv3d_det {state.get('version')}, this is {__version__}",
                      stacklevel=2)
    return state


def load_model_state(model, state: dict, path) -> None:
    """Load ``state["model"]`` into ``model``; a mismatch raises CheckpointError naming keys."""
    load_strict(model, state["model"], f"{path} does not match its stored config", CheckpointError)


def stored_config(state: dict, path):
    """The :class:`~sgv3d_det.config.DetectorConfig` of a checkpoint; CheckpointError when it
    does not fit this version's config (e.g. a checkpoint from before a field was renamed)."""
    try:
        return config_from_dict(state["config"])
    except (TypeError, KeyError, ValueError) as exc:
        raise CheckpointError(f"{path}: its stored config does not fit this version of sgv3d_det ({exc}); "
                              "retrain with this version") from None


def load_detector(path, device=None, preset: str | None = None):
    """A :class:`~sgv3d_det.model.detector.Detector` in eval mode from a checkpoint."""
    from sgv3d_det.model.build import build_detector
    state = read_checkpoint(path, preset)
    model = build_detector(config=stored_config(state, path), load_weights=False)
    load_model_state(model, state, path)
    if device is None:
        device = "cuda" if torch.cuda.is_available() else "cpu"
    return model.to(device).eval()
