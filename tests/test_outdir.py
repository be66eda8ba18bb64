"""staged_output_dir: the output appears whole or not at all, marked as sgv3d's; file_stem."""
from __future__ import annotations

import json

import pytest

from sgv3d_data.jobs import OutputExistsError
from sgv3d_data.output_guard import UnsafeOutputError
from sgv3d_data.outdir import JOB_FILE, file_stem, staged_output_dir


def test_output_appears_only_on_success(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        with staged_output_dir(out, overwrite=False, command="test") as tmp:
            (tmp / "half.txt").write_text("x")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    with staged_output_dir(out, overwrite=False, command="test") as tmp:
        (tmp / "a.txt").write_text("a")
        assert not out.exists()
    assert sorted(p.name for p in out.iterdir()) == [JOB_FILE, "a.txt"]
    assert json.loads((out / JOB_FILE).read_text()) == {"command": "test"}


def test_existing_output_is_refused_kept_on_failure_and_replaced_with_overwrite(tmp_path):
    out = tmp_path / "out"
    with staged_output_dir(out, overwrite=False, command="test") as tmp:
        (tmp / "old.txt").write_text("old")
    with pytest.raises(OutputExistsError, match="--overwrite"):
        with staged_output_dir(out, overwrite=False, command="test"):
            pass
    with pytest.raises(RuntimeError):
        with staged_output_dir(out, overwrite=True, command="test"):
            raise RuntimeError
    assert sorted(p.name for p in out.iterdir()) == [JOB_FILE, "old.txt"]
    with staged_output_dir(out, overwrite=True, command="test") as tmp:
        (tmp / "new.txt").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == [JOB_FILE, "new.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_overwrite_never_removes_a_folder_sgv3d_did_not_write(tmp_path):
    out = tmp_path / "photos"
    out.mkdir()
    (out / "holiday.jpg").write_bytes(b"precious")
    with pytest.raises(UnsafeOutputError, match="not written by sgv3d"):
        with staged_output_dir(out, overwrite=True, command="test"):
            pass
    assert (out / "holiday.jpg").read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photos"]


@pytest.mark.parametrize("bad", ["", ".hidden", "a/b", "..", "a\\b"])
def test_file_stem_rejects_names_that_are_not_flat_file_names(bad):
    with pytest.raises(ValueError, match="cannot be used as a file name"):
        file_stem(bad)
