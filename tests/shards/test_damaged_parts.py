"""Damaged shard sets: every reader names the part and the problem in one line and exits 2."""
from __future__ import annotations

import json

import pytest
import torch
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards import MANIFEST_NAME, ShardSet, ShardSetError
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.data.shards import ShardSetError as DetShardSetError
from sgv3d_det.model.build import build_detector
from sgv3d_det.presets import PRESETS
from sgv3d_det.train.checkpoint import save_checkpoint
from tests.shard_fixtures import mixed_samples, write_shard_set


def _damage(shards, how: str):
    """Damage the only part of ``shards``; returns its path."""
    part = next(shards.glob("part-*.parquet"))
    data = bytearray(part.read_bytes())
    if how == "truncated":
        part.write_bytes(bytes(data[: len(data) // 2]))
    elif how == "missing":
        part.unlink()
    elif how == "rows":
        manifest = json.loads((shards / MANIFEST_NAME).read_text())
        manifest["files"][0]["rows"] += 1
        (shards / MANIFEST_NAME).write_text(json.dumps(manifest))
    elif how == "no manifest":
        (shards / MANIFEST_NAME).unlink()
    return part


READERS = {
    "inspect": (ssdg, lambda s, o: ["inspect", s]),
    "preview": (ssdg, lambda s, o: ["preview", s, o]),
    "export-kitti": (ssdg, lambda s, o: ["export-kitti", s, o]),
    "extract-bg": (ssdg, lambda s, o: ["extract-bg", s, o, "--quiet"]),
    "segment": (ssdg, lambda s, o: ["segment", s, o, "--quiet"]),
    "train": (sgv3d, lambda s, o: ["train", s, "--out", o, "--quiet"]),
    "eval": (sgv3d, lambda s, o: ["eval", "--gt", s, "--pred", s]),
}


@pytest.mark.parametrize("how, says", [("truncated", "bytes, the manifest says"), ("missing", "is missing"),
                                       ("rows", "rows, the manifest says"), ("no manifest", "incomplete shard set")])
@pytest.mark.parametrize("name", sorted(READERS))
def test_every_reader_names_the_damaged_part_in_one_line_with_exit_2(tmp_path, name, how, says):
    group, argv = READERS[name]
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:3])
    part = _damage(shards, how)
    out = tmp_path / "out"
    result = CliRunner().invoke(group, argv(str(shards), str(out)))
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and says in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert (str(part) if how != "no manifest" else str(shards)) in result.output
    assert not out.exists()  # `train` included: no empty run folder left behind


def test_predict_names_the_damaged_part_and_what_a_bad_checkpoint_is(tmp_path):
    config = PRESETS["tiny"]()
    model = build_detector(config=config, load_weights=False)
    optimizer = torch.optim.AdamW(model.parameters())
    ckpt = tmp_path / "last.pt"
    save_checkpoint(ckpt, config, model, optimizer, torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: 1.0), 0, 0)
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:2])
    part = _damage(shards, "truncated")
    result = CliRunner().invoke(sgv3d, ["predict", str(ckpt), str(shards), str(tmp_path / "out")])
    assert result.exit_code == 2 and str(part) in result.output and "bytes, the manifest says" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "out").exists()
    with pytest.raises(DetShardSetError, match=str(part)):
        ShardReader(shards)
    notes = tmp_path / "notackpt.pt"
    notes.write_text("hello\n")
    result = CliRunner().invoke(sgv3d, ["predict", str(notes), str(shards), str(tmp_path / "out")])
    assert result.exit_code == 2 and "not a detector checkpoint: it is a text file beginning 'hello'" in result.output


def test_verify_catches_a_same_size_bit_flip_that_the_cheap_checks_cannot(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:3])
    part = next(shards.glob("part-*.parquet"))
    data = bytearray(part.read_bytes())
    data[len(data) // 3] ^= 0x10  # inside the data pages; size and footer unchanged
    part.write_bytes(bytes(data))
    assert ShardSet(shards).verify() == [f"{part}: damaged part file (sha256 differs from {MANIFEST_NAME}); "
                                         "rerun the command that wrote the set"]
    result = CliRunner().invoke(ssdg, ["inspect", str(shards), "--verify"])
    assert result.exit_code == 2 and str(part) in result.output and "sha256" in result.output
    intact = write_shard_set(tmp_path / "ok", mixed_samples()[:3])
    ok = CliRunner().invoke(ssdg, ["inspect", str(intact), "--verify", "--json"])
    assert ok.exit_code == 0 and json.loads(ok.output)["verified"] is True


def test_manifest_records_each_parts_byte_size(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:2])
    (entry,) = json.loads((shards / MANIFEST_NAME).read_text())["files"]
    assert entry["bytes"] == (shards / entry["path"]).stat().st_size


def test_garbage_manifest_is_an_unreadable_set(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:1])
    (shards / MANIFEST_NAME).write_text("{not json")
    with pytest.raises(ShardSetError, match="not a shard-set manifest"):
        ShardSet(shards)


def test_pseudo_label_refuses_predictions_that_are_an_incomplete_shard_set(tmp_path):
    frames = write_shard_set(tmp_path / "frames", mixed_samples()[:2])
    predictions = write_shard_set(tmp_path / "pred", mixed_samples()[:2])
    (predictions / MANIFEST_NAME).unlink()
    result = CliRunner().invoke(ssdg, ["pseudo-label", str(frames), str(predictions), str(tmp_path / "out"), "-q"])
    assert result.exit_code == 2 and "incomplete shard set" in result.output and not (tmp_path / "out").exists()
