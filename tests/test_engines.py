"""Engines: Ray writes the same shard set as the local engine from the same plan.

(Local ``spawn``-started workers against one process: ``tests/test_jobs.py`` and
``tests/pipeline/test_step_work.py``.)"""
from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.engines import LocalEngine, RayEngine, make_engine
from sgv3d_data.jobs import JobOptions
from sgv3d_data.pipeline.compose import ComposeConfig
from sgv3d_data.pipeline.compose_step import compose_shards
from sgv3d_data.shards import MANIFEST_NAME, ShardSet
from tests.pipeline.test_compose import CAM, rectified_rows
from tests.pipeline.toy_world import toy_sample
from tests.shard_fixtures import write_shard_set


def test_make_engine_names_the_two_engines():
    assert make_engine("local", workers=3) == LocalEngine(3)
    assert make_engine("ray", ray_address="auto") == RayEngine("auto")
    with pytest.raises(ValueError, match="engine"):
        make_engine("dask")
    with pytest.raises(ValueError, match="engine"):
        JobOptions(engine="dask")


def compose(tmp_path, name, **options):
    """``ssdg compose`` of the toy sources, 6 images in 3 part files, with the given job options."""
    inputs = tmp_path / "inputs"
    if not inputs.exists():
        write_shard_set(inputs / "rect", rectified_rows())
        write_shard_set(inputs / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    out = tmp_path / name
    result, _ = compose_shards(inputs / "rect", inputs / "bg", out, ComposeConfig(images_per_background=6,
                                                                                    placement="source"),
                               JobOptions(seed=3, items_per_part=2, progress=False, **options))
    assert result.complete and result.rows == 6
    return out


def shard_set_content(out):
    """Part files (name, rows, sha256) and every row's id and image bytes."""
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    files = [(f["path"], f["rows"], f["sha256"]) for f in manifest["files"]]
    return files, [(s.sample_id, s.image, s.instance_mask) for s in ShardSet(out)]


def test_ray_writes_the_same_shard_set_as_local_processes(tmp_path):
    ray = pytest.importorskip("ray")
    serial = shard_set_content(compose(tmp_path, "serial"))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        on_ray = shard_set_content(compose(tmp_path, "ray", engine="ray"))
    finally:
        ray.shutdown()
    assert len(serial[0]) == 3 and len(serial[1]) == 6
    assert on_ray == serial


def test_engine_options_of_a_command(tmp_path):
    rect = write_shard_set(tmp_path / "rect", rectified_rows())
    res = CliRunner().invoke(ssdg, ["compose", str(rect), str(rect), str(tmp_path / "o"), "--ray-address", "auto"])
    assert res.exit_code == 2 and "needs --engine ray" in res.output
    res = CliRunner().invoke(ssdg, ["compose", "--help"])
    assert "--engine [local|ray]" in res.output and "--ray-address ADDR" in res.output
