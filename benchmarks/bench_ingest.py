"""Ingest speed and memory: fricq against the bare readers on the same files (run on demand).

Generates one hour of 1 kHz data (3.6 M rows: t, i, x, theta) as a CSV and as ROS bags
(ROS 2 .db3, ROS 2 .mcap, ROS 1 .bag; JointState with x and theta at 1 kHz, Float64 current
at 1 kHz), then measures

* ``fricq.io.read_log(csv)`` against ``pandas.read_csv(csv, engine="pyarrow")``;
* ``fricq.io.read_log(bag)`` (bulk decoding of the fixed-layout topics, issue 17) against a
  bare ``rosbags`` loop that reads and deserialises every message of the same bag, and
  against fricq's own CSV time.

Every read runs in a fresh process, `--repeat` times, the readers of one file taking turns
so that load from other processes falls on both alike. Time: the best run.

Memory: the question is "does reading a log need much more memory than the data it
returns", so the measure is the memory the read itself adds: the peak resident set during
the read minus the resident set just before it (VmHWM, reset through
``/proc/self/clear_refs`` right before the read), the worst run, as a ratio to the size of
the final arrays (t, i, x, theta as float64). Before the reset every process imports the
same libraries (pandas, pyarrow.csv, rosbags with its ROS 1 and ROS 2 type stores,
``fricq.io``), so none of them is counted against any reader. Anything the read imports
on its own *is* counted (fricq's bag reader modules, the mcap library; until issue 17's
memory work, numba and its compiled kernels: 65 MiB for the import alone): a user's first
read pays for it. RSS, not tracemalloc: it also sees memory NumPy or a C library takes
outside Python's allocator and memory freed but not returned to the system.

Targets: CSV time <= 1.5x pandas; each bag <= 5x fricq's CSV time and >= 10x faster than
the rosbags loop (issue 17); memory < 3x the final arrays. The load average is printed at
the start and the end: on a shared machine compare ratios from one run, not times across
runs.

Usage: ``python benchmarks/bench_ingest.py [--rows N] [--repeat N] [--bags db3,mcap,ros1]
[--no-bag] [--keep DIR]`` (``--keep`` reuses the files already in DIR).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import resource
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Who reads which file: the baseline first, then fricq.
_CSV_KINDS = ("pandas", "fricq-csv")
_BAGS = ("db3", "mcap", "ros1")
_LABELS = {
    "pandas": 'pandas.read_csv(engine="pyarrow")',
    "fricq-csv": "fricq read_log, CSV",
    "rosbags-db3": "rosbags read + deserialise, ROS 2 .db3",
    "fricq-db3": "fricq read_log, ROS 2 .db3",
    "rosbags-mcap": "rosbags read + deserialise, ROS 2 .mcap",
    "fricq-mcap": "fricq read_log, ROS 2 .mcap",
    "rosbags-ros1": "rosbags read + deserialise, ROS 1 .bag",
    "fricq-ros1": "fricq read_log, ROS 1 .bag",
}


def _peak_mb() -> float:
    """Peak resident set size of this process since the last reset [MiB].

    VmHWM, not ``ru_maxrss``: the latter survives ``exec`` and so would report the parent's
    peak (it held the generated data) in every spawned child, and it cannot be reset.
    """
    with open("/proc/self/status") as fh:
        line = next(x for x in fh if x.startswith("VmHWM:"))
    return int(line.split()[1]) / 1024.0


def _current_rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20


def _reset_peak() -> bool:
    """Set VmHWM to the current resident set (Linux >= 4.0); False where that is refused."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        return False
    return True


def _job(kind: str, path: str, out: Any) -> None:
    """Run one read in a fresh process; send (seconds, peak growth MiB, array MiB, reset)."""
    import warnings

    import pandas as pd  # imported before the baseline RSS is taken, as are the readers
    import pyarrow.csv  # noqa: F401
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    get_typestore(Stores.ROS2_HUMBLE)
    get_typestore(Stores.ROS1_NOETIC)

    from fricq.errors import DataWarning
    from fricq.io import parse_mapping, read_log
    from fricq.io._writers import BAG_MAPPING

    warnings.simplefilter("ignore", DataWarning)
    base = _current_rss_mb()
    reset = _reset_peak()
    t0 = time.perf_counter()
    nbytes = 0
    if kind == "pandas":
        df = pd.read_csv(path, engine="pyarrow")
        nbytes = int(df.memory_usage(index=False).sum())
    elif kind.startswith("rosbags"):
        ros1 = kind.endswith("ros1")
        store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        with AnyReader([Path(path)], default_typestore=store) as reader:
            for conn, _, raw in reader.messages():
                reader.deserialize(raw, conn.msgtype)
    else:
        mapping = parse_mapping(BAG_MAPPING) if kind != "fricq-csv" else None
        rec = read_log(path, mapping)
        nbytes = sum(v.nbytes for v in rec.signals().values())
    elapsed = time.perf_counter() - t0
    out.send((elapsed, _peak_mb() - base, nbytes / 2**20, reset))


@dataclass
class _Result:
    """Best time and worst peak memory over the runs of one reader."""

    seconds: float = float("inf")
    peak_mb: float = 0.0
    arrays_mb: float = 0.0
    runs: int = 0
    reset: bool = True

    def add(self, seconds: float, peak_mb: float, arrays_mb: float, reset: bool) -> None:
        self.seconds = min(self.seconds, seconds)
        self.peak_mb = max(self.peak_mb, peak_mb)
        self.arrays_mb = arrays_mb
        self.runs += 1
        self.reset = self.reset and reset


def _run_once(kind: str, path: Path) -> tuple[float, float, float, bool]:
    ctx = mp.get_context("spawn")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_job, args=(kind, str(path), send))
    proc.start()
    result = recv.recv()
    proc.join()
    return result  # type: ignore[no-any-return]


def _measure(kinds: tuple[str, ...], path: Path, repeat: int) -> dict[str, _Result]:
    """Run the readers of one file in turn, `repeat` rounds, each read in a fresh process."""
    results = {k: _Result() for k in kinds}
    for r in range(repeat):
        for kind in kinds:
            seconds, peak, arrays, reset = _run_once(kind, path)
            results[kind].add(seconds, peak, arrays, reset)
            print(f"  round {r + 1}: {kind:12s} {seconds:7.3f} s, peak {peak:5.0f} MiB",
                  flush=True)
    return results


def _generate(rows: int, folder: Path, bags: tuple[str, ...]) -> tuple[Path, dict[str, Path]]:
    """Write the CSV and the bags into `folder`, reusing files already there (``--keep``)."""
    from fricq.io import Recording, write_csv
    from fricq.io._writers import write_bag

    k = np.arange(rows)
    t = 1_700_000_000.0 + k * 1e-3
    rng = np.random.default_rng(0)
    rec = Recording(
        t=t,
        i=np.where((k // 500) % 2 == 0, 0.5, -0.5) + 0.01 * rng.standard_normal(rows),
        x=0.03 * np.sin(2 * np.pi * 0.2 * k * 1e-3),
        theta=0.05 * np.cos(2 * np.pi * 0.9 * k * 1e-3),
    )
    csv_path = folder / f"hour-{rows}.csv"
    if not csv_path.exists():
        t0 = time.perf_counter()
        write_csv(rec, csv_path)
        size = csv_path.stat().st_size / 2**20
        print(f"generated {rows} rows: CSV {size:.0f} MiB in {time.perf_counter() - t0:.1f} s")
    out = {}
    for kind in bags:
        bag_path = folder / (f"hour-{rows}.bag" if kind == "ros1" else f"hour-{rows}_{kind}")
        if not bag_path.exists():
            t0 = time.perf_counter()
            write_bag(rec, bag_path, kind=kind, i_every=1)
            print(f"generated the {kind} bag in {time.perf_counter() - t0:.1f} s")
        out[kind] = bag_path
    return csv_path, out


def _table(results: dict[str, _Result]) -> list[str]:
    head = "| read | time [s], best | peak RSS growth [MiB], worst | final arrays [MiB] |"
    rows = [head + " peak/arrays |", "|---|---|---|---|---|"]
    for kind, res in results.items():
        arrays = f"{res.arrays_mb:.0f}" if res.arrays_mb else "-"
        ratio = f"{res.peak_mb / res.arrays_mb:.2f}" if res.arrays_mb else "-"
        rows.append(
            f"| {_LABELS[kind]} | {res.seconds:.3f} | {res.peak_mb:.0f} | {arrays} | {ratio} |"
        )
    return rows


def _verdict(value: float, limit: float, *, strict: bool) -> str:
    ok = value < limit if strict else value <= limit
    return "met" if ok else "MISSED"


def _ratios(results: dict[str, _Result]) -> list[str]:
    lines = []
    if "pandas" in results:
        b, f = results["pandas"], results["fricq-csv"]
        r = f.seconds / b.seconds
        lines.append(
            f"CSV time  : fricq / pandas = {f.seconds:.3f} / {b.seconds:.3f} s = {r:.2f}"
            f" (target <= 1.5: {_verdict(r, 1.5, strict=False)})"
        )
    csv = results["fricq-csv"]
    for bag in _BAGS:
        if f"fricq-{bag}" not in results:
            continue
        f, b = results[f"fricq-{bag}"], results[f"rosbags-{bag}"]
        to_csv = f.seconds / csv.seconds
        speedup = b.seconds / f.seconds
        mem = f.peak_mb / f.arrays_mb
        lines += [
            f"{bag:4s} time  : fricq / fricq CSV = {f.seconds:.3f} / {csv.seconds:.3f} s"
            f" = {to_csv:.2f} (target <= 5: {_verdict(to_csv, 5.0, strict=False)});"
            f" rosbags loop / fricq = {b.seconds:.3f} / {f.seconds:.3f} s = {speedup:.1f}"
            f" (target >= 10: {_verdict(-speedup, -10.0, strict=False)})",
            f"{bag:4s} memory: fricq peak / final arrays = {f.peak_mb:.0f} / {f.arrays_mb:.0f} MiB"
            f" = {mem:.2f} (target < 3: {_verdict(mem, 3.0, strict=True)});"
            f" rosbags loop peak {b.peak_mb:.0f} MiB",
        ]
    return lines


def main(argv: list[str] | None = None) -> int:
    """Generate the files, run the readers and print the table and the ratios."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=3_600_000, help="samples (default 1 h at 1 kHz)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per reader (default 3)")
    ap.add_argument("--bags", default=",".join(_BAGS), help="bag kinds (default db3,mcap,ros1)")
    ap.add_argument("--no-bag", action="store_true", help="only the CSV readers")
    ap.add_argument("--no-baseline", action="store_true",
                    help="skip pandas and the rosbags loops (fricq only)")
    ap.add_argument("--keep", type=Path, help="write the files here, keep and reuse them")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    bags = () if args.no_bag else tuple(b for b in args.bags.split(",") if b)
    with tempfile.TemporaryDirectory(prefix="fricq-bench-") as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        csv_path, bag_paths = _generate(args.rows, folder, bags)
        kinds = _CSV_KINDS[1:] if args.no_baseline else _CSV_KINDS
        results = _measure(kinds, csv_path, args.repeat)
        for bag, path in bag_paths.items():
            bkinds = (f"fricq-{bag}",) if args.no_baseline else (f"rosbags-{bag}", f"fricq-{bag}")
            results |= _measure(bkinds, path, args.repeat)
    load1 = os.getloadavg()
    print(f"\n{args.rows} rows, {args.repeat} runs per reader, each in a fresh process;"
          f" load average (1 min) {load0[0]:.1f} at the start, {load1[0]:.1f} at the end"
          f" ({os.cpu_count()} CPUs):\n")
    print("\n".join(_table(results)))
    print()
    if not args.no_baseline:
        print("\n".join(_ratios(results)))
    if not all(r.reset for r in results.values()):
        print("note: VmHWM could not be reset; peaks include the imports (upper bounds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
