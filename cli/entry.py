"""The entry point of the ``ssdg`` and ``sgv3d`` commands: one meaning per exit code.

The codes are those of the README's table: 0 done; 1 done with rejected inputs, a failed
check or nothing produced; 2 a usage error, an unreadable input set or an unsafe output
(``click.UsageError`` and ``options.InputSetError``); 130 interrupted.

Ctrl-C must stop a run even when the command was started with SIGINT ignored (a
background job of a non-interactive shell inherits that), so :func:`run` installs
Python's default handler before it starts.
"""
from __future__ import annotations

import signal
import sys

import click

EXIT_INTERRUPTED = 130


def how_to_resume(prog_name: str, args: list[str]) -> str:
    """What to run to complete an interrupted command: ``sgv3d train`` continues with ``--resume``,
    every other command when rerun as it was.

    >>> how_to_resume("sgv3d", ["train", "masked", "--out", "runs/tiny"])
    'rerun it with --resume to continue from its last checkpoint'
    >>> how_to_resume("ssdg", ["import", "data/synth", "shards/train"])
    'rerun the same command to complete it'
    """
    if prog_name == "sgv3d" and args[:1] == ["train"] and "--resume" not in args:
        return "rerun it with --resume to continue from its last checkpoint"
    return "rerun the same command to complete it"


def run(group: click.Command, prog_name: str) -> None:
    """Run ``group`` (a command group, or one command such as the demo) on ``sys.argv`` and exit
    with the code of the table above."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        rv = group.main(prog_name=prog_name, standalone_mode=False)
    except click.Abort:
        click.echo(f"{prog_name}: interrupted; finished work is kept: {how_to_resume(prog_name, sys.argv[1:])}",
                   err=True)
        sys.exit(EXIT_INTERRUPTED)
    except click.ClickException as err:
        err.show()
        sys.exit(err.exit_code)
    sys.exit(rv if isinstance(rv, int) else 0)
