"""``ssdg inspect``: what a shard set holds, computed from its columns without decoding images.

The summary is a plain dict (printed as JSON by ``--json``)::

    {"path", "schema_version", "created_by": [..], "command", "arguments", "rejected",
     "rows", "rows_per_kind", "rows_per_camera", "rows_per_split",
     "objects": {"total", "per_category", "per_image_mean", "per_image_max"},
     "masks": {"instance", "valid"}, "image_sizes": {"WxH": rows},
     "camera_height_m": {camera_id: {"min", "max", "mean"}}}

``rows_per_split`` uses ``"(none)"`` for rows without a split; ``masks`` counts rows
that carry each mask. Raises ShardSetError (from :class:`ShardSet`) when the set is
incomplete.
"""
from __future__ import annotations

import textwrap
from collections import Counter, defaultdict

import numpy as np
import pyarrow.compute as pc
import pyarrow.parquet as pq

from sgv3d_data.categories import CATEGORIES
from sgv3d_data.shards.reader import ShardSet, read_part_table, reading_part

NO_SPLIT = "(none)"
_COLUMNS = ["camera_id", "kind", "split", "width", "height", "camera_height", "objects", "instance_mask", "valid_mask"]


def summarize_shard_set(path) -> dict:
    """The summary dict of the shard set at ``path`` (see the module docstring)."""
    shards = ShardSet(path)
    kinds, cameras, splits, sizes, categories = Counter(), Counter(), Counter(), Counter(), Counter()
    heights = defaultdict(list)
    per_image: list[np.ndarray] = []
    masks = Counter()
    created_by, versions = [], []
    for file in shards.files:
        with reading_part(file):
            meta = pq.read_metadata(file).metadata or {}
            table = read_part_table(file, columns=_COLUMNS)
        versions.append(int(meta.get(b"sgv3d.schema_version", b"0")))
        by = meta.get(b"sgv3d.created_by", b"").decode()
        if by not in created_by:
            created_by.append(by)
        cols = {name: table.column(name).to_pylist() for name in ("camera_id", "kind", "split", "width", "height")}
        kinds.update(cols["kind"])
        cameras.update(cols["camera_id"])
        splits.update(NO_SPLIT if s is None else s for s in cols["split"])
        sizes.update(f"{w}x{h}" for w, h in zip(cols["width"], cols["height"]))
        for camera_id, height in zip(cols["camera_id"], table.column("camera_height").to_pylist()):
            heights[camera_id].append(height)
        objects = table.column("objects")
        per_image.append(pc.list_value_length(objects).to_numpy(zero_copy_only=False))
        categories.update(pc.list_flatten(objects).combine_chunks().field("category").to_pylist())
        for name in ("instance_mask", "valid_mask"):
            masks[name] += len(table) - table.column(name).null_count
    counts = np.concatenate(per_image) if per_image else np.zeros(0)
    order = {c: i for i, c in enumerate(CATEGORIES)}
    manifest = shards.manifest
    return {
        "path": str(shards.path),
        "schema_version": sorted(set(versions)) if len(set(versions)) > 1 else manifest["schema_version"],
        "created_by": created_by,
        "command": manifest.get("command"),
        "arguments": manifest.get("arguments", {}),
        "rejected": manifest.get("rejected", 0),
        "rows": int(counts.size),
        "rows_per_kind": dict(sorted(kinds.items())),
        "rows_per_camera": dict(sorted(cameras.items())),
        "rows_per_split": dict(sorted(splits.items())),
        "objects": {
            "total": int(counts.sum()),
            "per_category": dict(sorted(categories.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0]))),
            "per_image_mean": round(float(counts.mean()), 3) if counts.size else 0.0,
            "per_image_max": int(counts.max()) if counts.size else 0,
        },
        "masks": {"instance": masks["instance_mask"], "valid": masks["valid_mask"]},
        "image_sizes": dict(sorted(sizes.items())),
        "camera_height_m": {
            cam: {"min": round(min(h), 3), "max": round(max(h), 3), "mean": round(float(np.mean(h)), 3)}
            for cam, h in sorted(heights.items())
        },
    }


def _listing(label: str, items: dict, width: int = 80) -> list[str]:
    """``label  a 3, b 4, ...`` wrapped to ``width`` columns with a hanging indent."""
    text = ", ".join(f"{k} {v}" for k, v in items.items()) or "-"
    return textwrap.wrap(text, width=width, initial_indent=f"{label:<11}", subsequent_indent=" " * 11)


def format_summary(summary: dict, width: int = 80) -> str:
    """The terminal form of :func:`summarize_shard_set`'s dict, no line longer than ``width``."""
    rows = summary["rows"]
    obj = summary["objects"]
    lines = textwrap.wrap(
        f"{summary['path']} (schema {summary['schema_version']})", width=width, initial_indent="shard set  ",
        subsequent_indent=" " * 11,
    )
    lines.append(f"rows       {rows} ({summary['rejected']} inputs rejected by the producing command)"[:width])
    lines += _listing("kinds", summary["rows_per_kind"], width)
    lines += _listing("splits", summary["rows_per_split"], width)
    lines += _listing("sizes", summary["image_sizes"], width)
    lines += [f"cameras    {len(summary['rows_per_camera'])}"]
    name_w = min(max((len(c) for c in summary["rows_per_camera"]), default=1), 48)
    for cam, n in summary["rows_per_camera"].items():
        h = summary["camera_height_m"][cam]
        height = f"H {h['min']:.2f} m" if h["min"] == h["max"] else f"H {h['min']:.2f}-{h['max']:.2f} m"
        lines.append(f"  {cam[:name_w]:<{name_w}}  {n:>7} rows  {height}"[:width])
    lines += textwrap.wrap(
        f"{obj['total']} ({obj['per_image_mean']:.1f} mean, {obj['per_image_max']} max per image)",
        width=width, initial_indent="objects    ",
    )
    lines += _listing("  by class", obj["per_category"], width)
    masks = summary["masks"]
    lines.append(f"masks      instance {masks['instance']}/{rows}, valid {masks['valid']}/{rows}")
    lines += textwrap.wrap(
        str(summary["command"]), width=width, initial_indent="command    ", subsequent_indent=" " * 11
    )
    for by in summary["created_by"]:
        lines += textwrap.wrap(by, width=width, initial_indent="created by ", subsequent_indent=" " * 11)
    return "\n".join(lines)
