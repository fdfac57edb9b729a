"""identify on the independent plant (benchmarks/plant2): per-seed errors of ``karnopp_ls``.

Run: ``python benchmarks/bench_identify_plant2.py [--combos a,b] [--seeds 11-20]
[--duration 30] [--cache DIR] [--options JSON]``. Each N0 record is written the way the
test writes it (``benchmarks.plant2.write``), read back and identified with the defaults
(or the ``karnopp_ls`` options given); the table gives
the relative error of Fc± and Fv± against the plant's own parameters, the analysis rate
and the chosen thresholds, and the SHA-256 of the CSV (to tell a changed record from a
changed estimate). Target (issue 15, target 4): Fc within 2 %, Fv within 5 %.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
from pathlib import Path

from benchmarks.plant2 import write
from fricq.identify import identify
from fricq.io import read_log
from fricq.rig import load_rig

NAMES = ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg")


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = (int(s) for s in text.split("-"))
        return list(range(lo, hi + 1))
    return [int(s) for s in text.split(",")]


def run(combo: str, seed: int, duration: float, cache: Path,
        options: dict[str, object] | None = None) -> dict[str, object]:
    """One record: errors [relative], rate and thresholds, the CSV's hash."""
    stem = cache / f"{combo}_N0_{seed}"
    csv = stem.with_suffix(".csv")
    truth_path, rig_path = stem.with_suffix(".truth.json"), stem.with_suffix(".rig.toml")
    if not (csv.exists() and truth_path.exists() and rig_path.exists()):
        csv, truth_path, rig_path = write(cache, combo, "N0", seed=seed, duration=duration)
    truth = json.loads(truth_path.read_text())["rig"]
    # the Fs search does not touch Fc, Fv (the answer's come from the regression)
    report = identify(read_log(csv), load_rig(rig_path), methods=("karnopp_ls",),
                      options={"karnopp_ls": options or {}}, fs_search=False)
    params = report.answer.parameters
    diag = report.methods["karnopp_ls"].diagnostics
    out: dict[str, object] = {name: params[name].value / truth[name] - 1.0 for name in NAMES}
    out["sha"] = hashlib.sha256(csv.read_bytes()).hexdigest()[:12]
    out["rate"] = diag.get("rate_hz", float("nan"))
    out["delay"] = diag.get("command_delay_s") or float("nan")
    out["thr"] = (diag.get("threshold_pos", float("nan")), diag.get("threshold_neg",
                                                                    float("nan")))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--combos", default="light-1k-obs1,heavy-2k-dec2-obs2")
    ap.add_argument("--seeds", default="11-20")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--cache", default="", help="directory to keep the records in")
    ap.add_argument("--options", default="{}",
                    help='karnopp_ls options as JSON, e.g. \'{"delay": false}\'')
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(args.cache or tmp)
        cache.mkdir(parents=True, exist_ok=True)
        options = json.loads(args.options)
        for combo in args.combos.split(","):
            print(f"{combo}, N0, {args.duration:g} s, karnopp_ls {options or 'defaults'}")
            print("seed  Fc+      Fc-      Fv+      Fv-      rate   thr+ mm/s thr- mm/s "
                  "delay ms csv")
            worst = dict.fromkeys(NAMES, 0.0)
            for seed in _seeds(args.seeds):
                r = run(combo, seed, args.duration, cache, options)
                errs = " ".join(f"{100 * float(r[k]):+7.2f}%" for k in NAMES)
                thr = r["thr"]
                print(f"{seed:4d} {errs} {float(r['rate']):6.0f} {1e3 * thr[0]:9.2f} "
                      f"{1e3 * thr[1]:9.2f} {1e3 * float(r['delay']):8.3f} {r['sha']}", flush=True)
                for k in NAMES:
                    worst[k] = max(worst[k], abs(float(r[k])))
            print("max |err|: " + ", ".join(f"{k} {100 * w:.1f} %" for k, w in worst.items()))


if __name__ == "__main__":
    main()
