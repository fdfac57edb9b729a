"""``fricq diagnose`` on the independent plant (benchmarks/plant2), per rig and sensor chain.

Every record is written as a user's rig would write it (CSV, a rig TOML with only what a
user knows) and diagnosed the way the CLI does it (``read_log``, ``load_rig``, the keys the
rig file states). Per combination it prints: the null's ``nothing_missing`` count, each
catalogue effect's named-first count (the first finding is it, or lists it as an equal
alternative) with its parameter error and the count within tolerance, and the outside
effect's ``unexplained`` count with the error of the frequency it locates.

    python benchmarks/diagnose/run_plant2.py                       # the issue's full table
    python benchmarks/diagnose/run_plant2.py --combos light-1k-obs1 --cases N0,S4 --seeds 3
    python benchmarks/diagnose/run_plant2.py --table               # print results only

Resumable: each finished run is appended to ``--out`` at once, and runs already there
(same combo, case, seed, duration, B) are skipped, so an interrupted table is completed by
running the same command again.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.plant2 import CASES, COMBOS, write  # noqa: E402
from fricq.diagnose import diagnose  # noqa: E402
from fricq.errors import FricqError  # noqa: E402
from fricq.io import read_log  # noqa: E402
from fricq.rig import load_rig, stated_keys  # noqa: E402

#: Default combinations of the table (the issue asks for at least three).
DEFAULT_COMBOS = ("heavy-2k-dec2-obs2", "light-1k-obs1", "light-2k-dec4-obs2-novel")


def _named(finding: dict[str, Any], case: Any) -> bool:
    names = {case.effect, *case.alternatives_ok}
    return finding["effect"] in names or case.effect in finding["alternatives"]


def _errors(finding: dict[str, Any], case: Any, truth: dict[str, float]) -> dict[str, float]:
    params = finding["parameters"]
    if finding["effect"] != case.effect:
        params = finding.get("alternative_parameters", {}).get(case.effect, {})
    out = {}
    for key in case.tolerance:
        if key not in params:
            continue
        est, true = params[key], truth[key]
        if key == "scale":  # the error is in 1 - scale
            est, true = 1.0 - est, 1.0 - true
        out[key] = abs(est - true) / abs(true)
    return out


def run_one(combo: str, case_name: str, seed: int, duration: float, n_boot: int,
            workdir: Path) -> dict[str, Any]:
    """Write, diagnose and score one record."""
    case = CASES[case_name]
    csv, truth_path, rig_path = write(workdir, combo, case_name, seed=seed, duration=duration)
    truth = json.loads(truth_path.read_text())
    rec, rig = read_log(csv), load_rig(rig_path)
    t0 = time.perf_counter()
    try:
        res = diagnose(rec, rig, n_boot=n_boot, seed=seed,
                       given=stated_keys(rig_path)).to_dict()
    except FricqError as err:
        # what the CLI would refuse (exit 2), e.g. a pivot torque that stops the limit
        # cycle: a row that scores nothing, not the end of the table
        return {"combo": combo, "case": case_name, "seed": seed, "duration": duration,
                "n_boot": n_boot, "verdict": "refused", "reason": str(err),
                "seconds": round(time.perf_counter() - t0, 1), "findings": [],
                "ok": False, "within": False}
    seconds = time.perf_counter() - t0
    ev = res["evidence"]
    f = res["findings"]
    row: dict[str, Any] = {
        "combo": combo, "case": case_name, "seed": seed, "duration": duration,
        "n_boot": n_boot, "verdict": res["verdict"], "seconds": round(seconds, 1),
        "findings": [(x["effect"], x["parameters"], x["alternatives"]) for x in f],
        "null": ev["null"]["kind"], "floor_ratio": ev["floor_ratio"],
        "bootstrap_null_max": ev["bootstrap_null_max"], "sanity": ev["sanity"]["flags"],
        "line": ev.get("residual_line"), "sensor_chain": res["sensor_chain"]}
    if case.effect is None:
        row["ok"] = res["verdict"] == "nothing_missing"
    elif case.expect == "unexplained":
        line = ev.get("unexplained_where", {}).get("periodic_in_time")
        row["ok"] = res["verdict"] == "unexplained"
        if line:
            row["param_error"] = {"frequency": abs(line["frequency_hz"]
                                                   - truth["parameters"]["frequency"])
                                  / truth["parameters"]["frequency"]}
    else:
        row["ok"] = bool(f) and _named(f[0], case)
        if row["ok"]:
            row["param_error"] = _errors(f[0], case, truth["parameters"])
    errs = row.get("param_error", {})
    row["within"] = bool(errs) and all(errs[k] <= case.tolerance[k] for k in errs)
    return row


def table(rows: list[dict[str, Any]]) -> str:
    """The per-combination table."""
    out = []
    for combo in dict.fromkeys(r["combo"] for r in rows):
        rs = [r for r in rows if r["combo"] == combo]
        out.append(f"\n{combo}  ({COMBOS[combo].chain.name}; rig {COMBOS[combo].rig.name})")
        out.append(f"  {'case':4s} {'effect':28s} {'n':>3s} {'score':>12s} "
                   f"{'param err (med)':>16s} {'within tol':>10s} {'s/run':>6s}  verdicts")
        for name, case in CASES.items():
            cr = [r for r in rs if r["case"] == name]
            if not cr:
                continue
            n = len(cr)
            ok = sum(r["ok"] for r in cr)
            label = ("nothing_missing" if case.effect is None else
                     "unexplained" if case.expect == "unexplained" else "named")
            errs = [max(r["param_error"].values()) for r in cr if r.get("param_error")]
            med = f"{100 * np.median(errs):.0f} %" if errs else "-"
            within = sum(r["within"] for r in cr) if case.effect else 0
            verdicts = ",".join(sorted({r["verdict"][:5] + (":" + r["findings"][0][0][:10]
                                                            if r["findings"] else "")
                                        for r in cr}))
            out.append(f"  {name:4s} {case.effect or '(null)':28s} {n:3d} "
                       f"{ok:3d}/{n:<2d} {label[:7]:7s} {med:>16s} "
                       f"{(f'{within}/{n}' if case.effect else ''):>10s} "
                       f"{np.mean([r['seconds'] for r in cr]):6.1f}  {verdicts}")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--combos", default=",".join(DEFAULT_COMBOS))
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--seeds", type=int, default=10, help="seeds per effect case")
    ap.add_argument("--null-seeds", type=int, default=20, help="seeds of the null")
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--boot", type=int, default=19)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).with_name("results_plant2.json"))
    ap.add_argument("--table", action="store_true", help="only print the table of --out")
    args = ap.parse_args()
    rows = json.loads(args.out.read_text()) if args.out.exists() else []
    if args.table:
        print(table(rows))
        return
    done = {(r["combo"], r["case"], r["seed"], r["duration"], r["n_boot"]) for r in rows}
    jobs = []
    for combo in args.combos.split(","):
        for name in args.cases.split(","):
            n = args.null_seeds if CASES[name].effect is None else args.seeds
            jobs += [(combo, name, args.first_seed + s) for s in range(n)]
    jobs = [j for j in jobs if (*j, args.duration, args.boot) not in done]
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with tempfile.TemporaryDirectory() as tmp:
        for k, (combo, name, seed) in enumerate(jobs, 1):
            row = run_one(combo, name, seed, args.duration, args.boot, Path(tmp))
            rows.append(row)
            args.out.write_text(json.dumps(rows, indent=1, default=float))
            print(f"[{k}/{len(jobs)}] {combo} {name} seed {seed}: {row['verdict']} "
                  f"{[f[0] for f in row['findings']]} {row.get('param_error', '')} "
                  f"({row['seconds']} s)", flush=True)
    print(table(rows))


if __name__ == "__main__":
    main()
