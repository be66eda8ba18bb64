"""``sgv3d predict`` as a job (``sgv3d_cli.predictions``): layouts, rejects, resume, workers, ONNX."""
import json
import pickle
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.predictions import JOB_DIR, PredictConfig, PredictRow, load_model, predict_rows
from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg as sgv3d_ssdg
from sgv3d_data.evaluation import load_frames
from sgv3d_data.export_kitti import label_texts
from sgv3d_data.jobs import ItemContext, JobOptions
from sgv3d_data.pipeline.pseudo_label_step import Predictions
from sgv3d_data.pipeline.rows import row_index
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import MANIFEST_NAME, REJECTED_NAME
from tests.det.fixtures import camera, make_row, random_boxes, render, write_shards
from tests.det.trained import FRAME_SIZE


def _options(**kw) -> JobOptions:
    return JobOptions(progress=False, **kw)


def _texts(folder) -> dict[str, str]:
    return {p.stem: p.read_text() for p in sorted(folder.glob("*.txt"))}


def _same_lines(a: str, b: str) -> None:
    """Equal label texts up to the float32 rounding of values stored in shards."""
    rows_a, rows_b = [line.split() for line in a.splitlines()], [line.split() for line in b.splitlines()]
    assert [r[0] for r in rows_a] == [r[0] for r in rows_b]
    assert np.allclose(np.array([r[1:] for r in rows_a], float), np.array([r[1:] for r in rows_b], float), atol=2e-3)


def test_kitti_layout_uses_the_shared_label_texts(trained_tiny, tmp_path):
    ckpt, shards = str(trained_tiny.checkpoint), trained_tiny.shards
    result, boxes = predict_rows(shards, tmp_path / "kitti", PredictConfig(ckpt, "kitti", 0.0), _options())
    assert result.exit_code == 0 and result.rows == 4 and result.complete
    texts = _texts(tmp_path / "kitti")
    assert sorted(texts) == ["cam-a-00", "cam-a-01", "cam-b-00", "cam-b-01"]
    assert boxes == sum(len(t.splitlines()) for t in texts.values()) > 0
    assert all(len(line.split()) == 16 for t in texts.values() for line in t.splitlines())
    assert (tmp_path / "kitti" / REJECTED_NAME).read_text() == ""
    assert not (tmp_path / "kitti" / MANIFEST_NAME).exists()  # not mistaken for a shard set by eval/pseudo-label
    assert sorted(load_frames(tmp_path / "kitti", predictions=True)) == sorted(texts)
    assert Predictions.open(tmp_path / "kitti").sample_ids == set(texts)
    # The shard-set output holds the same predictions: its label texts are the KITTI files.
    result, _ = predict_rows(shards, tmp_path / "rows", PredictConfig(ckpt, "shards", 0.0), _options())
    assert result.rows == 4
    for sample in ShardSet(tmp_path / "rows"):
        assert sample.instance_mask is None and (sample.objects.score > 0).all()
        _same_lines(label_texts(sample, sample.camera, scores=True)[1], texts[sample.sample_id])


@pytest.fixture
def shards_with_bad_rows(trained_tiny, tmp_path):
    """Two good frames, one with a corrupt image, one whose camera looks at the sky."""
    K, T = camera(size=FRAME_SIZE, height_m=6.0, pitch_deg=12.0, focal=260.0)
    boxes, cats = random_boxes(np.random.default_rng(0), 2)
    image, mask = render(boxes, K, T, FRAME_SIZE)
    rows = [make_row(f"good-{n}", image, K, T, boxes, cats, mask) for n in range(2)]
    corrupt = make_row("corrupt", image, K, T, boxes, cats)
    corrupt["image"] = corrupt["image"][:200]
    K_up, T_up = camera(size=FRAME_SIZE, height_m=6.0, pitch_deg=-45.0, focal=260.0)
    sky = make_row("sky", image, K_up, T_up, [], [])
    return write_shards(tmp_path / "bad", rows + [corrupt, sky])


def test_rejects_bad_rows_and_finishes_the_rest(trained_tiny, shards_with_bad_rows, tmp_path):
    out = tmp_path / "pred"
    res = CliRunner().invoke(sgv3d, ["predict", str(trained_tiny.checkpoint), str(shards_with_bad_rows), str(out),
                                     "--quiet", "--json"])
    assert res.exit_code == 1, res.output
    summary = json.loads(res.output)
    assert (summary["items"], summary["rows"], summary["rejected"]) == (4, 2, 2)
    assert sorted(_texts(out)) == ["good-0", "good-1"]
    rejected = {e["item"]: e["reason"] for e in map(json.loads, (out / REJECTED_NAME).read_text().splitlines())}
    assert set(rejected) == {"corrupt", "sky"}
    assert "ImageDecodeError" in rejected["corrupt"] and "horizon" in rejected["sky"]


def test_interrupted_run_resumes(trained_tiny, tmp_path):
    out, cfg = tmp_path / "pred", PredictConfig(str(trained_tiny.checkpoint), "kitti")
    predict_rows(trained_tiny.shards, out, cfg, _options(items_per_part=1))
    before = _texts(out)
    # As if the run had stopped before its last chunk: no record, no label file, no end files.
    records = sorted((out / JOB_DIR / "_progress").glob("chunk-*.json"))
    records[-1].unlink()
    (out / "cam-b-01.txt").unlink()
    for name in (MANIFEST_NAME, REJECTED_NAME):
        (out / JOB_DIR / name).unlink()
    (out / REJECTED_NAME).unlink()
    result, _ = predict_rows(trained_tiny.shards, out, cfg, _options(items_per_part=1))
    assert result.complete and result.chunks_resumed == 3 and _texts(out) == before
    assert (out / REJECTED_NAME).exists()


def test_workers_give_the_same_output(trained_tiny, tmp_path):
    cfg = PredictConfig(str(trained_tiny.checkpoint), "kitti")
    predict_rows(trained_tiny.shards, tmp_path / "one", cfg, _options(items_per_part=1))
    result, _ = predict_rows(trained_tiny.shards, tmp_path / "two", cfg, _options(items_per_part=1, workers=2))
    assert result.rows == 4 and _texts(tmp_path / "two") == _texts(tmp_path / "one")


def test_work_is_picklable_and_loads_the_model_once(trained_tiny, tmp_path):
    cfg = PredictConfig(str(trained_tiny.checkpoint), "shards")
    work = pickle.loads(pickle.dumps(PredictRow(cfg, tmp_path)))
    assert work.config == cfg
    load_model.cache_clear()
    items = row_index(ShardSet(trained_tiny.shards))
    samples = [s for n, loc in enumerate(items) for s in work(loc, ItemContext.create(n, 0))]
    assert [s.sample_id for s in samples] == [loc.sample_id for loc in items]
    assert load_model.cache_info().misses == 1


def test_output_overlapping_the_input_is_refused(trained_tiny):
    res = CliRunner().invoke(sgv3d, ["predict", str(trained_tiny.checkpoint), str(trained_tiny.shards),
                                     str(trained_tiny.shards / "pred"), "--quiet"])
    assert res.exit_code == 2 and "lies inside the input" in res.output


def test_existing_output_needs_overwrite(trained_tiny, tmp_path):
    (tmp_path / "pred").mkdir()
    args = ["predict", str(trained_tiny.checkpoint), str(trained_tiny.shards), str(tmp_path / "pred"), "--quiet"]
    res = CliRunner().invoke(sgv3d, args)
    assert res.exit_code == 2 and "--overwrite" in res.output
    assert CliRunner().invoke(sgv3d, args + ["--overwrite"]).exit_code == 0


def test_predict_with_the_onnx_file(trained_tiny, exported_tiny, tmp_path):
    """Same options and outputs as with the checkpoint; the top box of every row agrees (the
    near-tied boxes of a one-step model may differ in number after NMS; the full comparison
    with a clear threshold is in tests/det/export/test_onnx.py)."""
    path, _, _ = exported_tiny
    outputs = {}
    for name, model in (("onnx", path), ("ckpt", trained_tiny.checkpoint)):
        res = CliRunner().invoke(sgv3d, ["predict", str(model), str(trained_tiny.shards), str(tmp_path / name),
                                         "--format", "shards", "--viz", "--score-threshold", "0", "--quiet", "--json"])
        assert res.exit_code == 0, res.output
        outputs[name] = {s.sample_id: s.objects for s in ShardSet(tmp_path / name)}
        assert (tmp_path / name / "viz" / "cam-b-00_bev.png").is_file()
    assert outputs["onnx"].keys() == outputs["ckpt"].keys()
    for sid, want in outputs["ckpt"].items():
        got = outputs["onnx"][sid]
        a, b = int(np.argmax(want.score)), int(np.argmax(got.score))
        assert np.abs(want.boxes[a] - got.boxes[b]).max() < 1e-3 and abs(want.score[a] - got.score[b]) < 1e-3


def test_onnx_without_the_extra_says_what_to_install(trained_tiny, tmp_path, monkeypatch):
    model = tmp_path / "model.onnx"
    model.write_bytes(b"\0")
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    res = CliRunner().invoke(sgv3d, ["predict", str(model), str(trained_tiny.shards), str(tmp_path / "p"), "--quiet"])
    assert res.exit_code == 2 and "pip install 'sgv3d[onnx]'" in res.output
    assert not (tmp_path / "p").exists()


def test_incomplete_input_set_is_a_usage_error(trained_tiny, tmp_path):
    (tmp_path / "s").mkdir()
    res = CliRunner().invoke(sgv3d, ["predict", str(trained_tiny.checkpoint), str(tmp_path / "s"), str(tmp_path / "p")])
    assert res.exit_code == 2 and "_manifest.json" in res.output and "Traceback" not in res.output


def test_ctrl_c_leaves_no_label_file_and_eval_refuses_the_folder(trained_tiny, tmp_path, monkeypatch):
    from sgv3d_data.evaluation.inputs import PREDICT_FINISHED_NAME

    out, cfg = tmp_path / "pred", PredictConfig(str(trained_tiny.checkpoint), "kitti", viz=True)
    real, calls = PredictRow.__call__, []

    def interrupted(self, location, ctx):
        calls.append(location)
        if len(calls) == 3:
            raise KeyboardInterrupt  # Ctrl-C while the third row is predicted
        return real(self, location, ctx)

    monkeypatch.setattr(PredictRow, "__call__", interrupted)
    with pytest.raises(KeyboardInterrupt):
        predict_rows(trained_tiny.shards, out, cfg, _options(items_per_part=1))
    monkeypatch.undo()
    assert len(list((out / JOB_DIR / "_progress").glob("chunk-*.json"))) == 2  # two rows were finished ...
    assert not list(out.glob("*.txt")) and not (out / "viz").exists()  # ... and none of them is visible
    eval_args = ["eval", "--gt", str(trained_tiny.shards), "--pred", str(out)]
    refused = CliRunner().invoke(sgv3d, eval_args)
    assert refused.exit_code == 2 and "unfinished prediction folder" in refused.output, refused.output
    assert CliRunner().invoke(sgv3d, [*eval_args, "--allow-partial"]).exit_code == 0
    pseudo = CliRunner().invoke(sgv3d_ssdg, ["pseudo-label", str(trained_tiny.shards), str(out), str(tmp_path / "ps")])
    assert pseudo.exit_code == 2 and "unfinished prediction folder" in pseudo.output, pseudo.output
    result, _ = predict_rows(trained_tiny.shards, out, cfg, _options(items_per_part=1))
    assert result.complete and result.chunks_resumed == 2 and len(_texts(out)) == 4
    assert (out / PREDICT_FINISHED_NAME).is_file() and len(list((out / "viz").glob("*.png"))) == 8
    assert CliRunner().invoke(sgv3d, eval_args).exit_code == 0


def test_an_unfinished_prediction_shard_set_is_refused_unless_allow_partial(trained_tiny, tmp_path, monkeypatch):
    out, cfg = tmp_path / "rows", PredictConfig(str(trained_tiny.checkpoint), "shards")
    real, calls = PredictRow.__call__, []

    def interrupted(self, location, ctx):
        calls.append(location)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, location, ctx)

    monkeypatch.setattr(PredictRow, "__call__", interrupted)
    with pytest.raises(KeyboardInterrupt):
        predict_rows(trained_tiny.shards, out, cfg, _options(items_per_part=1))
    monkeypatch.undo()
    eval_args = ["eval", "--gt", str(trained_tiny.shards), "--pred", str(out), "--json"]
    refused = CliRunner().invoke(sgv3d, eval_args)
    assert refused.exit_code == 2 and "unfinished prediction folder" in refused.output, refused.output
    partial = CliRunner().invoke(sgv3d, [*eval_args, "--allow-partial"])
    assert partial.exit_code == 0, partial.output
    assert len(json.loads(partial.stdout)["missing_predictions"]) == 2  # the two rows not yet predicted
