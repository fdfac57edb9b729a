"""Coverage of fricq identify's 95 % intervals over simulated seeds (issue 15, target 3).

Each seed is a closed-loop limit cycle of fricq's simulator (the seed rig, Karnopp friction
of seed Table 3.1, IP02 encoders, 50 Hz velocity filter, 0.02 A current noise, a different
initial lean and noise seed), a plant the identification methods do not import. For every
method and parameter the table prints how often its interval holds the truth, how often
the method (or a cross-method check) says the estimate is biased, and how often one of
the two holds: the target is >= 85 % in the last column.

    PYTHONPATH=$PWD python benchmarks/bench_identify_coverage.py [N_SEEDS] [DURATION_S]
"""

from __future__ import annotations

import sys
import time
from collections import defaultdict

import numpy as np

from fricq.identify import identify
from fricq.physics import simulate
from fricq.rig import Rig, Sensors

TRUTH = {"Fs_pos": 6.0, "Fs_neg": 10.0, "Fc_pos": 5.0, "Fc_neg": 9.0, "Fv_pos": 30.0,
         "Fv_neg": 25.0}


def flagged(rep, method: str, name: str) -> bool:
    """The report says `method`'s `name` is biased: a failed check distrusts it, its
    bootstrap replicates sat to one side of it, or the method states a known bias."""
    if (method, name) in rep.answer.distrusted():
        return True
    diag = rep.methods[method].diagnostics
    return name in diag.get("bootstrap_bias", {}) or name in diag.get("biased", {})


def main(n_seeds: int = 50, duration: float = 20.0) -> None:
    rig = Rig(sensors=Sensors(current_noise=0.02))
    stats: dict[tuple[str, str], list[tuple[bool, bool, float]]] = defaultdict(list)
    t0 = time.perf_counter()
    for seed in range(n_seeds):
        lean = np.deg2rad(0.05 + 0.5 * (seed % 10) / 10)
        rec = simulate(rig, duration=duration, seed=seed, x0=(0.0, lean, 0.0, 0.0)
                       ).to_recording()
        rep = identify(rec, rig, fs_search=False)
        for method, res in rep.methods.items():
            if res.status != "ok":
                continue
            for name, value in res.params.items():
                if name in TRUTH and name in res.intervals:
                    lo, hi = res.intervals[name]
                    stats[(method, name)].append((lo <= TRUTH[name] <= hi,
                                                  flagged(rep, method, name),
                                                  100 * (value / TRUTH[name] - 1)))
        for name, p in rep.answer.parameters.items():
            if name in TRUTH and p.value is not None and p.lo is not None:
                stats[("model", name)].append((p.lo <= TRUTH[name] <= p.hi, bool(p.bias),
                                               100 * (p.value / TRUTH[name] - 1)))
    took = time.perf_counter() - t0
    print(f"{n_seeds} seeds x {duration:g} s, {took:.0f} s")
    print(f"{'method':18s} {'param':7s} {'n':>3s} {'covers':>7s} {'flagged':>8s} "
          f"{'either':>7s} {'mean err':>9s} {'max |err|':>9s}")
    for (method, name), rows in sorted(stats.items()):
        cov = np.array([r[0] for r in rows])
        flag = np.array([r[1] for r in rows])
        err = np.array([r[2] for r in rows])
        print(f"{method:18s} {name:7s} {len(rows):3d} {100 * cov.mean():6.0f}% "
              f"{100 * flag.mean():7.0f}% {100 * (cov | flag).mean():6.0f}% "
              f"{err.mean():+8.1f}% {np.abs(err).max():8.1f}%")


if __name__ == "__main__":
    main(*(int(sys.argv[1]) if len(sys.argv) > 1 else 50,),
         *((float(sys.argv[2]),) if len(sys.argv) > 2 else ()))
