"""How the weak form reads a force-constant scale, against the truth (issue 13, B9 bias).

For each record: the scale read with the current as the regressor (what the
``force_constant_error`` candidate reports, ``pipeline._current_gain``), read forward
(``_current_gain_forward``), their ratio (the explained share), the coefficient of the
baseline's timing column (``-beta di``, in samples) in the same fit, and the scale and
timing coefficient on the rod-free cart equation (``select.rod_free_target``, what the
finding reports). Replicate-plant
records (``fricq.diagnose.generator``) are read with the benchmark rig's encoders and with
ideal ones (1e-9 m and rad: a measurement of the encoders' part, not a benchmark case);
independent-plant records (``benchmarks/plant2``) as the CLI reads them.

    python benchmarks/diagnose/gain_reading.py --out results_gain_reading.json
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.plant2 import write  # noqa: E402
from fricq.diagnose import pipeline  # noqa: E402
from fricq.diagnose.generator import benchmark_rig, generate  # noqa: E402
from fricq.diagnose.select import lsq, rod_free_target  # noqa: E402
from fricq.io import read_log  # noqa: E402
from fricq.rig import load_rig, stated_keys  # noqa: E402


def readings(base: Any) -> dict[str, float]:
    """Regressor and forward scale, explained share, timing coefficient [samples], and
    the regressor scale and timing coefficient on the rod-free cart equation."""
    wd, mech, eq = base.wd, base.mech, base.eq
    rows = eq.cart_rows
    X = np.column_stack([eq.cart_X[rows], wd.project(mech.beta * wd.i)[rows]])
    coef = lsq(X, eq.cart_y[rows])
    free = lsq(X, rod_free_target(wd, mech, wd.i)[rows])
    share, fwd = pipeline._explained_share(wd, mech, base.t_sel)  # noqa: SLF001
    return {"scale_regressor": round(1.0 - float(coef[-1]), 6),
            "scale_forward": round(fwd, 6), "explained_share": round(share, 6),
            "timing_coef_samples": round(float(coef[4]), 4),
            "scale_rod_free": round(1.0 - float(free[-1]), 6),
            "timing_coef_rod_free": round(float(free[4]), 4)}


def replicate(seeds: list[int], scales: list[float]) -> list[dict[str, Any]]:
    rig0 = benchmark_rig()
    ideal = replace(rig0, sensors=replace(rig0.sensors, x_resolution=1e-9,
                                          theta_resolution=1e-9))
    out = []
    for enc, rig in (("rig", rig0), ("ideal", ideal)):
        for s in scales:
            for seed in seeds:
                rec, _ = generate("B9", seed=seed, rig=rig, parameters={"scale": s})
                base = pipeline._baseline(rec, rig, None, None)  # noqa: SLF001
                row = {"plant": "replicate", "case": "B9", "seed": seed, "encoders": enc,
                       "truth_scale": s, **readings(base)}
                print(row, flush=True)
                out.append(row)
    return out


def plant2(combos: list[str], cases: list[str], seeds: list[int]) -> list[dict[str, Any]]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for combo in combos:
            for case in cases:
                for seed in seeds:
                    csv, tp, rp = write(Path(tmp), combo, case, seed=seed)
                    truth = json.loads(tp.read_text())["parameters"]
                    base = pipeline._baseline(read_log(csv), load_rig(rp), None,  # noqa: SLF001
                                              stated_keys(rp))
                    row = {"plant": "plant2", "combo": combo, "case": case, "seed": seed,
                           "truth_scale": truth.get("scale", 1.0), **readings(base)}
                    print(row, flush=True)
                    out.append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="100,101,102,103,104,105,106,107,108,109")
    ap.add_argument("--scales", default="0.88,0.92,0.96,1.0,1.08",
                    help="replicate scales read on the first seed")
    ap.add_argument("--combos", default="heavy-500-obs1,light-1k-obs1,heavy-2k-dec2-obs2")
    ap.add_argument("--plant2-seeds", default="100,101,102")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    scales = [float(s) for s in a.scales.split(",")]
    rows = replicate(seeds, [0.92]) + replicate(seeds[:1], [s for s in scales if s != 0.92])
    rows += plant2(a.combos.split(","), ["N0", "S9"], [int(s) for s in a.plant2_seeds.split(",")])
    a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
