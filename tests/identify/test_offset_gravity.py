"""``--offset`` and ``--gravity`` of the regression against an analytic rotary joint."""

import numpy as np
import pytest

from fricq.identify import KarnoppLS
from fricq.io.recording import Recording
from fricq.rig import Mechanics, Rig

J, MGL, FC_POS, FC_NEG, FV_POS, FV_NEG = 0.06, 1.0, 0.20, 0.26, 0.05, 0.04  # SI, N m


def _joint_log(offset: float, seed: int = 0) -> Recording:
    # a position-controlled arm swinging through +-1 rad, 0 hanging down: the logged torque
    # is exactly what the motion needs, plus 2 mN m of noise (select="mse": on clean data the
    # ISE choice keeps samples near the reversals, where the filter smears sgn(v))
    t = np.arange(0.0, 60.0, 1e-3)
    x = 1.0 * np.sin(2 * np.pi * 0.3 * t) + 0.3 * np.sin(2 * np.pi * 0.71 * t)
    v = np.gradient(x, t)
    a = np.gradient(v, t)
    friction = np.where(v > 0, FC_POS + FV_POS * v, -FC_NEG + FV_NEG * v)
    tau = J * a + MGL * np.sin(x) + friction + offset
    tau += np.random.default_rng(seed).normal(0.0, 2e-3, t.size)
    return Recording(t=t, i=tau, x=x)


RIG = Rig(mechanics=Mechanics(M=0.05, m=0.0, J=0.0, beta=1.0))


def test_gravity_load_and_inertia_of_a_rotary_joint():
    res = KarnoppLS(estimate_mass=True, gravity=True, select="mse").identify(_joint_log(0.0), RIG)
    p = res.params
    assert p["M"] == pytest.approx(J, rel=0.02)
    assert p["mgl"] == pytest.approx(MGL, rel=0.01)
    assert p["Fc_pos"] == pytest.approx(FC_POS, rel=0.03)
    assert p["Fc_neg"] == pytest.approx(FC_NEG, rel=0.03)
    assert p["Fv_pos"] == pytest.approx(FV_POS, rel=0.05)
    assert p["Fv_neg"] == pytest.approx(FV_NEG, rel=0.05)
    lo, hi = res.intervals["mgl"]
    assert lo < p["mgl"] < hi


def test_offset_is_reported_beside_one_symmetric_coulomb_level():
    res = KarnoppLS(estimate_mass=True, gravity=True, offset=True, select="mse").identify(
        _joint_log(0.15), RIG)
    p = res.params
    # Fc+ + offset = 0.35 and -Fc- + offset = -0.11: Fc = 0.23, offset = 0.12
    assert p["Fc_pos"] == p["Fc_neg"] == pytest.approx(0.5 * (FC_POS + FC_NEG), rel=0.03)
    assert p["offset"] == pytest.approx(0.15 + 0.5 * (FC_POS - FC_NEG), abs=0.01)
    lo, hi = res.intervals["offset"]
    assert lo < p["offset"] < hi
