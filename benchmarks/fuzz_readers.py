"""Fuzz campaign over every reader (issue 18): mutants of every fixture format, run through
``fricq inspect``, ``fricq convert`` and (for mutants that still read) ``fricq identify``.

Mutants come from :mod:`tests.fuzz.corpus` (deterministic: the same files on every run).
Each command runs in process through ``fricq.cli.main(argv)`` with a timer; a run that
times out is repeated in a fresh interpreter with a timeout (a hang is counted only if
that one is killed too). Printed: runs, named errors, internal errors, hangs, tracebacks,
inputs modified, errors not one line or not naming the file, and the peak resident set
growth against the target of 2x the largest input + 200 MB; per seed format as well.
The UDP part sends random, truncated and oversized datagrams to the fake driver and to
the FRQ1 runner's socket (see ``tests/fuzz/test_udp_fuzz.py``).

Usage: ``python benchmarks/fuzz_readers.py [--per-kind N] [--identify N] [--timeout S]
[--keep DIR] [--only SEED,...]``. The defaults make >= 2000 mutants.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.fuzz.corpus import (  # noqa: E402
    FIXTURES,
    SEEDS,
    Tally,
    make_mutants,
    peak_rss_mb,
    run_one,
    special_inputs,
)

#: backstop: named errors that the io dispatch wrapped from a parser's own exception
#: (ROS bag / MCAP / Parquet readers: those readers could name the chunk themselves).
VERDICTS = ("ok", "named", "internal", "hang", "traceback", "modified", "unnamed", "multiline")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-kind", type=int, default=26, help="mutants per seed and kind")
    ap.add_argument("--identify", type=int, default=150,
                    help="identify runs on mutants that convert read (spread over seeds)")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds before a hang")
    ap.add_argument("--keep", type=Path, default=None, help="keep the mutants here")
    ap.add_argument("--only", default="", help="comma-separated seed names")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # counted as lines by the runs themselves
    only = {s for s in args.only.split(",") if s}
    seeds = [s for s in SEEDS if not only or s.name in only]
    work = args.keep or Path(tempfile.mkdtemp(prefix="fricq-fuzz-"))
    work.mkdir(parents=True, exist_ok=True)
    rig = FIXTURES / "limit_cycle" / "rig.toml"
    out = work / "_out" / "out.csv"
    out.parent.mkdir(exist_ok=True)

    # the command line imports lazily: run each command once on a good log first, so the
    # libraries (pandas, pyarrow, scipy, numba and its cached kernels) are in the baseline
    # and the growth measures what the mutants cost
    from fricq.cli import main as _warm

    good = FIXTURES / "limit_cycle" / "seed_rig_40s.csv.gz"
    for argv in (["inspect", str(good)], ["convert", str(good), "-o", str(out)],
                 ["identify", str(good), "--rig", str(rig)]):
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            _warm(argv)
    out.unlink(missing_ok=True)

    tally = Tally()
    baseline = peak_rss_mb()
    largest = 0
    mutants = 0
    readable = []
    t0 = time.perf_counter()
    for seed in seeds:
        for m in make_mutants(seed, work, args.per_kind):
            mutants += 1
            size = sum(f.stat().st_size for f in m.path.rglob("*") if f.is_file()) \
                if m.path.is_dir() else m.path.stat().st_size
            largest = max(largest, size)
            for command in ("inspect", "convert"):
                o = run_one(m, command, out, rig, args.timeout)
                tally.add(o)
                if command == "convert" and o.verdict == "ok":
                    readable.append(m)
        print(f"{seed.name}: {sum(tally.per_seed.get(seed.name, {}).values())} runs,"
              f" {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    for m in special_inputs(work):
        mutants += 1
        for command in ("inspect", "convert"):
            tally.add(run_one(m, command, out, rig, min(args.timeout, 20.0)))
    step = max(1, len(readable) // max(1, args.identify))
    for m in readable[::step][: args.identify]:
        tally.add(run_one(m, "identify", out, rig, args.timeout))
    elapsed = time.perf_counter() - t0
    growth = peak_rss_mb() - baseline
    budget = 2 * largest / 2**20 + 200
    c = tally.counts
    print(f"fuzz_readers: {mutants} mutants, {tally.runs} runs in {elapsed:.0f} s")
    print(f"{'format':14s}" + "".join(f"{v:>10s}" for v in VERDICTS) + "  backstop")
    for name, counts in tally.per_seed.items():
        print(f"{name:14s}" + "".join(f"{counts.get(v, 0):10d}" for v in VERDICTS)
              + f"{tally.backstop.get(name, 0):10d}")
    print(f"{'all':14s}" + "".join(f"{c.get(v, 0):10d}" for v in VERDICTS))
    print(f"peak memory growth {growth:.0f} MB (largest input {largest / 2**20:.2f} MB,"
          f" target <= {budget:.0f} MB): {'met' if growth <= budget else 'NOT met'}")
    bad = {v: n for v, n in c.items() if v not in ("ok", "named")}
    print("target row: " + ", ".join(f"{v} {c.get(v, 0)}" for v in VERDICTS[2:]))
    for verdict, examples in tally.examples.items():
        print(f"-- {verdict}:")
        for e in examples[:15]:
            print("   " + " ".join(e.split())[:400])
    return 1 if bad or growth > budget else 0


if __name__ == "__main__":
    sys.exit(main())
