"""The ``sgv3d`` command group: train, predict, export-onnx, evaluate, self-train."""
from __future__ import annotations

import click

from sgv3d_cli.entry import run
from sgv3d_cli.registry import add_commands

SGV3D_COMMANDS = (
    "sgv3d_cli.sgv3d_train",
    "sgv3d_cli.sgv3d_predict",
    "sgv3d_cli.sgv3d_export_onnx",
    "sgv3d_cli.sgv3d_eval",
    "sgv3d_cli.sgv3d_selftrain",
)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="sgv3d")
def sgv3d():
    """Background-suppressed BEV detector for roadside cameras (SGV3D, CVPR 2024)."""


add_commands(sgv3d, SGV3D_COMMANDS)


def main():
    run(sgv3d, "sgv3d")


if __name__ == "__main__":
    main()
