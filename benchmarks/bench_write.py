"""Write speed of ``fricq simulate`` output (issue 16 item 2): the writers alone and end to end.

Simulates 600 s of the default rig at 2 kHz (1.2 M rows, t, i, x, theta, xdot, thetadot),
then times, best of ``--repeat``:

* each writer alone on that recording: the columnar CSV with the compiled formatter (the
  default, :mod:`fricq.io._fastfloat`, two threads), with pyarrow's formatter and with
  Python ``repr``, Parquet, MCAP, and the former ``DataFrame.to_csv`` writer for
  comparison; each file is read back and compared bit for bit (and the default CSV byte for
  byte with pyarrow's);
* ``fricq simulate --duration 600 -o run.EXT`` end to end in a fresh process (start-up,
  kernel, writing), as the real-time factor 600 s / wall time, for CSV both with the kernels
  compiled ahead of time (:mod:`fricq._aot`, the default once built; built first here if
  missing) and on numba's JIT (``FRICQ_AOT=0``), run in turn; and where the time goes in a
  fresh process (the CSV is written while the simulation runs, so "simulate + write" is
  compared with the kernel alone). Target: >= 300x for CSV.

The machine load (``os.getloadavg``) is printed with the tables: on a shared machine the
times scale with it.

Usage: ``python benchmarks/bench_write.py [--duration S] [--repeat N] [--no-cli]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _timing import best_of

#: Run in a fresh interpreter: where the end-to-end time of ``fricq simulate`` goes.
_PHASES = """
import json, sys, time
t0 = time.perf_counter()
import fricq.cli.simulate_cmds
t1 = time.perf_counter()
from fricq.physics.simulate import simulate, simulate_to_file
from fricq.rig import Rig
rig = Rig()
simulate(rig, duration=0.01)
t2 = time.perf_counter()
simulate_to_file(rig, sys.argv[2], duration=float(sys.argv[1]))
t3 = time.perf_counter()
simulate(rig, duration=float(sys.argv[1]))
t4 = time.perf_counter()
print(json.dumps({"import the command": t1 - t0, "kernel load (AOT, or numba start-up)": t2 - t1,
                  "simulate + write": t3 - t2, "(kernel alone, not in total)": t4 - t3}))
import gc
gc.freeze()  # as fricq.cli.main does before the process exits
"""


def _phases(duration: float, out: Path) -> dict[str, float]:
    """Seconds per phase of one fresh-process simulate-and-write, plus interpreter start."""
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", _PHASES, f"{duration:g}", str(out)],
                         check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    phases: dict[str, float] = json.loads(run.stdout.strip().splitlines()[-1])
    alone = phases.pop("(kernel alone, not in total)")
    wall -= alone
    return {"interpreter start + exit": wall - sum(phases.values()), **phases, "total": wall,
            "(kernel alone)": alone}


def _run_timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU (user + sys) seconds of one run of `cmd`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _ensure_aot() -> None:
    """Build the ahead-of-time kernels (fricq._aot) first, as a second run would find them."""
    from fricq import _aot

    if os.environ.get("FRICQ_AOT", "1") != "0" and _aot.module() is None:
        t0 = time.perf_counter()
        print(f"  building the ahead-of-time kernels: {_aot.build()} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)


def _same(a: object, b: object) -> bool:
    sa, sb = a.signals(), b.signals()  # type: ignore[attr-defined]
    return sa.keys() == sb.keys() and all(
        sa[k].tobytes() == np.asarray(sb[k], dtype=np.float64).tobytes() for k in sa
    )


def main(argv: list[str] | None = None) -> int:
    """Run the writers and the CLI and print one table with the ratios."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="simulated time [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs per writer (best is kept)")
    ap.add_argument("--no-cli", action="store_true", help="skip the end-to-end CLI runs")
    args = ap.parse_args(argv)

    from fricq.io import read_log
    from fricq.io._bulk_write import write_csv_columns, write_mcap, write_output
    from fricq.physics.simulate import simulate
    from fricq.rig import Rig

    rig = Rig()
    simulate(rig, duration=1.0)  # compile or load the kernel
    t0 = time.perf_counter()
    rec = simulate(rig, duration=args.duration).to_recording(source="bench")
    kernel = time.perf_counter() - t0
    print(f"simulate {args.duration:g} s: {rec.n_samples} rows in {kernel:.2f} s (kernel)")
    rows: list[tuple[str, float, bool]] = []
    with tempfile.TemporaryDirectory(prefix="fricq-write-") as tmp:
        d = Path(tmp)
        writers = {
            "CSV, compiled formatter (default)": ("a.csv", lambda p: write_csv_columns(rec, p)),
            "CSV, pyarrow formatter": (
                "a2.csv", lambda p: write_csv_columns(rec, p, engine="pyarrow")),
            "CSV, repr": ("b.csv", lambda p: write_csv_columns(rec, p, engine="repr")),
            "CSV, DataFrame.to_csv (before)": (
                "c.csv", lambda p: rec.to_frame().to_csv(p, index=False)),
            "Parquet": ("d.parquet", lambda p: write_output(rec, p)),
            "MCAP (CDR samples)": ("e.mcap", lambda p: write_mcap(rec, p)),
        }
        for label, (name, fn) in writers.items():
            p = d / name
            secs = best_of(lambda fn=fn, p=p: fn(p), repeat=args.repeat)
            same = _same(rec, read_log(p))
            rows.append((label, secs, same))
            print(f"  {label}: {secs:.2f} s, read back identical: {same}", flush=True)
        same_text = (d / "a.csv").read_bytes() == (d / "a2.csv").read_bytes()
        print(f"  default CSV byte-identical to pyarrow's: {same_text}", flush=True)
        cli: list[tuple[str, float, float]] = []
        where: dict[str, dict[str, float]] = {}
        if not args.no_cli:
            _ensure_aot()
            # (label, extension, extra environment); the variants run in turn in each
            # repeat, so a change of the machine load hits them alike
            variants = [("csv", "csv", {}), ("csv, FRICQ_AOT=0 (numba JIT)", "csv",
                                             {"FRICQ_AOT": "0"}),
                        ("parquet", "parquet", {}), ("mcap", "mcap", {})]
            runs: dict[str, list[tuple[float, float]]] = {v[0]: [] for v in variants}
            for _ in range(args.repeat):
                for label, ext, extra in variants:
                    cmd = [sys.executable, "-c", "import sys; from fricq.cli import main;"
                           " sys.exit(main())", "simulate", "--duration", f"{args.duration:g}",
                           "-o", str(d / f"sim.{ext}"), "--quiet"]
                    runs[label].append(_run_timed(cmd, {**os.environ, **extra}))
            for label, _ext, _extra in variants:
                wall, cpu = min(runs[label])
                cli.append((label, wall, cpu))
                print(f"  fricq simulate -o sim.{label}: {wall:.2f} s wall, {cpu:.2f} s CPU",
                      flush=True)
            for ext in ("csv", "parquet", "mcap"):
                phases = where[ext] = _phases(args.duration, d / f"phases.{ext}")
                print("    where it goes: " + ", ".join(f"{k} {v:.2f} s"
                                                       for k, v in phases.items()), flush=True)
    n = rec.n_samples
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"\n{n} rows ({args.duration:g} s at {n / args.duration:.0f} Hz), best of"
          f" {args.repeat}, load average {load} on {os.cpu_count()} cores:\n")
    print("| writer | time [s] | rows/s | real-time factor of writing | read back identical |")
    print("|---|---|---|---|---|")
    for label, secs, same in rows:
        print(f"| {label} | {secs:.2f} | {n / secs:,.0f} | {args.duration / secs:.0f}x |"
              f" {'yes' if same else 'NO'} |")
    if cli:
        print("\n| fricq simulate end to end | wall [s] | CPU [s] | real-time factor | target |")
        print("|---|---|---|---|---|")
        for label, secs, cpu in cli:
            rtf = args.duration / secs
            verdict = ("met" if rtf >= 300 else "MISSED") if label.startswith("csv") else "-"
            print(f"| -o sim.{label} | {secs:.2f} | {cpu:.2f} | {rtf:.0f}x | >= 300x: {verdict} |")
        walls = {label: (secs, cpu) for label, secs, cpu in cli}
        jit, aot = walls["csv, FRICQ_AOT=0 (numba JIT)"], walls["csv"]
        print(f"\nCSV, compiled ahead of time vs numba JIT, same run: wall x{jit[0] / aot[0]:.2f},"
              f" CPU x{jit[1] / aot[1]:.2f} faster")
        keys = list(next(iter(where.values())))
        print("\n| where the time goes [s] (fresh process) | "
              + " | ".join(f"-o sim.{e}" for e in where) + " |")
        print("|---|" + "---|" * len(where))
        for k in keys:
            print(f"| {k} | " + " | ".join(f"{where[e][k]:.2f}" for e in where) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
