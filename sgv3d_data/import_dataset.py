"""``ssdg import``: a dataset directory -> a shard set of labeled or unlabeled rows."""
from __future__ import annotations

from dataclasses import asdict
from functools import partial
from operator import attrgetter
from pathlib import Path

from sgv3d_data.jobs import JobOptions, JobResult, RejectLog, run_shard_job
from sgv3d_data.readers import FrameRef, ImportConfig, list_dataset, load_frame


def _load(ref: FrameRef, ctx, config: ImportConfig):
    """One frame -> one row; a FrameError is a Rejected, which the job runner records."""
    return [load_frame(ref, config)]


def import_dataset(src: Path, out: Path, config: ImportConfig, options: JobOptions) -> tuple[JobResult, list[str]]:
    """Import ``src`` into the shard set ``out``; returns the job result and the listing notes.

    Problems found while listing (labels without images, split ids without frames) are
    rejected alongside the frames that fail to load.
    """
    listing = list_dataset(Path(src), config)
    arguments = {"src": str(Path(src).resolve()), **asdict(config)}
    problems = RejectLog()
    for where, reason in listing.problems:
        problems.add(Path(where).stem, where, reason)
    result = run_shard_job(out, listing.frames, partial(_load, config=config), options=options, command="ssdg import",
                           arguments=arguments, describe=attrgetter("sample_id"), listing_rejects=problems.entries)
    return result, listing.notes
