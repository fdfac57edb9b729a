"""Interval coverage over simulated seeds (issue 15, target 3; the 50-seed table of every
method is ``benchmarks/bench_identify_coverage.py``)."""

import numpy as np

from fricq.identify import KarnoppLS
from fricq.physics import simulate
from fricq.rig import Rig, Sensors

TRUTH = {"Fc_pos": 5.0, "Fc_neg": 9.0, "Fv_pos": 30.0, "Fv_neg": 25.0}  # seed Table 3.1


def test_karnopp_ls_95_percent_intervals_cover_the_truth_in_85_percent_of_seeds():
    # fricq's simulator is a plant the regression does not import: the seed rig with
    # IP02 encoders, a 50 Hz observer and 0.65 N of current noise, 20 seeds of 20 s
    rig = Rig(sensors=Sensors(current_noise=0.02))
    covered = {k: 0 for k in TRUTH}
    n = 20
    for seed in range(n):
        lean = np.deg2rad(0.05 + 0.05 * (seed % 10))
        rec = simulate(rig, duration=20.0, seed=seed, x0=(0.0, lean, 0.0, 0.0)
                       ).to_recording()
        res = KarnoppLS(n_boot=200).identify(rec, rig)
        for k, v in TRUTH.items():
            lo, hi = res.intervals[k]
            assert lo <= res.params[k] <= hi
            covered[k] += lo <= v <= hi
    for k, c in covered.items():
        assert c >= 0.85 * n, (k, c)
