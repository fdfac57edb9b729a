"""Pieces behind delay, lag and pivot on the light rig (docs/diagnose.md, Catalogue).

Each is checked against an independent reference: the lag against a fine-step integration
of the continuous filter, the edge angle against the true angle of a simulated swing, the
profile cap against the costs it is read from.
"""

import numpy as np

from fricq.diagnose.catalogue import _first_order
from fricq.diagnose.residuals import edge_angle
from fricq.diagnose.select import SHOOT_CAP, _shooting_cap


def _held_lag_mean(i: np.ndarray, tau: float, dt: float, sub: int = 400) -> np.ndarray:
    # the continuous lag y' = (i_k - y) / tau on each hold, integrated exactly per
    # sub-step and averaged by the trapezoid rule: a reference independent of the formula
    h = dt / sub
    a = np.exp(-h / tau)
    y = float(i[0])
    out = np.empty(i.size)
    for k, u in enumerate(i):
        ys = np.empty(sub + 1)
        ys[0] = y
        for j in range(sub):
            ys[j + 1] = u + (ys[j] - u) * a
        out[k] = 0.5 * (ys[0] + ys[-1]) / sub + ys[1:-1].sum() / sub
        y = float(ys[-1])
    return out


def test_first_order_is_the_mean_of_the_lag_over_each_hold():
    rng = np.random.default_rng(1)
    i = rng.normal(size=300)  # a chattering held command, as on the light rig
    dt = 1e-3
    for tau in (0.5e-3, 3e-3, 12e-3):
        ref = _held_lag_mean(i, tau, dt)
        assert np.max(np.abs(_first_order(i, tau, dt) - ref)) < 1e-5
    # the former output, the value at the end of each hold, is off by far more
    a = np.exp(-dt / 3e-3)
    end = np.empty(i.size)
    y = i[0]
    for k, u in enumerate(i):
        y = a * y + (1 - a) * u
        end[k] = y
    assert np.std(end - _held_lag_mean(i, 3e-3, dt)) > 0.05


def test_edge_angle_recovers_the_swing_between_counts():
    # a slow rod swing plus the motion the cart's chatter drives (theta'' = r x''),
    # through a floor-type encoder with its edges at a random phase
    dt, q, r = 1e-3, 2 * np.pi / 4096, 2.3
    t = np.arange(0, 20, dt)
    rng = np.random.default_rng(2)
    x = 0.01 * np.sin(2 * np.pi * 0.7 * t)
    for f in rng.uniform(20, 80, 6):
        x = x + 1e-4 * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    theta = 2.5 * q * np.sin(2 * np.pi * 0.9 * t + 0.3) + r * (x - 0.01 * np.sin(
        2 * np.pi * 0.7 * t))
    phase = 0.37
    counts = (np.floor(theta / q - phase) + phase) * q
    xq = np.floor(x / 2.275e-5) * 2.275e-5
    # resampling noise far below a count (as interpolating a log onto its grid leaves)
    counts = counts + 1e-12 * rng.normal(size=t.size)
    est = edge_angle(counts, xq, r)
    core = slice(1000, -1000)

    def rms(e):
        e = e[core]
        return float(np.std(e - e.mean()))

    assert rms(est - theta) < 0.15 * q
    assert rms(est - theta) < 0.4 * rms(counts - theta)
    # an angle that is not quantised comes back nearly unchanged
    assert rms(edge_angle(theta, x, r) - theta) < 0.02 * q


def test_shooting_cap_follows_the_best_model_not_the_baseline():
    rng = np.random.default_rng(3)
    base = rng.exponential(2.0, 400)          # a large effect left out: median ~1.4
    good = rng.exponential(0.09, 400)         # the effect at its value
    good[:6] = 500.0                          # a few segments lost from a poor start
    costs = np.vstack([base * 0.8, good, base * 0.5])
    cap = _shooting_cap(base, costs)
    assert np.isclose(cap, max(SHOOT_CAP, 12 * np.median(good)))
    assert cap < 12 * np.median(base) / 5
    # near the quantisation floor the fixed cap holds
    assert _shooting_cap(np.full(50, 0.05), np.full((3, 50), 0.04)) == SHOOT_CAP
