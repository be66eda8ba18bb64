"""Atomic file writes: write to a temporary name in the same folder, then rename.

``tempfile`` creates files 0600 and folders 0700 whatever the umask, and a rename keeps
that mode; so every temporary file and folder made here gets the mode a plain
``open()`` / ``mkdir()`` would give (0644 / 0755 under umask 022) before it is renamed
into place, and colleagues on a shared machine can read the outputs.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def current_umask() -> int:
    """The process's umask (read from /proc where possible, which leaves it untouched)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def temp_path_for(path: Path) -> Path:
    """A fresh hidden temporary file next to ``path`` (same file system, so rename is atomic).

    Its mode is ``0666 & ~umask``, as for a file made by ``open()``.
    """
    fd, tmp = tempfile.mkstemp(prefix=f".{Path(path).name}.", suffix=".tmp", dir=Path(path).parent)
    os.fchmod(fd, 0o666 & ~current_umask())
    os.close(fd)
    return Path(tmp)


def temp_dir_for(path: Path, suffix: str = ".tmp") -> Path:
    """A fresh hidden temporary folder next to ``path``, mode ``0777 & ~umask`` (as ``mkdir``)."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{Path(path).name}.", suffix=suffix, dir=Path(path).parent))
    os.chmod(tmp, 0o777 & ~current_umask())
    return tmp


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see either the old file or the whole new one."""
    path = Path(path)
    tmp = temp_path_for(path)
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: Path, text: str) -> None:
    """Text version of :func:`write_bytes_atomic` (UTF-8)."""
    write_bytes_atomic(path, text.encode("utf-8"))
