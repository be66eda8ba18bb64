"""Outputs follow the umask: colleagues on a shared machine can read what sgv3d writes."""
from __future__ import annotations

import os
import stat

import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.atomic import current_umask, temp_dir_for, temp_path_for, write_text_atomic
from tests.readers import fake_datasets as fake
from tests.shard_fixtures import mixed_samples, write_shard_set


@pytest.fixture
def umask():
    """Set the process umask for one test, restored afterwards."""
    old = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(old)


def _modes(root):
    """``{relative path: permission bits}`` of every file and folder under ``root`` (root included)."""
    return {str(p.relative_to(root.parent)): stat.S_IMODE(p.stat().st_mode) for p in [root, *root.rglob("*")]}


@pytest.mark.parametrize("mask, file_mode, dir_mode", [(0o022, 0o644, 0o755), (0o027, 0o640, 0o750)])
def test_every_output_follows_the_umask(tmp_path, umask, mask, file_mode, dir_mode):
    umask(mask)
    fake.make_kitti(tmp_path / "src")
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:2])
    runner = CliRunner()
    for args in (["import", tmp_path / "src", tmp_path / "imported", "-q"],   # a shard-set job
                 ["export-kitti", shards, tmp_path / "kitti", "-q"],        # a staged folder
                 ["preview", shards, tmp_path / "previews", "-q"],
                 ["synth", tmp_path / "world", "--scenes", "1", "--heldout-scenes", "0", "--frames", "1",
                  "--size", "64x48", "-q"]):
        result = runner.invoke(ssdg, [str(a) for a in args])
        assert result.exit_code == 0, result.output
    for out in ("imported", "kitti", "previews", "world"):
        modes = _modes(tmp_path / out)
        wrong = {p: oct(m) for p, m in modes.items()
                 if m != (dir_mode if (tmp_path / p).is_dir() else file_mode)}
        assert not wrong, wrong


def test_temporary_names_get_the_mode_of_plain_files_and_folders(tmp_path, umask):
    umask(0o002)
    assert current_umask() == 0o002
    assert stat.S_IMODE(temp_path_for(tmp_path / "a.txt").stat().st_mode) == 0o664
    assert stat.S_IMODE(temp_dir_for(tmp_path / "d").stat().st_mode) == 0o775
    write_text_atomic(tmp_path / "b.txt", "x")
    assert stat.S_IMODE((tmp_path / "b.txt").stat().st_mode) == 0o664
