"""The one base of every input problem in ``sgv3d_det``.

A damaged or incomplete shard set (``ShardSetError``), a calibration with which no
pixel sees the ground (``CalibrationError``) and an unusable checkpoint
(``CheckpointError``) are each an :class:`InputError`: a caller can report them as bad input
and let anything else surface as a bug. ``InputError`` is a ``ValueError``.
"""
from __future__ import annotations


class InputError(ValueError):
    """An input this package cannot use (not a bug in the code)."""
