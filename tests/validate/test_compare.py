import numpy as np
import pytest

from fricq.errors import InputError, RigError
from fricq.io.recording import Recording
from fricq.physics import simulate
from fricq.rig import Mechanics, Rig
from fricq.validate import validate, validate_models


@pytest.fixture(scope="module")
def limit_cycle():
    rig = Rig()
    return rig, simulate(rig, duration=20.0).to_recording(source="lc.csv")


@pytest.fixture(scope="module")
def ramps():
    rig = Rig()
    return rig, simulate(rig, duration=8.0, mode="ramp").to_recording(source="ramps.csv")


def test_the_true_model_reproduces_a_limit_cycle_in_closed_loop(limit_cycle):
    rig, rec = limit_cycle
    res = validate(rec, rig, rig.friction, name="truth")
    assert res.mode == "closed" and res.model == "truth"
    # the initial velocities come from a fit to quantised data, not the exact state, so
    # the runs drift apart slowly; over 20 s they still agree closely point by point
    assert res.fit_x_pct > 80 and res.fit_theta_pct is not None and res.fit_theta_pct > 60
    # the phase-insensitive measures agree within a few encoder counts / percent
    assert res.amplitude_x.sim == pytest.approx(res.amplitude_x.real, rel=0.02)
    assert res.period_s.sim == pytest.approx(res.period_s.real, rel=0.02)
    assert res.stick_low_x.sim == pytest.approx(res.stick_low_x.real, abs=1e-3)
    assert res.stick_high_x.sim == pytest.approx(res.stick_high_x.real, abs=1e-3)
    assert res.stick_fraction.sim == pytest.approx(res.stick_fraction.real, abs=0.03)


def test_a_wrong_model_shows_in_the_phase_insensitive_measures(limit_cycle):
    rig, rec = limit_cycle
    # 30 % more Coulomb friction: a wider, slower cycle (Fs hardly matters on this rig:
    # the controller's chatter breaks the cart away, docs/validation.md)
    good, bad = validate_models(rec, rig, {"truth": rig.friction,
                                           "sticky": rig.friction.scaled(Fc_pos=1.3,
                                                                         Fc_neg=1.3)})
    assert bad.model == "sticky"
    assert abs(bad.amplitude_x.error) > 5 * abs(good.amplitude_x.error)
    assert abs(bad.period_s.error) > 5 * abs(good.period_s.error)


def test_ramp_tests_are_re_created_open_loop_almost_exactly(ramps):
    rig, rec = ramps
    res = validate(rec, rig, rig.friction)
    assert res.mode == "open" and res.period_s.real is None
    # same current, same plant, rod state fitted from quantised angles: within a count
    assert res.fit_x_pct > 99.9
    assert res.stick_high_x.sim == pytest.approx(res.stick_high_x.real, abs=5e-5)


def test_a_plain_axis_log_is_compared_open_loop_without_angle():
    rig = Rig(mechanics=Mechanics(m=0.0))
    rec = simulate(rig, duration=6.0, mode="ramp").to_recording()
    assert rec.theta is None
    res = validate(rec, rig, rig.friction)
    assert res.mode == "open" and res.fit_theta_pct is None
    assert res.fit_x_pct > 99.9
    assert "theta" not in res.trajectory.to_frame().columns


def test_result_to_dict_is_json_ready_with_real_and_sim(limit_cycle):
    import json

    rig, rec = limit_cycle
    out = validate(rec, rig, rig.friction, name="m").to_dict()
    json.dumps(out, allow_nan=False)
    assert set(out["amplitude_x"]) == {"real", "sim"}
    assert out["friction"]["model"] == "karnopp"


def test_open_loop_on_an_upright_rod_warns(limit_cycle):
    rig, rec = limit_cycle
    short = rec.between(0.0, 1.0)
    res = validate(short, rig, rig.friction, mode="open")
    assert any("rod falls" in w for w in res.warnings)


def test_bad_mode_and_motionless_log_are_refused(limit_cycle):
    rig, rec = limit_cycle
    with pytest.raises(RigError, match="unknown mode"):
        validate(rec, rig, rig.friction, mode="sideways")  # type: ignore[arg-type]
    still = Recording(t=np.arange(100) * 1e-3, i=np.zeros(100), x=np.zeros(100),
                      theta=np.zeros(100), source="still.csv")
    with pytest.raises(InputError, match="still.csv: the axis never moves"):
        validate(still, rig, rig.friction)
