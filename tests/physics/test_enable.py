"""A drive switched off (the recording's ``enable``): no drive torque and no back-EMF."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.io import load_mapping, read_log
from fricq.io.recording import Recording
from fricq.physics.plant import force_view, k_step_prediction, simulate_plant, simulate_recording
from fricq.rig import Actuator, FrictionParams, load_rig, rig_from_dict

BAM = Path(__file__).resolve().parents[2] / "fixtures" / "realdata" / "bam"
LIFT_AND_DROP = BAM / "lift_and_drop" / "2026-01-15_10h28m17.json"
FRICTION = FrictionParams(model="coulomb", Fc_pos=0.007, Fc_neg=0.007, Fs_pos=0.007,
                          Fs_neg=0.007, Fv_pos=0.01, Fv_neg=0.01)


def _servo(controller=None):
    """The BAM servo pendulum (rotary, voltage drive of a 7.4 V PWM duty), ideal sensors."""
    return rig_from_dict({
        "rig": {"kind": "rotary", "J": 0.0065432, "mgl": 0.48069},
        "actuator": {"kind": "voltage", "input": "duty", "kt": 0.32321, "R": 4.76365,
                     "supply": 7.4},
        "sensors": {"x_resolution": 0.0, "velocity_filter_hz": 0.0},
        "controller": controller or {"kind": "none", "sample_time": 1e-3},
    })


def _motorless(rig):
    """`rig` without its motor: a current drive of beta 0 (no torque, no back-EMF; the rig
    file refuses beta 0, so built by replace)."""
    return replace(rig, actuator=Actuator(), mechanics=replace(rig.mechanics, beta=0.0))


def _lift_and_drop():
    return read_log(LIFT_AND_DROP, load_mapping(BAM / "map.toml"))


def test_force_view_applies_no_drive_and_no_back_emf_where_the_drive_is_off():
    rec = _lift_and_drop()
    rig = load_rig(BAM / "rig.toml")
    view, _ = force_view(rec, rig)
    act, on = rig.actuator, rec.enable
    # the rig's formula, written out: kt (duty vin - kt w) / R - mgl sin(x)
    drive = act.kt * (rec.i * act.supply - act.kt * rec.xdot) / act.R
    gravity = -rig.mechanics.mgl * np.sin(rec.x)
    np.testing.assert_allclose(view.i[on], drive[on] + gravity[on], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(view.i[~on], gravity[~on])
    # the free fall swings at up to 2.1 rad/s: the back-EMF braking the flag removes peaks
    # at 0.046 N m, over five times BAM m1's Coulomb friction 0.0069660 N m
    assert np.abs(act.kt ** 2 * rec.xdot[~on] / act.R).max() > 5 * 0.0069660
    assert view.enable is rec.enable


def test_a_current_axis_with_the_drive_off_reads_no_current():
    rig = rig_from_dict({"rig": {"kind": "axis", "M": 2.0, "beta": 4.0}})
    t = np.linspace(0.0, 1.0, 11)
    on = t < 0.5
    rec = Recording(t=t, i=np.ones(t.size), x=np.zeros(t.size), enable=on)
    view, same = force_view(rec, rig)
    assert same is rig
    np.testing.assert_array_equal(view.i, np.where(on, 1.0, 0.0))
    assert force_view(replace(rec, enable=None), rig)[0].i is rec.i  # no flag: untouched


def test_a_free_fall_equals_the_plant_without_a_motor_bit_for_bit():
    """Independent truth: the drive switched off from t0 is the pendulum without a motor
    (beta = 0: no drive, no back-EMF), whatever the logged duty."""
    t = np.linspace(0.0, 3.0, 601)
    duty = 0.4 * np.sin(7.0 * t)
    off = np.zeros(t.size, dtype=bool)
    a = simulate_plant(_servo(), t, u=duty, x0=1.2, friction=FRICTION, enable=off)
    b = simulate_plant(_motorless(_servo()), t, u=duty, x0=1.2, friction=FRICTION)
    np.testing.assert_array_equal(a.x_true, b.x_true)
    np.testing.assert_array_equal(a.v_true, b.v_true)
    assert not a.drive.any() and not a.u.any()
    assert not a.enable.any()
    # and the pendulum does swing down through the bottom and back
    assert a.x_true.min() < -0.5


def test_always_on_is_bit_identical_to_no_enable_signal():
    t = np.linspace(0.0, 2.0, 401)
    duty = 0.3 * np.sin(5.0 * t)
    on = np.ones(t.size, dtype=bool)
    a = simulate_plant(_servo(), t, u=duty, x0=0.3, friction=FRICTION, enable=on)
    b = simulate_plant(_servo(), t, u=duty, x0=0.3, friction=FRICTION)
    for name in ("x", "xdot", "x_true", "v_true", "u", "drive", "friction"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_pid_loop_switched_off_applies_nothing_and_its_integrator_holds():
    ctrl = {"kind": "pid", "kp": 1.2, "ki": 5.0, "sample_time": 1e-3, "current_limit": 1.0}
    t = np.linspace(0.0, 2.0, 401)
    ref = np.full(t.size, 0.8)
    on = t < 1.0
    a = simulate_plant(_servo(controller=ctrl), t, x_ref=ref, friction=FRICTION, enable=on)
    off = a.t >= 1.0 + 1e-9
    assert not a.u[off].any() and not a.drive[off].any()
    assert a.u[~off].any()
    # after the switch it falls back as the motorless pendulum from the same state
    k = int(np.argmax(off))
    b = simulate_plant(_motorless(_servo()), a.t[k:], u=np.zeros(a.t.size - k),
                       x0=float(a.x_true[k]), v0=float(a.v_true[k]), friction=FRICTION)
    np.testing.assert_allclose(a.x_true[k:], b.x_true, atol=1e-3)
    # switched back on, the loop resumes with the integral it held (no wind-up): the first
    # command equals one where the off span is cut out of the reference (same integral)
    re_on = np.where((t < 1.0) | (t >= 1.5), True, False)
    c = simulate_plant(_servo(controller=ctrl), t, x_ref=ref, friction=FRICTION,
                       enable=re_on)
    j = int(np.argmax(c.t >= 1.5 - 1e-9))
    integ = float(np.sum(ref[0] - c.x[:int(np.argmax(c.t >= 1.0 - 1e-9))]) * 1e-3)
    e = ref[0] - c.x[j]
    assert c.u[j] == pytest.approx(min(max(1.2 * e + 5.0 * (integ + e * 1e-3), -1), 1))


def test_replay_and_k_step_prediction_of_the_real_free_fall_use_no_drive():
    rec = _lift_and_drop()
    rig = replace(load_rig(BAM / "rig.toml"),
                  controller=replace(load_rig(BAM / "rig.toml").controller, kind="none"))
    free = rec.between(float(rec.t[~rec.enable][0]), float(rec.t[-1]))
    motorless = _motorless(rig)
    a = simulate_recording(rig, free)
    b = simulate_recording(motorless, replace(free, enable=None))
    np.testing.assert_array_equal(a.x_true, b.x_true)
    ma, pa = k_step_prediction(rig, free, 20)
    mb, pb = k_step_prediction(motorless, replace(free, enable=None), 20)
    np.testing.assert_array_equal(pa, pb)
    # ignoring the flag brakes the fall with the back-EMF: another prediction
    _, pc = k_step_prediction(rig, replace(free, enable=None), 20)
    assert not np.array_equal(pa, pc)
