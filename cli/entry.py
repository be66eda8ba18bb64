"""The entry point of the ``ssdg`` and ``sgv3d`` commands: one meaning per exit code.

=====  ==============================================================================
code   meaning
=====  ==============================================================================
0      done
1      done, but some inputs were rejected (listed in ``OUT/_rejected.jsonl``), a
       check failed, or the step produced nothing (the message says why)
2      usage error, or an input set that cannot be read (missing manifest, damaged
       part file, unreadable dataset), or an output that would overwrite an input
130    interrupted (Ctrl-C / SIGINT); a rerun of the same command completes the work
=====  ==============================================================================

Ctrl-C must stop a run even when the command was started with SIGINT ignored (a
background job of a non-interactive shell inherits that), so :func:`run` installs
Python's default handler before it starts.
"""
from __future__ import annotations

import signal
import sys

import click

EXIT_INTERRUPTED = 130


def run(group: click.Group, prog_name: str) -> None:
    """Run ``group`` on ``sys.argv`` and exit with the code of the table above."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        rv = group.main(prog_name=prog_name, standalone_mode=False)
    except click.Abort:
        click.echo(f"{prog_name}: interrupted; rerun the same command to complete the work", err=True)
        sys.exit(EXIT_INTERRUPTED)
    except click.ClickException as err:
        err.show()
        sys.exit(err.exit_code)
    sys.exit(rv if isinstance(rv, int) else 0)
