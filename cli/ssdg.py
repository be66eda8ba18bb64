"""The ``ssdg`` command group: semi-supervised data generation (one module per command)."""
from __future__ import annotations

import click

from sgv3d_cli.entry import run
from sgv3d_cli.registry import add_commands

SSDG_COMMANDS = (
    "sgv3d_cli.ssdg_import",
    "sgv3d_cli.ssdg_import_video",
    "sgv3d_cli.ssdg_calibrate",
    "sgv3d_cli.ssdg_inspect",
    "sgv3d_cli.ssdg_preview",
    "sgv3d_cli.ssdg_export_kitti",
    "sgv3d_cli.ssdg_synth",
    "sgv3d_cli.ssdg_synth_camera",
    "sgv3d_cli.ssdg_extract_bg",
    "sgv3d_cli.ssdg_pseudo_label",
    "sgv3d_cli.ssdg_segment",
    "sgv3d_cli.ssdg_rectify",
    "sgv3d_cli.ssdg_compose",
)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="sgv3d")
def ssdg():
    """Semi-supervised data generation for roadside 3D detection (SGV3D, CVPR 2024)."""


add_commands(ssdg, SSDG_COMMANDS)


def main():
    run(ssdg, "ssdg")


if __name__ == "__main__":
    main()
