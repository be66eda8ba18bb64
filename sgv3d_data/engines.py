"""Engines: where the chunks of a job run. Every engine maps the same per-chunk call.

A job (:func:`sgv3d_data.jobs.run_shard_job`) plans its chunks, then hands them to an
engine, which calls ``spec.run_chunk(chunk)`` for each, somewhere::

    LocalEngine(workers=1)   in this process, item by item (progress per item)
    LocalEngine(workers=N)   N processes on this machine, started with ``spawn``
    RayEngine(address)       Ray tasks on a cluster (``pip install 'sgv3d[ray]'``)

``spec`` (a :class:`~sgv3d_data.jobs.JobSpec`) holds the per-item work, a picklable
callable with its config, so nothing depends on ``fork`` or on module state. Each chunk
writes its own part file and progress record into the output folder, so an engine
writes the same shard set as any other: same part files, same rows, same bytes. With
Ray, the output folder and the inputs must be reachable under the same path from every
node (a shared file system); ``docs/scaling.md`` shows a cluster run.
"""
from __future__ import annotations

import importlib.util
import multiprocessing
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Protocol

from sgv3d_data.interrupt import ignore_sigint, sigint_deferred, stop_pool

#: Names accepted by ``--engine``.
ENGINES = ("local", "ray")


class Engine(Protocol):
    """Runs ``spec.run_chunk(chunk)`` for every chunk; ``bar.update(n)`` as items finish."""

    def run(self, spec, chunks: Sequence, bar) -> None: ...


def run_chunk(spec, chunk) -> dict:
    """``spec.run_chunk(chunk)``: the top-level function every engine ships to a worker."""
    return spec.run_chunk(chunk)


@dataclass(frozen=True)
class LocalEngine:
    """This machine: in-process for one worker, else a pool of ``spawn``-started processes.

    Attributes:
        workers: processes (1 = run in this process).
        start_method: multiprocessing start method of the pool (``spawn`` works
            everywhere and with threads; the work must be picklable for any of them).
    """

    workers: int = 1
    start_method: str = "spawn"

    def run(self, spec, chunks: Sequence, bar) -> None:
        if self.workers == 1 or len(chunks) <= 1:
            for chunk in chunks:
                spec.run_chunk(chunk, bar.update)
            return
        context = multiprocessing.get_context(self.start_method)
        pool = ProcessPoolExecutor(min(self.workers, len(chunks)), mp_context=context, initializer=ignore_sigint)
        try:
            with sigint_deferred():  # submitting starts the workers
                pending = {pool.submit(run_chunk, spec, chunk): chunk for chunk in chunks}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    future.result()  # a worker's exception (a bug) surfaces here
                    bar.update(len(pending.pop(future)))
        except BaseException:  # Ctrl-C included: stop the workers now, not after their chunks
            stop_pool(pool)
            raise
        pool.shutdown()


@dataclass(frozen=True)
class RayEngine:
    """A Ray cluster: one Ray task per chunk, the job's spec put once in the object store.

    Attributes:
        address: the cluster to join (``ray.init(address=...)``, e.g. ``auto`` on a
            node of a running cluster or ``ray://head:10001``); None joins the cluster
            this process already initialised, else starts a local one.
    """

    address: str | None = None

    def run(self, spec, chunks: Sequence, bar) -> None:
        if not chunks:
            return
        ray = import_ray()
        if not ray.is_initialized():
            ray.init(address=self.address, log_to_driver=False)
        task = ray.remote(run_chunk)
        spec_ref = ray.put(spec)
        pending = {task.remote(spec_ref, chunk): chunk for chunk in chunks}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                ray.get(done[0])  # a task's exception (a bug) surfaces here
                bar.update(len(pending.pop(done[0])))
        except BaseException:
            for ref in pending:
                ray.cancel(ref)
            raise


#: What to do when Ray is missing.
RAY_MISSING = "--engine ray needs Ray: pip install 'sgv3d[ray]'"


def ray_installed() -> bool:
    """Whether ``ray`` can be imported (without importing it)."""
    return importlib.util.find_spec("ray") is not None


def import_ray():
    """The ``ray`` module, or an ImportError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ImportError(RAY_MISSING) from None
    return ray


def make_engine(name: str, workers: int = 1, ray_address: str | None = None) -> Engine:
    """The engine called ``name`` (one of :data:`ENGINES`).

    >>> make_engine("local", workers=2)
    LocalEngine(workers=2, start_method='spawn')
    """
    if name == "local":
        return LocalEngine(workers)
    if name == "ray":
        return RayEngine(ray_address)
    raise ValueError(f"engine must be one of {ENGINES}, got {name!r}")
