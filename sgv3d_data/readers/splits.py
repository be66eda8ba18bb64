"""Split selection for ``ssdg import --split``.

``--split`` accepts:

* a split JSON as SGV3D ships them (``{"train": [ids], "val": [ids], ...}``, e.g.
  ``single-infrastructure-split-data-het.json``): every listed id, each with its split;
  ``FILE.json:train`` keeps one split; a file whose lists sit under ``infrastructure_split``
  (V2X-Seq SPD's and DAIR-V2X-C's cooperative split files) is read from there;
* a name, looked up as ``ImageSets/<name>.txt`` under the dataset root (or, for the
  Rope3D raw layout, ``training/<name>.txt`` / ``validation/<name>.txt``);
* a plain text file of ids, one per line: the split is the file's stem.
"""
from __future__ import annotations

import json
from pathlib import Path

from sgv3d_data.errors import DataError


#: The key under which cooperative split files (V2X-Seq SPD) keep the infrastructure side's lists.
NESTED_SPLIT_KEY = "infrastructure_split"


class SplitError(DataError):
    """A split that names no file, or a file that is not a split."""


def read_id_file(path: Path) -> list[str]:
    """Ids from a text file, one per line, blanks and ``#`` comments skipped, order kept."""
    ids = []
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            ids.append(Path(line).stem if "/" in line else line)
    return ids


def resolve_split(split: str | None, root: Path) -> dict[str, str] | None:
    """``{sample_id: split_name}`` for ``--split``, or None when no split was asked for."""
    if split is None:
        return None
    root = Path(root)
    json_part, _, only = split.partition(".json:")
    json_path = Path(json_part + ".json") if only else Path(split)
    if json_path.suffix == ".json":
        if not json_path.exists():
            raise SplitError(f"split file {json_path} does not exist")
        try:
            content = json.loads(json_path.read_text())
        except json.JSONDecodeError as err:
            raise SplitError(f"{json_path}: not JSON ({err})") from None
        if isinstance(content, dict) and isinstance(content.get(NESTED_SPLIT_KEY), dict):
            content = content[NESTED_SPLIT_KEY]
        if not isinstance(content, dict) or not all(isinstance(v, list) for v in content.values()):
            raise SplitError(f"{json_path}: expected an object of id lists, like {{'train': [...], 'val': [...]}}")
        if only and only not in content:
            raise SplitError(f"{json_path} has no split {only!r} (it has {sorted(content)})")
        names = [only] if only else list(content)
        return {str(i): name for name in names for i in content[name]}
    candidates = [Path(split), root / "ImageSets" / f"{split}.txt", root / "training" / f"{split}.txt",
                  root / "validation" / f"{split}.txt"]
    for path in candidates:
        if path.is_file():
            name = split if path != Path(split) else path.stem
            return {i: name for i in read_id_file(path)}
    raise SplitError(f"split {split!r} is neither a file nor ImageSets/{split}.txt under {root}")


#: ``ImageSets/all.txt`` (written by ``ssdg export-kitti``) lists every id; it is not a split.
ALL_IDS_FILE = "all.txt"


def splits_from_imagesets(root: Path) -> dict[str, str]:
    """``{sample_id: split}`` from every ``ImageSets/*.txt`` but ``all.txt`` (first file wins for an id)."""
    out: dict[str, str] = {}
    folder = Path(root) / "ImageSets"
    if folder.is_dir():
        for path in sorted(p for p in folder.glob("*.txt") if p.name != ALL_IDS_FILE):
            for i in read_id_file(path):
                out.setdefault(i, path.stem)
    return out
