"""The seed's indices, the comparison on the seed rig, sweeps, robustness and tuning."""

import math

import numpy as np
import pytest

from fricq.compensate import COMPENSATORS
from fricq.compensate.evaluate import (
    INDICES,
    ROBUSTNESS_CASES,
    EvalConfig,
    compare,
    performance,
    robustness,
    run,
    sweep,
    tune,
)
from fricq.errors import UsageError
from fricq.physics.simulate import SimulationResult
from fricq.rig import Rig

SHORT = EvalConfig(duration=12.0, window=4.0)


def _synthetic(theta, x, u_c, u_f, T=0.5e-3):
    rig = Rig()
    n = theta.size
    z = np.zeros(n)
    return SimulationResult(
        t=np.arange(n) * T, i=(u_c + u_f) / rig.mechanics.beta, x=x, theta=theta, xdot=z,
        thetadot=z, x_true=x, theta_true=theta, v_true=z, omega_true=z, friction=z, u_c=u_c,
        u_f=u_f, rig=rig, mode="closed")


def test_indices_of_sines_over_whole_periods_are_exact():
    T, n = 0.5e-3, 40_000  # 20 s; the window is the last 10 s
    t = np.arange(n) * T
    a_deg, a_mm, f = 0.8, 25.0, 0.5  # 5 whole periods in the window
    theta = np.deg2rad(a_deg) * np.sin(2 * np.pi * f * t)
    x = a_mm * 1e-3 * np.cos(2 * np.pi * f * t)
    u_c, u_f = np.full(n, 3.0), np.full(n, -1.0)
    ind = performance(_synthetic(theta, x, u_c, u_f), config=EvalConfig(duration=20.0))
    # IAE of A sin over whole periods: A * 2/pi * window; variance A^2 / 2. The sampled
    # sums equal the integrals to O(T^2) for a smooth periodic signal: 1e-6 relative
    assert ind.angle_iae == pytest.approx(a_deg * 2 / np.pi * 10.0, rel=1e-6)
    assert ind.position_iae == pytest.approx(a_mm * 2 / np.pi * 10.0, rel=1e-6)
    assert ind.angle_var == pytest.approx(a_deg**2 / 2, rel=1e-6)
    assert ind.position_var == pytest.approx(a_mm**2 / 2, rel=1e-6)
    # a constant 2 N command over 20 000 samples: norm = (2 / beta) sqrt(20 000), exact
    assert ind.control_norm == pytest.approx(2.0 / Rig().mechanics.beta * math.sqrt(20_000),
                                             rel=1e-12)
    assert ind.stable


def test_a_fallen_rod_or_a_run_off_the_rail_is_unstable_with_no_numbers():
    n = 40_000
    theta = np.zeros(n)
    theta[-5:] = np.deg2rad(31.0)
    ind = performance(_synthetic(theta, np.zeros(n), np.zeros(n), np.zeros(n)),
                      config=EvalConfig(duration=20.0))
    assert not ind.stable and ind.position_iae is None and ind.value("angle_iae") == math.inf
    x = np.zeros(n)
    x[100] = np.nan
    assert not performance(_synthetic(np.zeros(n), x, np.zeros(n), np.zeros(n))).stable


@pytest.fixture(scope="module")
def seed_comparison():
    return compare(Rig())


def test_compare_covers_every_compensator_with_the_json_contract(seed_comparison):
    d = seed_comparison.to_dict()
    assert [r["name"] for r in d["results"]] == list(COMPENSATORS)
    for r in d["results"]:
        assert {"name", "stable", *INDICES} <= set(r)
        assert isinstance(r["stable"], bool)
        assert all((r[k] is None) == (not r["stable"]) for k in INDICES)


def test_on_the_seed_rig_every_stable_compensator_shrinks_the_limit_cycle(seed_comparison):
    rows = {r.name: r for r in seed_comparison.results}
    none = rows.pop("none")
    # what the simulation shows (docs/compensation.md): the seed's LuGre observer, with
    # e = +u_c in its equation, cancels the controller and the rod falls; every other
    # compensator lowers the position IAE below the uncompensated limit cycle's
    assert not rows.pop("lugre").stable
    for r in rows.values():
        assert r.stable
        assert r.position_iae < none.position_iae


def test_the_model_based_compensators_cut_the_angle_error_the_model_free_ones_do_not(
        seed_comparison):
    rows = {r.name: r for r in seed_comparison.results}
    none = rows["none"].angle_iae
    assert rows["coulomb"].angle_iae < 0.5 * none and rows["karnopp"].angle_iae < 0.5 * none
    assert rows["cr"].angle_iae > 0.8 * none and rows["knocker"].angle_iae > 0.8 * none


def test_lugre_with_the_seed_unstable_gain_is_detected():
    r = run(Rig(), "lugre", options={"k": 0.15}, config=SHORT)
    assert not r.indices.stable and r.indices.control_norm is None


def test_a_parallel_sweep_equals_the_serial_one():
    grid = {"tau": [0.05, 0.1], "n": [2, 3]}
    a = sweep(Rig(), "knocker", grid, config=SHORT, jobs=2)
    b = sweep(Rig(), "knocker", grid, config=SHORT, jobs=1)
    assert a.rows == b.rows and len(a.rows) == 4
    assert a.values == ((0.05, 2), (0.05, 3), (0.1, 2), (0.1, 3))
    assert a.rows[3].settings["hk"] == pytest.approx(0.3)
    assert a.to_dict()["rows"][0]["tau"] == 0.05


def test_a_sweep_checks_every_point_before_running():
    with pytest.raises(UsageError, match="knocker.tau"):
        sweep(Rig(), "knocker", {"tau": [0.05, -1.0]}, config=SHORT, jobs=1)
    with pytest.raises(UsageError, match="knocker.sigma0"):
        sweep(Rig(), "knocker", {"sigma0": [1.0]}, config=SHORT, jobs=1)


def test_robustness_scales_the_model_not_the_plant():
    rb = robustness(Rig(), names=["coulomb"], config=SHORT, jobs=1)
    assert [r.label for r in rb.rows] == ["reference", *ROBUSTNESS_CASES]
    by = {r.label: r for r in rb.rows}
    assert by["Fc -20%"].settings["Fc_pos"] == pytest.approx(0.8 * Rig().friction.Fc_pos)
    assert by["Fs +20%"].settings == by["nominal"].settings  # Coulomb ignores Fs
    assert by["Fs +20%"].position_iae == by["nominal"].position_iae


def test_tune_is_never_worse_than_the_start():
    tr = tune(Rig(), "cr", index="position_iae", maxiter=1, popsize=2, config=SHORT,
              jobs=1)
    assert set(tr.parameters) == set(COMPENSATORS["cr"].TUNABLE)
    assert tr.best.position_iae <= tr.start.position_iae
    assert tr.n_evaluations >= 4


def test_tune_rejects_an_unknown_index():
    with pytest.raises(UsageError, match="index"):
        tune(Rig(), "cr", index="overshoot", config=SHORT, jobs=1)


def test_a_window_longer_than_the_run_is_refused():
    with pytest.raises(UsageError, match="window"):
        run(Rig(), "none", config=EvalConfig(duration=5.0, window=10.0))
