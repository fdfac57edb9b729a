"""Start-up time of the ``fricq`` command (issue 16 target: <= 0.3 s), run on demand.

    python benchmarks/bench_cli_startup.py [REPEAT]

Runs ``python -m fricq --help`` and ``python -m fricq rig show`` REPEAT times each (default
7) in fresh interpreters and prints the best and median wall time, the CPU time of the best
run, and the bare interpreter's start-up for scale. The best run is the one least disturbed
by other load on the machine.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
TARGET_S = 0.3


def _time(args: list[str]) -> tuple[float, float]:
    """Wall and CPU (user + sys) seconds of one run of `args`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL, cwd=ROOT,
                   env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(repeat: int = 7) -> None:
    cases = {"python -c pass": [sys.executable, "-c", "pass"],
             "fricq --help": [sys.executable, "-m", "fricq", "--help"],
             "fricq rig show": [sys.executable, "-m", "fricq", "rig", "show"]}
    for name, args in cases.items():
        runs = [_time(args) for _ in range(repeat)]
        best = min(runs)
        med = statistics.median(w for w, _ in runs)
        flag = "" if name.startswith("python") else (
            "  meets <= 0.3 s" if best[0] <= TARGET_S else "  ABOVE 0.3 s")
        print(f"{name:16s} best {best[0]:.3f} s (cpu {best[1]:.3f} s), median {med:.3f} s"
              f"{flag}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
