"""The one base of every input problem in ``sgv3d_data``, and the per-item rejection.

Every error this package raises because of its *input* (a damaged file, a row that
contradicts itself, a NaN in a label, a calibration that is not a rotation) is a
:class:`DataError`; the domain errors (``ImageDecodeError``, ``GeometryError``,
``ShardSetError``, ``LabelFormatError``, ...) derive from it. The job runner records a
``DataError`` raised by one work item as a rejected input and goes on; anything else
(a ``ValueError`` from NumPy, a ``KeyError``, ...) is a bug and stops the run with its
traceback. ``DataError`` is a ``ValueError``, so ``except ValueError`` still catches it.

>>> issubclass(Rejected, DataError) and issubclass(DataError, ValueError)
True
"""
from __future__ import annotations


class DataError(ValueError):
    """An input this package cannot use (not a bug in the code)."""


class Rejected(DataError):
    """Raised by a job's per-item work to reject one item: ``where`` names the file or sample."""

    def __init__(self, where: str, reason: str):
        super().__init__(f"{where}: {reason}")
        self.where, self.reason = str(where), str(reason)

    def __reduce__(self):  # picklable with its two arguments (worker processes send it back)
        return type(self), (self.where, self.reason)
