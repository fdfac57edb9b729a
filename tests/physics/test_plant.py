"""One-coordinate plants against closed-form physics."""

import math

import numpy as np
import pytest

from fricq.errors import InputError, RigError
from fricq.io.recording import Recording
from fricq.physics.plant import force_view, k_step_prediction, simulate_plant
from fricq.rig import FrictionParams, rig_from_dict

NO_FRICTION = FrictionParams(model="coulomb", Fc_pos=0.0, Fc_neg=0.0, Fs_pos=0.0,
                             Fs_neg=0.0, Fv_pos=0.0, Fv_neg=0.0)
IDEAL = {"x_resolution": 0.0, "velocity_filter_hz": 0.0}


def _rig(rig, actuator=None, controller=None):
    data = {"rig": rig, "sensors": IDEAL,
            "controller": {"kind": "none", "sample_time": 1e-3, **(controller or {})}}
    if actuator:
        data["actuator"] = actuator
    return rig_from_dict(data)


def test_constant_force_accelerates_an_axis_uniformly():
    rig = _rig({"kind": "axis", "M": 2.0, "beta": 4.0})
    t = np.linspace(0.0, 1.0, 101)
    sim = simulate_plant(rig, t, u=np.full(t.size, 0.5), friction=NO_FRICTION)
    # F = 2 N on 2 kg: x = t^2 / 2
    assert sim.x_true[-1] == pytest.approx(0.5 * sim.t[-1] ** 2, rel=1e-3)


def test_a_rotary_joint_swings_with_its_pendulum_period():
    J, mgl = 0.02, 0.5
    rig = _rig({"kind": "rotary", "J": J, "mgl": mgl, "beta": 1.0})
    t = np.linspace(0.0, 6.0, 601)
    sim = simulate_plant(rig, t, u=np.zeros(t.size), x0=0.05, friction=NO_FRICTION,
                         n_sub=16)
    up = np.flatnonzero((sim.x_true[:-1] < 0) & (sim.x_true[1:] >= 0))
    period = float(np.mean(np.diff(sim.t[up])))
    assert period == pytest.approx(2 * math.pi * math.sqrt(J / mgl), rel=2e-3)


def test_a_voltage_motor_runs_up_to_its_no_load_speed():
    kt, R, J = 0.4, 2.0, 1e-3
    rig = _rig({"kind": "rotary", "J": J},
               {"kind": "voltage", "input": "duty", "kt": kt, "R": R, "supply": 12.0})
    t = np.linspace(0.0, 0.5, 51)  # electrical time constant J R / kt^2 = 12.5 ms
    sim = simulate_plant(rig, t, u=np.full(t.size, 0.5), friction=NO_FRICTION)
    assert sim.v_true[-1] == pytest.approx(0.5 * 12.0 / kt, rel=1e-3)


def test_a_position_loop_stops_inside_its_coulomb_dead_band():
    Fc, kp, beta = 3.0, 200.0, 1.0
    fr = FrictionParams(model="coulomb", Fc_pos=Fc, Fc_neg=Fc, Fs_pos=Fc, Fs_neg=Fc,
                        Fv_pos=0.0, Fv_neg=0.0)
    rig = _rig({"kind": "axis", "M": 1.0, "beta": beta}, None,
               {"kind": "pid", "kp": kp, "kd": 20.0})
    t = np.linspace(0.0, 3.0, 301)
    sim = simulate_plant(rig, t, x_ref=np.full(t.size, 0.1), friction=fr)
    err = 0.1 - sim.x_true[-1]
    assert abs(err) <= Fc / (beta * kp) + 1e-9  # kp e cannot overcome Fc any closer
    assert abs(sim.v_true[-1]) < 1e-9
    assert abs(err) > 0.1 * Fc / (beta * kp)  # and it does stick, short of the target


def test_k_step_predictions_are_exact_for_the_true_plant():
    rig = _rig({"kind": "axis", "M": 2.0, "beta": 1.0})
    t = np.linspace(0.0, 2.0, 2001)
    u = np.sin(3.0 * t)
    sim = simulate_plant(rig, t, u=u, friction=NO_FRICTION, n_sub=4)
    rec = Recording(t=sim.t, i=u, x=sim.x_true, xdot=sim.v_true)
    meas, pred = k_step_prediction(rig, rec, 50, friction=NO_FRICTION, n_sub=4)
    assert np.max(np.abs(meas - pred)) < 1e-6 * np.ptp(rec.x)
    with pytest.raises(InputError):
        k_step_prediction(rig, rec, 0)


def test_force_view_turns_a_duty_log_into_torque_on_an_axis():
    rig = _rig({"kind": "rotary", "J": 0.01, "mgl": 0.5},
               {"kind": "voltage", "input": "duty", "kt": 0.5, "R": 2.0, "supply": 10.0})
    t = np.linspace(0.0, 1.0, 11)
    rec = Recording(t=t, i=np.full(11, 0.4), x=np.full(11, math.pi / 2), xdot=np.ones(11))
    out, frig = force_view(rec, rig)
    # 0.5 (4 - 0.5) / 2 - 0.5 sin(pi / 2)
    assert out.i == pytest.approx(np.full(11, 0.375))
    assert frig.kind == "axis/current/none" and frig.mechanics.M == 0.01
    assert frig.mechanics.beta == 1.0


def test_cart_rigs_and_missing_drives_are_refused():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(RigError, match="rig.kind"):
        simulate_plant(rig_from_dict({}), t, u=np.zeros(11))
    pid = _rig({"kind": "axis", "M": 1.0, "beta": 1.0}, None, {"kind": "pid", "kp": 1.0})
    with pytest.raises(RigError, match="x_ref"):
        simulate_plant(pid, t)


def test_identify_and_validate_a_voltage_driven_servo_under_its_p_loop():
    """A BAM-like servo simulated with known friction: identification through the force
    view recovers it, and the true model re-creates the run in its own loop."""
    from fricq.identify import identify
    from fricq.validate import validate

    res = 2 * math.pi / 4096
    rig = rig_from_dict({
        "rig": {"kind": "rotary", "J": 0.0065, "mgl": 0.48},
        "actuator": {"kind": "voltage", "input": "duty", "kt": 0.32, "R": 4.76,
                     "supply": 7.4},
        "sensors": {"x_resolution": res, "velocity_filter_hz": 0.0},
        "controller": {"kind": "pid", "kp": 1.15, "sample_time": 1e-3, "current_limit": 1.0},
        "friction": {"model": "coulomb", "Fc_pos": 0.05, "Fs_pos": 0.05, "Fc_neg": 0.04,
                     "Fs_neg": 0.04, "Fv_pos": 0.012, "Fv_neg": 0.008}})
    t = np.arange(0.0, 30.0, 0.005)
    ref = 0.8 * np.sin(2 * np.pi * 0.3 * t) * np.sin(2 * np.pi * 0.07 * t + 0.3)
    rec = simulate_plant(rig, t, x_ref=ref).to_recording()
    rec = rec.select(np.arange(rec.n_samples) % 5 == 0)  # logged at 200 Hz
    rep = identify(rec, rig, methods=("karnopp_ls",), fs_search=False,
                   options={"karnopp_ls": {"n_boot": 0, "estimate_mass": True,
                                           "gravity": True}})
    p = rep.methods["karnopp_ls"].params
    assert p["M"] == pytest.approx(0.0065, rel=0.03)  # the joint's inertia
    # the joint's whole gravity load (the regression saw the rig file's 0.48 removed)
    assert p["mgl"] == pytest.approx(0.48, abs=0.01 * 0.48)
    assert p["Fc_pos"] == pytest.approx(0.05, rel=0.05)
    assert p["Fc_neg"] == pytest.approx(0.04, rel=0.05)
    assert p["Fv_pos"] == pytest.approx(0.012, rel=0.15)
    assert p["Fv_neg"] == pytest.approx(0.008, rel=0.15)
    r = validate(rec, rig, rig.friction)
    assert r.mode == "closed" and r.rmse_x < 2 * res
    assert r.kstep_rmse_x < 2 * res
