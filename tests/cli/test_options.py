"""One set of options: shared options agree everywhere, every option is explained."""
from __future__ import annotations

import doctest
import importlib

import click
import pytest
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg
from tests.shard_fixtures import mixed_samples, write_shard_set

ALL = [(group, name, cmd) for group in (ssdg, sgv3d) for name, cmd in sorted(group.commands.items())]


def _options(cmd) -> dict[str, click.Option]:
    return {p.name: p for p in cmd.params if isinstance(p, click.Option)}


@pytest.mark.parametrize("group, name, cmd", ALL, ids=[f"{g.name} {n}" for g, n, _ in ALL])
def test_every_option_has_help_and_shows_its_default(group, name, cmd):
    for option in _options(cmd).values():
        assert option.help, f"{group.name} {name} {option.opts[0]} has no help text"
        if not (option.is_flag or option.required or option.multiple):
            shown = option.show_default or "[default:" in option.help
            assert shown, f"{group.name} {name} {option.opts[0]} does not show its default"


@pytest.mark.parametrize("option", ["t_conf", "t_iou", "max_height_diff", "images_per_background", "segmenter",
                                    "fg_threshold", "preset", "no_bsm", "seed", "overwrite", "json_mode", "quiet"])
def test_a_shared_option_is_the_same_wherever_it_appears(option):
    found = [(f"{g.name} {n}", _options(c)[option]) for g, n, c in ALL if option in _options(c)]
    assert len(found) >= 2, found
    first_name, first = found[0]
    for where, other in found[1:]:
        assert other.opts == first.opts, (first_name, where)
        assert repr(other.type) == repr(first.type), (first_name, where, other.type, first.type)
        if option != "seed":  # `sgv3d train --seed` defaults to the preset's seed
            assert other.default == first.default, (first_name, where)


def test_seed_only_where_it_changes_the_result():
    with_seed = sorted(f"{g.name} {n}" for g, n, c in ALL if "seed" in _options(c))
    assert with_seed == ["sgv3d selftrain", "sgv3d train", "ssdg compose", "ssdg synth"]


def test_selftrain_has_json_and_overwrite():
    options = _options(sgv3d.commands["selftrain"])
    assert {"json_mode", "overwrite", "fg_threshold"} <= set(options) and "t_fg" not in options


def test_segment_with_no_options_runs(tmp_path):
    shards = write_shard_set(tmp_path / "s", [s for s in mixed_samples() if len(s.objects)][:2])
    result = CliRunner().invoke(ssdg, ["segment", str(shards), str(tmp_path / "out"), "-q", "--json"])
    assert result.exit_code == 0, result.output
    assert '"rows": 2' in result.stdout


@pytest.mark.parametrize("module", ["sgv3d_cli.options", "sgv3d_data.output_guard", "sgv3d_data.geometry.ground",
                                    "sgv3d_data.outdir"])
def test_docstring_examples(module):
    assert doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS).failed == 0


def test_help_texts_say_what_the_command_has():
    from click.testing import CliRunner

    from sgv3d_cli.sgv3d import sgv3d

    eval_help = CliRunner().invoke(sgv3d, ["eval", "--help"]).output
    assert "95 % bootstrap" in eval_help and "%%" not in eval_help
    selftrain_help = CliRunner().invoke(sgv3d, ["selftrain", "--help"]).output
    assert "--resume" not in selftrain_help  # selftrain has no --resume: its --preset help does not name one


def test_rectify_and_selftrain_share_one_height_mode_default():
    from sgv3d_cli.selftrain import SelfTrainConfig, selftrain_config
    from sgv3d_cli.sgv3d_selftrain import command as selftrain
    from sgv3d_cli.ssdg_rectify import command as rectify

    defaults = {c.name: {p.name: p.default for p in c.params}["height_mode"] for c in (rectify, selftrain)}
    assert defaults == {"rectify": "ray", "selftrain": "ray"}
    assert SelfTrainConfig().rectify.height_mode == selftrain_config().rectify.height_mode == "ray"


def test_selftrain_offers_the_training_and_ssdg_options_of_train_and_compose():
    from sgv3d_cli.selftrain import selftrain_config
    from sgv3d_cli.sgv3d_selftrain import command as selftrain

    names = {p.name for p in selftrain.params}
    assert {"batch_size", "lr", "sources_per_image", "score_threshold"} <= names
    config = selftrain_config(batch_size=3, lr=1e-3, sources_per_image=5, score_threshold=0.2)
    assert config.teacher.train.batch_size == config.student.train.batch_size == 3
    assert config.teacher.train.lr == config.student.train.lr == 1e-3
    assert config.compose.sources_per_image == 5 and config.score_threshold == 0.2
