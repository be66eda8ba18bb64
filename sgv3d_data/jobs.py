"""The runner behind every shard-producing command: split, process, reject, write, resume.

A *job* turns a deterministic list of work items into rows of one shard set::

    items ──chunks of items_per_part──► chunk c ──process(item)──► rows ──► part-{c % num_shards:05d}-{c:05d}.parquet
                                                  └─ Rejected ─► _progress/chunk-c.json ─► _rejected.jsonl

* Chunk ``c`` belongs to piece ``c % num_shards``; ``--shard-index`` runs one piece, so
  any batch scheduler can fan a command out and the pieces' files form one shard set.
* A chunk is finished when its part file (written to a temporary name, then renamed)
  and its record in ``_progress/`` exist; a rerun with the same arguments skips
  finished chunks, so an interrupted run completes with the same result.
* Whichever piece finds every chunk finished writes ``_rejected.jsonl`` and, last,
  ``_manifest.json``.
* Randomness: ``ctx.rng`` is seeded from ``(seed, item index)``, so an item's output
  does not depend on how the work was split or on the number of workers.
"""
from __future__ import annotations

import json
import multiprocessing
import shutil
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.interrupt import ignore_sigint, sigint_deferred, stop_pool
from sgv3d_data.output_guard import check_removable
from sgv3d_data.progress import Progress
from sgv3d_data.sample import Sample
from sgv3d_data.shards.manifest import build_manifest, write_manifest
from sgv3d_data.shards.schema import MANIFEST_NAME, REJECTED_NAME, part_file_name
from sgv3d_data.shards.writer import write_part

JOB_FILE = "_job.json"
PROGRESS_DIR = "_progress"


class OutputExistsError(Exception):
    """The output exists and holds something else; ``--overwrite`` replaces it."""


class Rejected(Exception):
    """Raised by a job's ``process`` to reject one item: ``where`` names the file or sample."""

    def __init__(self, where: str, reason: str):
        super().__init__(f"{where}: {reason}")
        self.where, self.reason = str(where), str(reason)


@dataclass(frozen=True)
class JobOptions:
    """How to run a job (none of these change its output, except ``seed``).

    Attributes:
        overwrite: replace an existing output that came from other arguments.
        workers: local worker processes (forked).
        num_shards: number of pieces the work is split into across machines.
        shard_index: which piece this run computes, in [0, num_shards).
        seed: base of every item's random generator.
        progress: show a progress bar on a terminal.
        items_per_part: work items per chunk / part file.
    """

    overwrite: bool = False
    workers: int = 1
    num_shards: int = 1
    shard_index: int = 0
    seed: int = 0
    progress: bool = True
    items_per_part: int = 64

    def __post_init__(self):
        if self.num_shards < 1 or not 0 <= self.shard_index < self.num_shards:
            raise ValueError(f"--shard-index must be in [0, {self.num_shards}), got {self.shard_index}")
        if self.workers < 1 or self.items_per_part < 1:
            raise ValueError("--workers and items_per_part must be at least 1")


@dataclass(frozen=True)
class ItemContext:
    """What ``process`` knows about its item: global index, seed and a generator from both."""

    index: int
    seed: int
    rng: np.random.Generator = field(repr=False, compare=False, default=None)

    @staticmethod
    def create(index: int, seed: int) -> "ItemContext":
        return ItemContext(index, seed, np.random.default_rng([seed, index]))


@dataclass
class JobResult:
    """Outcome of one run (one piece)."""

    out: Path
    command: str
    items: int
    rows: int
    rejected: list[dict]
    complete: bool
    chunks_resumed: int
    set_rows: int | None = None

    @property
    def exit_code(self) -> int:
        """1 when inputs were rejected or the finished set has no rows, else 0."""
        return 1 if self.rejected or self.set_rows == 0 else 0

    @property
    def summary(self) -> dict:
        return {
            "command": self.command,
            "out": str(self.out),
            "items": self.items,
            "rows": self.rows,
            "rejected": len(self.rejected),
            "complete": self.complete,
            "chunks_resumed": self.chunks_resumed,
            "set_rows": self.set_rows,
        }


class RejectLog:
    """Collects rejected inputs as ``{"item", "where", "reason"}`` and writes them as JSON lines."""

    def __init__(self):
        self.entries: list[dict] = []

    def add(self, item: str, where: str, reason: str) -> None:
        self.entries.append({"item": item, "where": where, "reason": reason})

    def __len__(self) -> int:
        return len(self.entries)

    def write(self, path: Path) -> None:
        """Write ``path`` (normally ``OUT/_rejected.jsonl``) atomically; empty file when none."""
        write_text_atomic(Path(path), "".join(json.dumps(e, sort_keys=True) + "\n" for e in self.entries))


def prepare_output_dir(out: Path, *, overwrite: bool, fingerprint: dict) -> bool:
    """Create ``out`` for a job identified by ``fingerprint``; return True when resuming.

    An existing ``out`` made by the same command and arguments is resumed (or found
    complete); anything else raises OutputExistsError unless ``overwrite``, and
    ``overwrite`` replaces only a folder sgv3d wrote (``output_guard.check_removable``).
    """
    out = Path(out)
    job_file = out / JOB_FILE
    if out.exists():
        same = job_file.exists() and json.loads(job_file.read_text()) == fingerprint
        if same and not overwrite:
            for stale in [*out.glob(".*.tmp"), *out.glob(f"{PROGRESS_DIR}/.*.tmp")]:
                stale.unlink()  # left by a run stopped while writing (Ctrl-C)
            return True
        if not overwrite:
            why = "from a different command or arguments" if job_file.exists() else "and was not written by this job"
            raise OutputExistsError(f"{out} exists {why}; pass --overwrite to replace it")
        check_removable(out)
        shutil.rmtree(out)
    out.mkdir(parents=True)
    write_text_atomic(job_file, json.dumps(fingerprint, sort_keys=True, indent=2) + "\n")
    return False


# The job a forked worker runs; set by run_shard_job before the pool forks.
_ACTIVE_JOB: "_Job | None" = None


@dataclass
class _Job:
    out: Path
    items: Sequence
    process: Callable
    describe: Callable
    options: JobOptions
    created_by: str

    @property
    def num_chunks(self) -> int:
        return -(-len(self.items) // self.options.items_per_part)

    def chunk_record_path(self, chunk: int) -> Path:
        return self.out / PROGRESS_DIR / f"chunk-{chunk:05d}.json"

    def run_chunk(self, chunk: int, bar: Progress | None = None) -> dict:
        """Process every item of ``chunk``, write its part file, then its record."""
        per = self.options.items_per_part
        rows: list[Sample] = []
        rejects = RejectLog()
        for index in range(chunk * per, min((chunk + 1) * per, len(self.items))):
            item = self.items[index]
            try:
                rows.extend(self.process(item, ItemContext.create(index, self.options.seed)))
            except Rejected as err:
                rejects.add(self.describe(item), err.where, err.reason)
            except ValueError as err:  # every data error of this package is a ValueError
                rejects.add(self.describe(item), self.describe(item), f"{type(err).__name__}: {err}")
            if bar is not None:
                bar.update()
        record = {"chunk": chunk, "file": None, "rejected": rejects.entries}
        if rows:
            name = part_file_name(chunk % self.options.num_shards, chunk)
            record["file"] = write_part(self.out / name, rows, self.created_by)
        write_text_atomic(self.chunk_record_path(chunk), json.dumps(record, sort_keys=True) + "\n")
        return record


def _run_chunk_in_worker(chunk: int) -> dict:
    return _ACTIVE_JOB.run_chunk(chunk)


def _finish_if_complete(job: _Job, command: str, arguments: dict, listing_rejects: list[dict]) -> bool:
    records = []
    for chunk in range(job.num_chunks):
        path = job.chunk_record_path(chunk)
        if not path.exists():
            return False
        records.append(json.loads(path.read_text()))
    rejects = RejectLog()
    rejects.entries = listing_rejects + [e for r in records for e in r["rejected"]]
    rejects.write(job.out / REJECTED_NAME)
    files = [r["file"] for r in records if r["file"]]
    write_manifest(job.out, build_manifest(files, command=command, arguments=arguments, rejected=len(rejects)))
    return True


def run_shard_job(
    out,
    items: Sequence,
    process: Callable[[object, ItemContext], list[Sample]],
    *,
    options: JobOptions,
    command: str,
    arguments: dict,
    describe: Callable[[object], str] = str,
    listing_rejects: Sequence[dict] = (),
) -> JobResult:
    """Run ``process`` over this piece's items and write the shard set ``out``.

    ``arguments`` (JSON-able) identify the job: together with ``command``, the seed,
    the item count and the split they form the fingerprint a resumed run must match.
    ``listing_rejects`` are inputs rejected before any item ran (``RejectLog`` entries,
    e.g. a label file without an image); they are reported by piece 0 and logged once.
    Raises OutputExistsError when ``out`` holds something else and not ``overwrite``.
    """
    global _ACTIVE_JOB
    out = Path(out)
    fingerprint = {
        "command": command,
        "arguments": arguments,
        "seed": options.seed,
        "items": len(items),
        "items_per_part": options.items_per_part,
        "num_shards": options.num_shards,
    }
    prepare_output_dir(out, overwrite=options.overwrite, fingerprint=fingerprint)
    (out / PROGRESS_DIR).mkdir(exist_ok=True)
    job = _Job(out, items, process, describe, options, created_by=f"{command} {json.dumps(arguments, sort_keys=True)}")
    mine = [c for c in range(job.num_chunks) if c % options.num_shards == options.shard_index]
    todo = [c for c in mine if not job.chunk_record_path(c).exists()]
    per = options.items_per_part

    def chunk_size(c: int) -> int:
        return min(per, len(items) - c * per)

    with Progress(sum(map(chunk_size, todo)), command, options.progress) as bar:
        if options.workers > 1 and len(todo) > 1:
            _ACTIVE_JOB = job
            try:
                ctx = multiprocessing.get_context("fork")
                pool = ProcessPoolExecutor(min(options.workers, len(todo)), mp_context=ctx, initializer=ignore_sigint)
                try:
                    with sigint_deferred():  # map submits every chunk and forks the workers
                        done = pool.map(_run_chunk_in_worker, todo)
                    for c, _ in zip(todo, done):
                        bar.update(chunk_size(c))
                except BaseException:  # Ctrl-C included: stop the workers now, not after their chunks
                    stop_pool(pool)
                    raise
                pool.shutdown()
            finally:
                _ACTIVE_JOB = None
        else:
            for c in todo:
                job.run_chunk(c, bar)
    records = [json.loads(job.chunk_record_path(c).read_text()) for c in mine]
    listing_rejects = list(listing_rejects)
    complete = _finish_if_complete(job, command, arguments, listing_rejects) or (out / MANIFEST_NAME).exists()
    return JobResult(
        out=out,
        command=command,
        items=sum(map(chunk_size, mine)),
        rows=sum(r["file"]["rows"] for r in records if r["file"]),
        rejected=(listing_rejects if options.shard_index == 0 else []) + [e for r in records for e in r["rejected"]],
        complete=complete,
        chunks_resumed=len(mine) - len(todo),
        set_rows=json.loads((out / MANIFEST_NAME).read_text())["total_rows"] if complete else None,
    )
