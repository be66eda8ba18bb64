"""What Parquet page checksums cost: writing and reading a shard set with and without them.

Renders the synthetic world (3 scenes x ``--frames`` frames at 640x360, JPEG), imports it
(one shard set, the rows a real command writes), then times, side by side in one run and
on the same rows (best of ``--repeat``):

* write: every part's samples through ``pq.write_table`` with the writer's options
  (``PARQUET_WRITE_OPTIONS``), ``write_page_checksum`` off vs on;
* read: every row group of every part, all columns (what training and preview read),
  ``page_checksum_verification`` off vs on;
* for scale, one pass of ``ShardSet`` iteration (read + building each ``Sample``) and the
  SHA-256 of every part (what ``ssdg inspect --verify`` adds).

Usage: OMP_NUM_THREADS=1 python bench/page_checksums.py [--frames 100] [--repeat 5]
"""
from __future__ import annotations

import argparse
import hashlib
import shutil
import tempfile
from pathlib import Path

import pyarrow.parquet as pq

from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.shards import ShardSet
from sgv3d_data.shards.writer import PARQUET_WRITE_OPTIONS
from sgv3d_data.synth import SynthConfig, generate

from rectify_speed import best_of  # this folder's scripts share their timing helper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100, help="Frames per scene (3 scenes).")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="sgv3d-bench-crc-"))
    try:
        generate(work / "world", SynthConfig(scenes=3, heldout_scenes=0, frames=args.frames, width=640, height=360))
        import_dataset(work / "world", work / "shards", ImportConfig(allow_empty_labels=True),
                       JobOptions(progress=False))
        shards = ShardSet(work / "shards")
        tables = [pq.read_table(f) for f in shards.files]
        megabytes = sum(f.stat().st_size for f in shards.files) / 1e6

        def write(checksum: bool):
            options = {**PARQUET_WRITE_OPTIONS, "write_page_checksum": checksum}
            for n, table in enumerate(tables):
                pq.write_table(table, work / f"out-{checksum}-{n}.parquet", **options)

        def read(verify: bool):
            for f in shards.files:
                pf = pq.ParquetFile(f, page_checksum_verification=verify)
                for g in range(pf.num_row_groups):
                    pf.read_row_group(g)

        results = {
            "write, no checksums": best_of(args.repeat, lambda: write(False)),
            "write, page checksums": best_of(args.repeat, lambda: write(True)),
            "read, unverified": best_of(args.repeat, lambda: read(False)),
            "read, checksums verified": best_of(args.repeat, lambda: read(True)),
            "ShardSet iteration (verified)": best_of(args.repeat, lambda: sum(1 for _ in shards)),
            "SHA-256 of every part": best_of(args.repeat, lambda: [hashlib.sha256(f.read_bytes()).digest()
                                                                 for f in shards.files]),
        }
        print(f"{len(shards)} rows of 640x360 JPEG in {len(shards.files)} parts, {megabytes:.1f} MB; "
              f"best of {args.repeat}")
        print(f"{'':32}{'seconds':>9}{'MB/s':>9}")
        for name, seconds in results.items():
            print(f"{name:32}{seconds:9.3f}{megabytes / seconds:9.0f}")
        for what, off, on in (("write", "write, no checksums", "write, page checksums"),
                              ("read", "read, unverified", "read, checksums verified")):
            print(f"checksums add {100 * (results[on] / results[off] - 1):+.1f} % to the {what} "
                  f"({1000 * (results[on] - results[off]) / len(shards):+.2f} ms per row)")
    finally:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
