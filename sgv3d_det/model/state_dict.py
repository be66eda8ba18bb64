"""Strict state-dict loading with a message that names what does not fit (one home for it)."""
from __future__ import annotations

from torch import nn


def mismatch(own: dict, theirs: dict, optional_suffixes: tuple[str, ...] = ()) -> str | None:
    """None when ``theirs`` has exactly ``own``'s keys and shapes, else a one-line summary.

    Keys ending in one of ``optional_suffixes`` may be missing from ``theirs`` (e.g. batch
    norm's ``num_batches_tracked``, absent from older torchvision files).
    """
    missing = sorted(k for k in set(own) - set(theirs) if not k.endswith(optional_suffixes))
    unexpected = sorted(set(theirs) - set(own))
    shapes = [k for k in own if k in theirs and tuple(own[k].shape) != tuple(theirs[k].shape)]
    if not (missing or unexpected or shapes):
        return None
    return (f"{len(missing)} missing {missing[:3]}, {len(unexpected)} unexpected {unexpected[:3]}, "
            f"{len(shapes)} of another shape {shapes[:3]}")


def load_strict(module: nn.Module, state: dict, what: str, error: type[Exception] = ValueError,
                optional_suffixes: tuple[str, ...] = ()) -> None:
    """Load ``state`` into ``module``; on a mismatch raise ``error("<what>: <mismatch>")``,
    ``what`` naming the file and what it should have fitted."""
    problem = mismatch(module.state_dict(), state, optional_suffixes)
    if problem is not None:
        raise error(f"{what}: {problem}")
    module.load_state_dict(state, strict=not optional_suffixes)
