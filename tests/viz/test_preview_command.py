"""``ssdg preview``: files written, selection, refusals, exit codes."""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.imageio import decode_rgb
from sgv3d_data.shards.schema import MANIFEST_NAME
from sgv3d_data.viz.preview import preview_title, render_preview
from tests.shard_fixtures import HEIGHT, mixed_samples, roadside_sample, write_shard_set


def test_preview_writes_one_png_per_sample_and_a_contact_sheet(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples())
    result = CliRunner().invoke(ssdg, ["preview", str(shards), str(tmp_path / "p"), "--limit", "3"])
    assert result.exit_code == 0, result.output
    assert "ssdg preview: 3 rows from 3 items" in result.output
    names = sorted(p.name for p in (tmp_path / "p").iterdir())
    assert names == ["_job.json", "_rejected.jsonl", "a000.png", "a001.png", "b000.png", "contact_sheet.png"]
    preview = decode_rgb((tmp_path / "p" / "a000.png").read_bytes())
    assert preview.shape[0] > HEIGHT and preview.shape[1] > 320 + HEIGHT  # image + BEV side by side, title above


def test_preview_selects_sample_ids_and_refuses_existing_output(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples())
    out = tmp_path / "p"
    runner = CliRunner()
    result = runner.invoke(ssdg, ["preview", str(shards), str(out), "--sample-id", "b001", "--json", "-q"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.output)["rows"] == 1
    assert sorted(p.name for p in out.iterdir()) == ["_job.json", "_rejected.jsonl", "b001.png", "contact_sheet.png"]
    again = runner.invoke(ssdg, ["preview", str(shards), str(out)])
    assert again.exit_code == 2 and "--overwrite" in again.output
    replaced = runner.invoke(ssdg, ["preview", str(shards), str(out), "--sample-id", "a000", "--overwrite"])
    assert replaced.exit_code == 0
    assert sorted(p.name for p in out.iterdir()) == ["_job.json", "_rejected.jsonl", "a000.png", "contact_sheet.png"]
    unknown = runner.invoke(ssdg, ["preview", str(shards), str(tmp_path / "q"), "--sample-id", "nope"])
    assert unknown.exit_code == 2 and "nope" in unknown.output and not (tmp_path / "q").exists()


def test_preview_of_an_incomplete_set_exits_2(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:1])
    (shards / MANIFEST_NAME).unlink()
    result = CliRunner().invoke(ssdg, ["preview", str(shards), str(tmp_path / "p")])
    assert result.exit_code == 2 and "incomplete shard set" in result.output
    assert not (tmp_path / "p").exists()


def test_rendered_preview_shows_boxes_and_masks():
    masked = roadside_sample("m", with_instance_mask=True)
    bare = roadside_sample("m")  # same image bytes and boxes, no mask
    empty = roadside_sample("m", categories=())
    with_mask, without_mask, nothing = (render_preview(s) for s in (masked, bare, empty))
    assert (with_mask != without_mask).any()  # the overlay
    assert (without_mask != nothing).any()  # the boxes
    assert preview_title(bare) == "m | camera cam0 | labeled | 3 objects | H 6.00 m"
    assert np.array_equal(render_preview(bare), without_mask)  # deterministic


def test_samples_that_cannot_be_drawn_are_rejected_with_exit_1(tmp_path):
    broken = roadside_sample("broken")
    broken.K = broken.K * [[1.0], [1.0], [0.0]]  # last row zero: not an intrinsics matrix
    shards = write_shard_set(tmp_path / "s", [roadside_sample("fine"), broken])
    result = CliRunner().invoke(ssdg, ["preview", str(shards), str(tmp_path / "p"), "-q"])
    assert result.exit_code == 1, result.output
    assert "1 rejected" in result.output
    assert sorted(p.name for p in (tmp_path / "p").iterdir()) == [
        "_job.json", "_rejected.jsonl", "contact_sheet.png", "fine.png"]
    entry = json.loads((tmp_path / "p" / "_rejected.jsonl").read_text())
    assert entry["item"] == "broken" and "GeometryError" in entry["reason"]
