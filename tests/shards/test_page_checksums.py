"""Every byte is checked: a flipped bit in a row's image bytes stops every reader, naming the part."""
from __future__ import annotations

import pytest
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards import ShardSet
from sgv3d_data.shards.reader import ShardSetError
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.data.shards import ShardSetError as DetShardSetError
from tests.shard_fixtures import mixed_samples, write_shard_set


@pytest.fixture
def flipped(tmp_path):
    """A shard set whose first image has one bit flipped (same size: only the checksums can tell)."""
    shards = write_shard_set(tmp_path / "set", mixed_samples()[:3])
    part = ShardSet(shards).files[0]
    image = next(iter(ShardSet(shards))).image
    data = bytearray(part.read_bytes())
    at = bytes(data).find(image[200:264])
    assert at > 0  # the image bytes are stored as they are (no compression on them)
    data[at + 100] ^= 0x10
    part.write_bytes(bytes(data))
    return shards, part


def test_both_readers_refuse_a_flipped_image_bit(flipped):
    shards, part = flipped
    with pytest.raises(ShardSetError, match=f"{part}: damaged part file .*CRC"):
        list(ShardSet(shards))
    with pytest.raises(DetShardSetError, match=f"{part}: damaged part file .*CRC"):
        ShardReader([shards])[0]


def test_train_and_preview_exit_2_on_a_flipped_image_bit(flipped, tmp_path):
    shards, part = flipped
    preview = CliRunner().invoke(ssdg, ["preview", str(shards), str(tmp_path / "previews"), "--quiet"])
    assert preview.exit_code == 2 and "damaged part file" in preview.output and str(part) in preview.output
    train = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(tmp_path / "run"), "--epochs", "1",
                                       "--batch-size", "1", "--quiet"])
    assert train.exit_code == 2 and "damaged part file" in train.output, train.output
