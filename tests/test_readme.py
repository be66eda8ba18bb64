"""The README's command blocks run, in order, in one folder, as a new user would run them.

Each ```bash line is one ``ssdg`` / ``sgv3d`` command, run in-process through click (the
same code path as the installed commands, without a second interpreter per line); each
```python block is executed. The world is made smaller and training shorter through the
commands' own documented options, appended to the README's (the last value of an option
wins): see :data:`SMALLER`. A block whose first line starts with :data:`LEFT_OUT` is not
run; the line says why, in the README itself.
"""
from __future__ import annotations

import re
import shlex
from pathlib import Path

from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg

README = Path(__file__).resolve().parents[1] / "README.md"
LEFT_OUT = "# not run by tests/test_readme.py: "
GROUPS = {"ssdg": ssdg, "sgv3d": sgv3d}
#: Options appended to a README command (program, subcommand) to keep the test small.
SMALLER = {
    ("ssdg", "synth"): ["--frames", "4", "--size", "320x180"],
    ("sgv3d", "train"): ["--epochs", "1"],
    ("ssdg", "compose"): ["--images-per-background", "4"],
    ("sgv3d", "selftrain"): ["--rounds", "1", "--epochs", "1", "--student-epochs", "1", "--images-per-background", "4"],
}


def readme_blocks(text: str) -> list[tuple[str, str]]:
    """``(language, body)`` of every fenced ```bash / ```python block, in order."""
    return [(m[1], m[2]) for m in re.finditer(r"^```(bash|python)\n(.*?)^```", text, re.S | re.M)]


def test_the_readme_blocks_run_in_order(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = readme_blocks(README.read_text())
    left_out = [body.splitlines()[0][len(LEFT_OUT):] for _, body in blocks if body.startswith(LEFT_OUT)]
    commands = 0
    for language, body in blocks:
        if body.startswith(LEFT_OUT):
            continue
        if language == "python":
            exec(compile(body, str(README), "exec"), {"__name__": "readme"})
            continue
        for line in body.splitlines():
            args = shlex.split(line, comments=True)
            if not args:
                continue
            assert args[0] in GROUPS, f"README line runs {args[0]!r}, which this test cannot: {line}"
            result = CliRunner().invoke(GROUPS[args[0]], args[1:] + SMALLER.get(tuple(args[:2]), []))
            assert result.exit_code == 0, f"{line}\n{result.output}"
            commands += 1
    assert commands >= 20 and all(left_out)  # every block left out says why
    assert (tmp_path / "runs" / "st" / "ap_per_round.png").is_file() and (tmp_path / "metrics.json").is_file()
