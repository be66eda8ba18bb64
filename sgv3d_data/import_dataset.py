"""``ssdg import``: a dataset directory -> a shard set of labeled or unlabeled rows."""
from __future__ import annotations

from dataclasses import asdict
from functools import partial
from operator import attrgetter
from pathlib import Path

import numpy as np

from sgv3d_data.jobs import JobOptions, JobResult, RejectLog, run_shard_job
from sgv3d_data.readers import WARN_GROUND_GAP_M, FrameRef, ImportConfig, list_dataset, load_frame
from sgv3d_data.shards.reader import ShardSet, read_part_table, reading_part


def _load(ref: FrameRef, ctx, config: ImportConfig):
    """One frame -> one row; a FrameError is a Rejected, which the job runner records."""
    return [load_frame(ref, config)]


def import_dataset(src: Path, out: Path, config: ImportConfig, options: JobOptions) -> tuple[JobResult, list[str]]:
    """Import ``src`` into the shard set ``out``; returns the job result and the listing notes.

    Problems found while listing (labels without images, split ids without frames) are
    rejected alongside the frames that fail to load. Unless ``config.max_ground_gap_m``
    rejects them, frames whose boxes float or sink by more than :data:`WARN_GROUND_GAP_M`
    get a warning in the notes (a wrong ground plane).
    """
    listing = list_dataset(Path(src), config)
    arguments = {"src": str(Path(src).resolve()), **asdict(config)}
    problems = RejectLog()
    for where, reason in listing.problems:
        problems.add(Path(where).stem, where, reason)
    result = run_shard_job(out, listing.frames, partial(_load, config=config), options=options, command="ssdg import",
                           arguments=arguments, describe=attrgetter("sample_id"), listing_rejects=problems.entries)
    notes = list(listing.notes)
    if result.complete and config.kind == "labeled" and config.max_ground_gap_m is None:
        notes += off_ground_warnings(Path(out))
    return result, notes


def off_ground_warnings(out: Path, threshold_m: float = WARN_GROUND_GAP_M) -> list[str]:
    """A warning line when rows of the shard set ``out`` have box bottoms far from their ground.

    Reads only the ``sample_id`` and ``objects`` columns; a row's gap is the median of
    ``|z - h / 2|`` over its objects, as :func:`~sgv3d_data.geometry.ground.ground_gap_m`.
    """
    far = []
    shards = ShardSet(out)
    for path in shards.files:
        with reading_part(path):
            table = read_part_table(path, columns=["sample_id", "objects"])
        objects = table.column("objects").combine_chunks()
        flat = objects.flatten()
        bottoms = np.abs(flat.field("z").to_numpy(zero_copy_only=False)
                         - flat.field("h").to_numpy(zero_copy_only=False) / 2)
        offsets = objects.offsets.to_numpy()
        for sample_id, start, stop in zip(table.column("sample_id").to_pylist(), offsets[:-1], offsets[1:]):
            gap = float(np.median(bottoms[start:stop])) if stop > start else 0.0
            if gap > threshold_m:
                far.append(f"{sample_id} ({gap:.1f} m)")
    if not far:
        return []
    return [f"WARNING {len(far)} frames have box bottoms more than {threshold_m} m from their ground plane (median): "
            f"{', '.join(far[:5])}{', ...' if len(far) > 5 else ''}; check their ground planes, or pass "
            "--max-ground-gap M to reject such frames"]
