"""Ctrl-C with worker processes: the parent stops them at once, the workers stay quiet.

A terminal sends SIGINT to every process of the foreground group, so without care
each worker prints its own traceback and ``ProcessPoolExecutor``'s exit waits for the
running items to finish. Workers therefore ignore SIGINT (:func:`ignore_sigint`, the
pool initializer) and the parent, on any exception, terminates them
(:func:`stop_pool`) before it re-raises; what a killed worker was writing only ever
exists under a hidden temporary name (``atomic.temp_path_for``).

A SIGINT that arrives while a pool forks its workers would be raised inside Python's
at-fork handlers, where it is ignored and lost; so workers are started inside
:func:`sigint_deferred`, which holds the signal back until they exist and then delivers
it (a worker inherits the blocked signal, and ignores it anyway).
"""
from __future__ import annotations

import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager


def ignore_sigint() -> None:
    """Pool initializer: leave Ctrl-C to the parent process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def sigint_deferred() -> Iterator[None]:
    """Block SIGINT for the ``with`` body; a Ctrl-C in it is raised right after."""
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Terminate ``pool``'s worker processes now and drop its queued work."""
    # ProcessPoolExecutor has no public way to kill running workers; _processes is the
    # {pid: Process} map it keeps (CPython 3.9+), taken before shutdown clears it.
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
