"""The runner behind every shard-producing command: split, process, reject, write, resume.

A *job* turns a deterministic list of work items into rows of one shard set::

    items ──chunks of items_per_part──► chunk c ──work(item, ctx)──► rows ──► part-{c % num_shards:05d}-{c:05d}.parquet
                                                  └─ DataError ─► _progress/chunk-c.json ─► _rejected.jsonl

* Chunk ``c`` belongs to piece ``c % num_shards``; ``--shard-index`` runs one piece, so
  any batch scheduler can fan a command out and the pieces' files form one shard set.
* A chunk is finished when its part file (written to a temporary name, then renamed)
  and its record in ``_progress/`` exist; a rerun with the same arguments skips
  finished chunks, so an interrupted run completes with the same result.
* Whichever piece finds every chunk finished writes ``_rejected.jsonl`` and, last,
  ``_manifest.json``.
* Randomness: ``ctx.rng`` is seeded from ``(seed, item index)``, so an item's output
  does not depend on how the work was split or on the number of workers.
* The per-item ``work`` is a picklable callable holding its config (a frozen dataclass
  with ``__call__`` at module level, as every ``*_step`` module defines); an *engine*
  (:mod:`sgv3d_data.engines`: local processes or Ray) maps :meth:`JobSpec.run_chunk`
  over the chunks, so every engine writes the same files.
* Only input problems (:class:`~sgv3d_data.errors.DataError`) reject an item; any other
  exception is a bug and stops the run.
"""
from __future__ import annotations

import json
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.engines import ENGINES, make_engine
from sgv3d_data.errors import DataError, Rejected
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


@dataclass(frozen=True)
class JobOptions:
    """How to run a job (none of these change its output, except ``seed``).

    Attributes:
        overwrite: replace an existing output that came from other arguments.
        workers: local worker processes (started with ``spawn``; the local engine only).
        num_shards: number of pieces the work is split into across machines.
        shard_index: which piece this run computes, in [0, num_shards).
        seed: base of every item's random generator.
        progress: show a progress bar on a terminal.
        items_per_part: work items per chunk / part file.
        engine: ``"local"`` (this machine's processes) or ``"ray"`` (a Ray cluster);
            see :mod:`sgv3d_data.engines`.
        ray_address: the Ray cluster to join (None: the one this process already
            joined, else a local one).
    """

    overwrite: bool = False
    workers: int = 1
    num_shards: int = 1
    shard_index: int = 0
    seed: int = 0
    progress: bool = True
    items_per_part: int = 64
    engine: str = "local"
    ray_address: str | None = None

    def __post_init__(self):
        if self.num_shards < 1 or not 0 <= self.shard_index < self.num_shards:
            raise ValueError(f"--shard-index must be in [0, {self.num_shards}), got {self.shard_index}")
        if self.workers < 1 or self.items_per_part < 1:
            raise ValueError("--workers and items_per_part must be at least 1")
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {self.engine!r}")


@dataclass(frozen=True)
class ItemContext:
    """What ``work`` knows about its item: global index, seed and a generator from both."""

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


@dataclass(frozen=True)
class JobSpec:
    """What every chunk of a job needs; picklable, so an engine can ship it to any process.

    Attributes:
        out: the shard set folder (shared by every process that runs a chunk).
        work: the per-item work, ``work(item, ctx) -> list[Sample]``: a top-level
            callable holding its config (e.g. a frozen dataclass with ``__call__``).
        describe: names an item in ``_rejected.jsonl`` (picklable too).
        seed: base of every item's random generator.
        num_shards: number of pieces (part files are named by piece).
        created_by: the ``sgv3d.created_by`` stamp of the part files.
    """

    out: Path
    work: Callable[[object, ItemContext], list[Sample]]
    describe: Callable[[object], str]
    seed: int
    num_shards: int
    created_by: str

    def chunk_record_path(self, chunk: int) -> Path:
        return chunk_record_path(self.out, chunk)

    def run_chunk(self, chunk: "Chunk", on_item: Callable[[], None] | None = None) -> dict:
        """Run ``work`` over every item of ``chunk``, write its part file, then its record.

        A :class:`~sgv3d_data.errors.DataError` raised by one item (``Rejected``
        included) rejects that item; any other exception is a bug and propagates.
        ``on_item`` is called after each item (progress). Returns the chunk's record.
        """
        rows: list[Sample] = []
        rejects = RejectLog()
        for offset, item in enumerate(chunk.items):
            try:
                rows.extend(self.work(item, ItemContext.create(chunk.first + offset, self.seed)))
            except Rejected as err:
                rejects.add(self.describe(item), err.where, err.reason)
            except DataError as err:
                rejects.add(self.describe(item), self.describe(item), f"{type(err).__name__}: {err}")
            if on_item is not None:
                on_item()
        record = {"chunk": chunk.index, "file": None, "rejected": rejects.entries}
        if rows:
            name = part_file_name(chunk.index % self.num_shards, chunk.index)
            record["file"] = write_part(Path(self.out) / name, rows, self.created_by)
        write_text_atomic(self.chunk_record_path(chunk.index), json.dumps(record, sort_keys=True) + "\n")
        return record


@dataclass(frozen=True)
class Chunk:
    """One chunk of the plan: its number, the global index of its first item, its items."""

    index: int
    first: int
    items: tuple

    def __len__(self) -> int:
        return len(self.items)


def chunk_record_path(out: Path, chunk: int) -> Path:
    """``OUT/_progress/chunk-<c>.json``: written last, it marks chunk ``c`` as finished."""
    return Path(out) / PROGRESS_DIR / f"chunk-{chunk:05d}.json"


def finished_so_far(out) -> dict:
    """A manifest of the chunks an unfinished job in ``out`` has finished (its ``_progress``
    records and ``_job.json``), to read what exists before the job completes (``sgv3d eval
    --allow-partial``). Its part files are whole: each was renamed into place before its record."""
    out = Path(out)
    job = json.loads((out / JOB_FILE).read_text())
    records = [json.loads(p.read_text()) for p in sorted((out / PROGRESS_DIR).glob("chunk-*.json"))]
    return build_manifest([r["file"] for r in records if r["file"]], command=job["command"],
                          arguments=job.get("arguments", {}), rejected=sum(len(r["rejected"]) for r in records))


def _finish_if_complete(out: Path, num_chunks: int, command: str, arguments: dict,
                        listing_rejects: list[dict]) -> bool:
    records = []
    for chunk in range(num_chunks):
        path = chunk_record_path(out, chunk)
        if not path.exists():
            return False
        records.append(json.loads(path.read_text()))
    rejects = RejectLog()
    rejects.entries = listing_rejects + [e for r in records for e in r["rejected"]]
    rejects.write(out / REJECTED_NAME)
    files = [r["file"] for r in records if r["file"]]
    write_manifest(out, build_manifest(files, command=command, arguments=arguments, rejected=len(rejects)))
    return True


def run_shard_job(
    out,
    items: Sequence,
    work: Callable[[object, ItemContext], list[Sample]],
    *,
    options: JobOptions,
    command: str,
    arguments: dict,
    describe: Callable[[object], str] = str,
    listing_rejects: Sequence[dict] = (),
) -> JobResult:
    """Run ``work`` over this piece's items and write the shard set ``out``.

    ``work`` and ``describe`` must be picklable (top-level functions, ``functools.partial``
    of them, or instances of top-level classes) when ``options`` asks for more than one
    worker or for Ray: the engine ships them to other processes. ``arguments``
    (JSON-able) identify the job: together with ``command``, the seed, the item count
    and the split they form the fingerprint a resumed run must match. ``listing_rejects``
    are inputs rejected before any item ran (``RejectLog`` entries, e.g. a label file
    without an image); they are reported by piece 0 and logged once.
    Raises OutputExistsError when ``out`` holds something else and not ``overwrite``.
    """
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
    spec = JobSpec(out, work, describe, options.seed, options.num_shards,
                   created_by=f"{command} {json.dumps(arguments, sort_keys=True)}")
    per = options.items_per_part
    num_chunks = -(-len(items) // per)
    mine = [Chunk(c, c * per, tuple(items[c * per:(c + 1) * per]))
            for c in range(num_chunks) if c % options.num_shards == options.shard_index]
    todo = [chunk for chunk in mine if not spec.chunk_record_path(chunk.index).exists()]
    with Progress(sum(map(len, todo)), command, options.progress) as bar:
        make_engine(options.engine, options.workers, options.ray_address).run(spec, todo, bar)
    records = [json.loads(spec.chunk_record_path(chunk.index).read_text()) for chunk in mine]
    listing_rejects = list(listing_rejects)
    complete = _finish_if_complete(out, num_chunks, command, arguments, listing_rejects) or (out / MANIFEST_NAME).exists()
    return JobResult(
        out=out,
        command=command,
        items=sum(map(len, mine)),
        rows=sum(r["file"]["rows"] for r in records if r["file"]),
        rejected=(listing_rejects if options.shard_index == 0 else []) + [e for r in records for e in r["rejected"]],
        complete=complete,
        chunks_resumed=len(mine) - len(todo),
        set_rows=json.loads((out / MANIFEST_NAME).read_text())["total_rows"] if complete else None,
    )
