"""Shape and value checks shared by every public geometry entry point."""
from __future__ import annotations

import numpy as np

from sgv3d_data.errors import DataError


def as_array(value, name: str, shape: tuple, dtype=np.float64) -> np.ndarray:
    """Return ``value`` as an array of ``shape`` (``-1`` = any size) or raise ValueError.

    The message names the argument and the expected shape, e.g.
    ``K must have shape (3, 3), got (9,)``.
    """
    arr = np.asarray(value, dtype=dtype)
    ok = arr.ndim == len(shape) and all(s == -1 or s == a for s, a in zip(shape, arr.shape))
    if not ok:
        want = "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
        raise DataError(f"{name} must have shape {want}, got {tuple(arr.shape)}")
    return arr


def require_finite(arr: np.ndarray, name: str) -> np.ndarray:
    """Raise ValueError when ``arr`` holds NaN or infinity."""
    if not np.all(np.isfinite(arr)):
        raise DataError(f"{name} contains NaN or infinite values")
    return arr
