"""Nothing lost: no command writes over an input, --overwrite only replaces sgv3d's own folders."""
from __future__ import annotations

import pytest
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg
from sgv3d_data.output_guard import UnsafeOutputError, check_removable, refuse_overlap
from tests.shard_fixtures import mixed_samples, write_shard_set

# command -> (group, argv builder(inputs, out)); every input a shard set unless named otherwise.
COMMANDS = {
    "import": (ssdg, lambda i, o: ["import", i[0], o]),
    "extract-bg": (ssdg, lambda i, o: ["extract-bg", i[0], o]),
    "pseudo-label": (ssdg, lambda i, o: ["pseudo-label", i[0], i[1], o]),
    "segment": (ssdg, lambda i, o: ["segment", i[0], o, "--segmenter", "hull", "--backgrounds", i[1]]),
    "rectify": (ssdg, lambda i, o: ["rectify", i[0], i[1], o]),
    "compose": (ssdg, lambda i, o: ["compose", i[0], i[1], o]),
    "preview": (ssdg, lambda i, o: ["preview", i[0], o]),
    "export-kitti": (ssdg, lambda i, o: ["export-kitti", i[0], o]),
    "train": (sgv3d, lambda i, o: ["train", i[0], i[1], "--out", o]),
    "predict": (sgv3d, lambda i, o: ["predict", i[2], i[0], o]),
    "selftrain": (sgv3d, lambda i, o: ["selftrain", "--labeled", i[0], "--unlabeled", i[1], "--val", i[1],
                                       "--out", o]),
}


def _inputs(root):
    """Two small shard sets and a checkpoint-named file under ``root``."""
    a = write_shard_set(root / "a", mixed_samples()[:1])
    b = write_shard_set(root / "b", mixed_samples()[1:2])
    ckpt = root / "b" / "model.pt"
    ckpt.write_bytes(b"not used: refused before it is read")
    return [str(a), str(b), str(ckpt)]


def _snapshot(root):
    return sorted((str(p.relative_to(root)), p.stat().st_size) for p in root.rglob("*") if p.is_file())


@pytest.mark.parametrize("name", sorted(COMMANDS))
@pytest.mark.parametrize("where", ["equals", "inside", "contains"])
def test_every_command_refuses_an_output_that_overlaps_an_input(tmp_path, name, where):
    group, argv = COMMANDS[name]
    root = tmp_path / "ow"
    inputs = _inputs(root)
    out = {"equals": inputs[0], "inside": str(root / "a" / "out"), "contains": str(root)}[where]
    before = _snapshot(root)
    result = CliRunner().invoke(group, [*argv(inputs, out), "--overwrite"])
    assert result.exit_code == 2, result.output
    assert "choose an output outside it" in result.output and "Traceback" not in result.output
    assert _snapshot(root) == before  # nothing removed, nothing written


@pytest.mark.parametrize("name", ["extract-bg", "export-kitti", "predict", "train", "selftrain"])
def test_overwrite_leaves_a_folder_sgv3d_did_not_write(tmp_path, name):
    group, argv = COMMANDS[name]
    inputs = _inputs(tmp_path / "in")
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "chapter1.tex").write_text("years of work")
    result = CliRunner().invoke(group, [*argv(inputs, str(out)), "--overwrite"])
    assert result.exit_code == 2, result.output
    assert "not written by sgv3d" in result.output
    assert (out / "chapter1.tex").read_text() == "years of work"


def test_refuse_overlap_resolves_links_and_dots(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "data")
    with pytest.raises(UnsafeOutputError, match="lies inside"):
        refuse_overlap(tmp_path / "link" / "out", [tmp_path / "data"])
    with pytest.raises(UnsafeOutputError, match="is the input"):
        refuse_overlap(tmp_path / "data" / ".." / "data", [tmp_path / "data"])
    refuse_overlap(tmp_path / "data2", [tmp_path / "data", None])  # a sibling with a common prefix is fine


def test_check_removable_accepts_empty_and_marked_folders_only(tmp_path):
    empty, marked, foreign = (tmp_path / n for n in ("empty", "marked", "foreign"))
    for d in (empty, marked, foreign):
        d.mkdir()
    (marked / "_manifest.json").write_text("{}")
    (foreign / "notes.txt").write_text("x")
    check_removable(empty)
    check_removable(marked)
    with pytest.raises(UnsafeOutputError, match="not written by sgv3d"):
        check_removable(foreign)
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(UnsafeOutputError, match="is a file"):
        check_removable(tmp_path / "file.txt")


def _eval(gt, out, *extra):
    return CliRunner().invoke(sgv3d, ["eval", "--gt", str(gt), "--pred", str(gt), "--out", str(out), *extra])


def test_eval_out_inside_an_input_is_refused_and_the_input_kept(tmp_path):
    gt = write_shard_set(tmp_path / "gt", mixed_samples()[:2])
    manifest = (gt / "_manifest.json").read_bytes()
    for extra in ([], ["--overwrite"]):
        result = _eval(gt, gt / "_manifest.json", *extra)
        assert result.exit_code == 2, result.output
        assert "lies inside" in result.output
        result = _eval(gt, gt / "result.json", *extra)
        assert result.exit_code == 2 and "lies inside" in result.output, result.output
    assert (gt / "_manifest.json").read_bytes() == manifest and not (gt / "result.json").exists()


def test_eval_overwrite_replaces_only_its_own_result(tmp_path):
    gt = write_shard_set(tmp_path / "gt", mixed_samples()[:2])
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes")
    result = _eval(gt, notes, "--overwrite")
    assert result.exit_code == 2 and "not a result of sgv3d eval" in result.output, result.output
    assert notes.read_text() == "my notes"
    out = tmp_path / "metrics.json"
    assert _eval(gt, out).exit_code == 0
    again = _eval(gt, out)
    assert again.exit_code == 2 and "pass --overwrite" in again.output
    assert _eval(gt, out, "--overwrite").exit_code == 0


def test_export_onnx_overwrite_leaves_a_file_it_did_not_write(tmp_path):
    checkpoint = tmp_path / "last.pt"
    checkpoint.write_bytes(b"refused before it is read")
    userfile = tmp_path / "userfile.txt"
    userfile.write_text("mine")
    result = CliRunner().invoke(sgv3d, ["export-onnx", str(checkpoint), str(userfile), "--overwrite"])
    assert result.exit_code == 2, result.output
    assert "not an ONNX file of sgv3d export-onnx" in result.output and userfile.read_text() == "mine"
