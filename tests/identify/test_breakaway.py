import dataclasses

import numpy as np
import pytest

from fricq.errors import MethodError
from fricq.identify import BreakawayMethod
from fricq.identify.breakaway import _date_breakaway
from fricq.physics import simulate
from fricq.rig import Rig, Sensors

# quantised cart encoder, true rod angle and velocities: the push rises smoothly through Fs
SMOOTH = Sensors(theta_resolution=0.0, velocity_filter_hz=0.0)


def _rig(model: str, sensors: Sensors) -> Rig:
    # seed Table 3.3: Fs+ 6, Fs- 10, Fc+ 5, Fc- 9, no viscous friction
    fr = dataclasses.replace(Rig().friction, model=model, Fv_pos=0.0, Fv_neg=0.0)
    return Rig(friction=fr, sensors=sensors)


@pytest.mark.parametrize(("model", "noise", "seed"), [
    ("coulomb_static", 0.0, 0),
    ("coulomb_static", 0.02, 1),  # 0.02 A = 0.65 N of current noise on every sample
    ("coulomb_static", 0.02, 2),
    ("stribeck", 0.0, 0),
])
def test_breakaways_of_a_smooth_push_give_fs_within_5_percent(model, noise, seed):
    rig = _rig(model, dataclasses.replace(SMOOTH, current_noise=noise))
    rec = simulate(rig, duration=90.0, seed=seed,
                   x0=(0, np.deg2rad(0.1 + 0.2 * seed), 0, 0)).to_recording()
    res = BreakawayMethod().identify(rec, rig)
    assert res.status == "ok", res.reason
    assert res.params["Fs_pos"] == pytest.approx(6.0, rel=0.05)
    assert res.params["Fs_neg"] == pytest.approx(10.0, rel=0.05)
    for key in ("Fs_pos", "Fs_neg"):
        lo, hi = res.intervals[key]
        assert lo <= res.params[key] <= hi


def test_spike_triggered_breakaways_are_reported_inconclusive():
    # the default sensor chain: a quantised rod angle through the 50 Hz observer makes
    # 40 N command spikes that break the cart free long before the push reaches Fs
    rig = Rig()
    rec = simulate(rig, duration=30.0).to_recording()
    res = BreakawayMethod().identify(rec, rig)
    assert res.status == "inconclusive"
    assert "spikes" in res.reason and "Fs_pos" in res.reason


def test_a_cart_that_never_sticks_is_a_clear_error():
    # LuGre with soft bristles: the encoder never stays on one count for 50 ms
    rig = _rig("lugre", SMOOTH)
    rec = simulate(rig, duration=20.0).to_recording()
    with pytest.raises(MethodError, match="datable break-aways"):
        BreakawayMethod().identify(rec, rig)


def test_dating_recovers_a_known_breakaway():
    # constant-jerk departure: P(t) = Fs + 70 (t - t_b) N after t_b, kinetic friction Fc;
    # encoder of 10 um read at 1 kHz with the stuck point 3 um short of a count boundary
    mass, fs, fc, jerk, t_b, count, delta = 3.0, 6.0, 5.0, 70.0, 0.4, 1e-5, 3e-6
    t = np.arange(0.0, 0.6, 1e-3)
    push = fs + jerk * (t - t_b)
    tau = np.clip(t - t_b, 0.0, None)
    x = ((fs - fc) * tau**2 / 2 + jerk * tau**3 / 6) / mass
    k = np.arange(1, 5)
    times = np.array([t[np.argmax(x >= delta + (j - 1) * count)] for j in k]) - 0.5e-3
    j = _date_breakaway(t, push, push, times, (k - 1) * count, mass, count)
    assert t[j] == pytest.approx(t_b, abs=1.5e-3)
    assert push[j] == pytest.approx(fs, rel=0.02)
