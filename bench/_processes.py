"""Run a benchmark's independent pieces as child processes, N at a time.

On a 2-core CPU two single-threaded trainings get more done than one two-threaded one, so
the benchmarks train their seeds (and ablation variants) in separate processes, each with
``cores / N`` threads, or the ``OMP_NUM_THREADS`` this process was given (when other work
shares the machine). A child is this script again with extra arguments that make it run
one piece and write its result file.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path


def run_in_processes(pieces: list, command_of, parallel: int) -> dict:
    """Run every piece's command, ``parallel`` at a time; ``{piece: its JSON result}``.

    ``command_of(piece)`` returns ``(argv, result_path, log_path)``: the child's arguments
    after the Python executable, the JSON file it writes and the file its output goes to.
    Raises SystemExit naming the log of the first piece that fails.
    """
    threads = os.environ.get("OMP_NUM_THREADS") or str(max(1, (os.cpu_count() or 1) // parallel))
    env = dict(os.environ, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
    results, running, pending = {}, [], list(pieces)
    while pending or running:
        while pending and len(running) < parallel:
            piece = pending.pop(0)
            argv, path, log = command_of(piece)
            Path(log).parent.mkdir(parents=True, exist_ok=True)
            with open(log, "w") as stream:
                proc = subprocess.Popen([sys.executable, *argv], env=env, stdout=stream, stderr=subprocess.STDOUT)
            running.append((piece, Path(path), log, proc))
        time.sleep(5)
        for item in [r for r in running if r[3].poll() is not None]:
            running.remove(item)
            piece, path, log, proc = item
            if proc.returncode != 0:
                raise SystemExit(f"{piece} failed (exit {proc.returncode}); see {log}")
            results[piece] = json.loads(path.read_text())
    return results
