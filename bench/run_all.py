"""`make bench`: run every speed benchmark in this folder, one after the other.

The generalisation benchmark (`heterologous.py`, hours on a CPU), its ablations and the
convergence curves (`convergence.py`, hours too) have their own targets, `make
bench-generalization`, `make bench-ablations` and `make bench-convergence`. Each benchmark prints its side-by-side ratios; copy them
into docs/benchmarks.md with the machine they ran on.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SKIP = {"run_all.py", "heterologous.py", "heterologous_ablations.py",  # make bench-generalization, bench-ablations
        "convergence.py",  # make bench-convergence
        "gpu_check.py"}  # gpu_check: its own command on a GPU machine


def main() -> int:
    failed = []
    for script in sorted(Path(__file__).parent.glob("*.py")):
        if script.name in SKIP or script.name.startswith("_"):
            continue
        print(f"\n=== {script.name} ===", flush=True)
        if subprocess.call([sys.executable, str(script)]) != 0:
            failed.append(script.name)
    if failed:
        print(f"\nfailed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
