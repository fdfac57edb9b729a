"""Compensator speed: real-time factor of a 60 s closed loop per compensator, and a
100-configuration sweep over both cores.

Run: ``python benchmarks/bench_compensate.py``. Targets (compensation issue): every
compensator at >= 500x real time; the sweep spread over both cores.
"""

from __future__ import annotations

import os

from bench_simulator import best_of  # benchmarks/ is on sys.path when run as a script

from fricq.compensate import COMPENSATORS, make_compensator
from fricq.compensate.evaluate import EvalConfig, sweep
from fricq.physics import simulate
from fricq.rig import Rig


def main() -> None:
    rig = Rig()
    # the seed's LuGre gain diverges on this rig (docs/compensation.md), and arithmetic on
    # the diverged, non-finite state is slow: the stable sign of the correction is timed too
    variants = [(n, {}) for n in COMPENSATORS] + [
        ("lugre", {"k": -0.05}), ("cr", {"direction": "delta"}),
        ("knocker", {"direction": "delta"})]
    for name, options in variants:
        comp = make_compensator(name, rig.friction, rig.mechanics, options)
        simulate(rig, duration=1.0, compensator=comp)  # warm-up: load the cached kernels
        t = best_of(lambda comp=comp: simulate(rig, duration=60.0, compensator=comp))
        label = name + "".join(f" ({k}={v})" for k, v in options.items())
        print(f"{label:28s} 60 s closed loop: {t * 1e3:6.1f} ms -> {60.0 / t:5.0f}x real time "
              "(target >= 500x)")
    grid = {"sigma0": [500.0 + 100.0 * i for i in range(10)],
            "k": [-0.01 * j for j in range(10)]}
    config = EvalConfig()  # 30 s runs, the comparison's
    serial = best_of(lambda: sweep(rig, "lugre", grid, config=config, jobs=1), repeat=2)
    parallel = best_of(lambda: sweep(rig, "lugre", grid, config=config, jobs=2), repeat=2)
    print(f"sweep of 100 LuGre settings x 30 s: {serial:.2f} s serial, {parallel:.2f} s on 2 "
          f"processes ({serial / parallel:.2f}x, {100 * 30.0 / parallel:.0f}x real time "
          f"aggregate, {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
