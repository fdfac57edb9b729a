"""Each compensator's equation against a hand computation, tick by tick."""

import math
import tracemalloc

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from fricq.compensate import COMPENSATORS, make_compensator
from fricq.errors import UsageError
from fricq.physics import holding_force, simulate
from fricq.rig import FrictionParams, Mechanics, Rig

T = 0.5e-3
MECH = Mechanics()
FR = FrictionParams()  # seed Table 3.1: Fs 6/10, Fc 5/9, Fv 30/25, DV 0.002


def build(name, **options):
    return make_compensator(name, FR, MECH, options)


def newtons(comp, x=0.0, th=0.0, v=0.0, om=0.0, u_c=0.0):
    return comp.step(x, th, v, om, u_c, T) * MECH.beta


def test_coulomb_adds_the_level_of_the_velocity_sign():
    c = build("coulomb")
    assert newtons(c, v=0.01) == pytest.approx(5.0, abs=1e-12)
    assert newtons(c, v=-1e-9) == pytest.approx(-9.0, abs=1e-12)
    assert newtons(c, v=0.0) == 0.0


def test_karnopp_outside_the_band_is_coulomb_plus_viscous():
    c = build("karnopp")
    assert newtons(c, v=0.05) == pytest.approx(5.0 + 30.0 * 0.05, abs=1e-12)
    assert newtons(c, v=-0.002) == pytest.approx(-9.0 - 25.0 * 0.002, abs=1e-12)


def test_karnopp_inside_the_band_holds_the_push_with_the_rod_reaction():
    c = build("karnopp")
    th, om, u_c = 0.05, 0.8, 2.0
    # independent truth: the physics module's holding force (numpy, not the kernel)
    f_h = float(holding_force(MECH, np.array([u_c]), np.array([th]), np.array([om]))[0])
    assert f_h != pytest.approx(u_c, abs=0.01)  # the rod term matters at this lean
    assert newtons(c, th=th, om=om, v=0.001, u_c=u_c) == pytest.approx(f_h, rel=1e-12)
    # beyond break-away: the static level, per direction
    assert newtons(c, v=0.0, u_c=50.0) == pytest.approx(6.0, abs=1e-12)
    assert newtons(c, v=-0.0019, u_c=-50.0) == pytest.approx(-10.0, abs=1e-12)


def test_karnopp_on_a_plain_axis_tests_the_push_alone():
    c = make_compensator("karnopp", FR, Mechanics(m=0.0), {})
    assert c.step(0.0, 0.3, 0.0, 2.0, 3.0, T) * MECH.beta == pytest.approx(3.0, abs=1e-12)


SIGMA1 = 2 * math.sqrt(1100.0)


def _lugre_by_hand(v, u_c, *, k=0.05, fc_hz=0.2, s0=1100.0, s1=SIGMA1, vs=0.004 / 0.6):
    """The observer in plain Python: scipy's Butterworth + lfilter for e, solve_ivp for z."""
    b, a = scipy.signal.butter(1, 2.0 * fc_hz * T)  # Wn normalised to Nyquist = 1/(2T)
    e = scipy.signal.lfilter(b, a, u_c)
    z, forces = 0.0, []
    for vk, ek in zip(v, e, strict=True):
        fs, fc, fv = (6.0, 5.0, 30.0) if vk >= 0 else (10.0, 9.0, 25.0)
        g = (fc + (fs - fc) * math.exp(-((vk / vs) ** 2))) / s0

        def rhs(_t, zz, vk=vk, ek=ek, g=g):
            return [vk - abs(vk) * zz[0] / g - k * ek]

        forces.append(s0 * z + s1 * rhs(0, [z])[0] + fv * vk)
        z = scipy.integrate.solve_ivp(rhs, (0, T), [z], rtol=1e-12, atol=1e-15).y[0, -1]
    return np.array(forces)


def test_lugre_observer_matches_the_equations_integrated_by_hand():
    rng = np.random.default_rng(1)
    v = np.concatenate([[0.0, 0.0], rng.normal(0, 0.02, 8), [1e-300, -1e-12]])
    u_c = rng.normal(0, 10, v.size)
    c = build("lugre")
    got = np.array([newtons(c, v=vk, u_c=uk) for vk, uk in zip(v, u_c, strict=True)])
    # solve_ivp at rtol 1e-12 against the exact exponential step: the forces agree to
    # ~1e-9 N; sigma0 z amplifies z's integration error by 1100
    np.testing.assert_allclose(got, _lugre_by_hand(v, u_c), rtol=0, atol=1e-8)


def test_lugre_observer_stays_finite_as_the_velocity_decays_to_zero():
    c = build("lugre")
    out = [newtons(c, v=0.01 * 0.5**n, u_c=5.0) for n in range(1100)]
    assert np.all(np.isfinite(out))


def test_cr_pushes_the_static_level_in_the_direction_of_the_control():
    c = build("cr")
    assert newtons(c, u_c=0.3) == pytest.approx(6.0, abs=1e-12)
    assert newtons(c, u_c=-0.3) == pytest.approx(-10.0, abs=1e-12)
    assert newtons(c, u_c=0.0) == 0.0
    assert newtons(build("cr", amplitude=1.5), u_c=2) == pytest.approx(9.0, abs=1e-12)


def test_cr_unfiltered_delta_follows_the_tick_to_tick_change():
    c = build("cr", direction="delta", wn=0.0)
    u = [1.0, 3.0, 2.0, 2.0, 5.0]
    got = [newtons(c, u_c=uk) for uk in u]
    assert got == pytest.approx([6.0, 6.0, -10.0, 0.0, 6.0], abs=1e-12)


def test_cr_filtered_delta_follows_a_butterworth_on_the_resampled_control():
    wn, n_block = 0.25, 20  # 100 Hz from 2 kHz
    c = build("cr", direction="delta", wn=wn, fs_filter=100.0, order=4)
    rng = np.random.default_rng(2)
    u = np.cumsum(rng.normal(0, 1, 40 * n_block))
    got = np.array([newtons(c, u_c=uk) for uk in u])
    # independent truth: block means, scipy's sosfilt, sign of the sample difference, held
    y = scipy.signal.sosfilt(scipy.signal.butter(4, wn, output="sos"),
                             u.reshape(-1, n_block).mean(axis=1))
    d = np.sign(np.diff(np.concatenate([[0.0], y])))
    expected = np.zeros(u.size)
    for j, dj in enumerate(d):
        level = 6.0 if dj > 0 else -10.0 if dj < 0 else 0.0
        expected[(j + 1) * n_block - 1:(j + 2) * n_block - 1] = level
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_knocker_pulses_tau_wide_every_hk_in_the_direction_of_the_control():
    c = build("knocker", tau=0.05, hk=0.10)
    got = np.array([newtons(c, u_c=1.0) for _ in range(600)])
    on = got != 0
    # 100 ticks on, 100 off, from the first tick (tau = 100 T, hk = 200 T)
    expected = (np.arange(600) % 200) < 100
    np.testing.assert_array_equal(on, expected)
    assert np.all(got[on] == pytest.approx(6.0, abs=1e-12))
    assert newtons(build("knocker"), u_c=-2.0) == pytest.approx(-10.0, abs=1e-12)


def test_knocker_delta_compares_with_the_control_at_the_previous_pulse_start():
    c = build("knocker", tau=0.05, n=2, direction="delta")
    u = np.concatenate([np.full(200, 4.0), np.full(200, 1.0), np.full(200, 3.0)])
    got = np.array([newtons(c, u_c=uk) for uk in u])
    assert np.all(got[:200] == 0.0)  # the first pulse has no reference
    # second pulse (ticks 200-299): u(t) - u(t_p) = 1 - 4 < 0; third: 3 - 1 > 0
    assert np.all(got[200:300] == pytest.approx(-10.0)) and np.all(got[300:400] == 0.0)
    assert np.all(got[400:500] == pytest.approx(6.0))


@pytest.mark.parametrize("name", list(COMPENSATORS))
def test_step_returns_amperes_and_reset_restores_the_start(name):
    c = build(name)
    inputs = [(0.001, 0.01, 0.02 * np.sin(k), 0.1, 5.0 * np.cos(0.3 * k)) for k in range(300)]
    first = [c.step(*a, T) for a in inputs]
    c.reset()
    again = [c.step(*a, T) for a in inputs]
    assert first == again
    if name != "none":
        assert 0 < max(map(abs, first)) < 20.0 / MECH.beta  # amperes, not newtons


@pytest.mark.parametrize("name", list(COMPENSATORS))
def test_step_allocates_nothing(name):
    c = build(name)
    c.step(0.0, 0.0, 0.01, 0.0, 1.0, T)  # compile / load outside the measurement
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for k in range(1000):
        c.step(0.0, 0.001, 0.01 * (-1) ** k, 0.0, float(k % 7 - 3), T)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    # the two snapshots themselves hold a few hundred bytes of bookkeeping; one float per
    # call kept alive would be 24 kB
    assert grown < 2000


@pytest.mark.parametrize("name", [n for n in COMPENSATORS if n != "none"])
def test_the_simulator_runs_the_same_kernel_as_step(name):
    rig = Rig()
    c = build(name, **({"direction": "delta"} if name in ("cr", "knocker") else {}))
    res = simulate(rig, duration=2.0, compensator=c)
    c.reset()
    replay = [c.step(res.x[k], res.theta[k], res.xdot[k], res.thetadot[k], res.u_c[k], T)
              * MECH.beta for k in range(res.t.size)]
    # the same machine code on the same inputs; only step's N -> A -> N round trip
    # rounds (1 ulp)
    np.testing.assert_allclose(res.u_f, replay, rtol=1e-15, atol=1e-15)
    assert np.any(res.u_f != 0)


@pytest.mark.parametrize(("name", "options", "key"), [
    ("nonesuch", {}, "compensator"),
    ("coulomb", {"Fs_pos": 1.0}, "coulomb.Fs_pos"),
    ("coulomb", {"Fc_pos": -1.0}, "coulomb.Fc_pos"),
    ("lugre", {"sigma0": 0.0}, "lugre.sigma0"),
    ("lugre", {"k": "big"}, "lugre.k"),
    ("cr", {"direction": "up"}, "cr.direction"),
    ("cr", {"wn": 1.0}, "cr.wn"),
    ("cr", {"order": 9}, "cr.order"),
    ("knocker", {"tau": 0.1, "hk": 0.05}, "knocker.hk"),
    ("knocker", {"hk": 0.2, "n": 2}, "knocker.hk"),
])
def test_bad_options_raise_a_rig_error_naming_the_option(name, options, key):
    with pytest.raises(UsageError, match=key):
        build(name, **options)
