import numpy as np
import pytest

from fricq.errors import RigError
from fricq.physics import closed_loop_poles, linearise, lqr_gains, place_gains
from fricq.rig import SEED_K, Mechanics


def test_linearisation_uses_the_corrected_denominator():
    mech = Mechanics()
    A, B = linearise(mech)
    a = mech.J + mech.m * mech.L**2
    d = (mech.M + mech.m) * mech.J + mech.M * mech.m * mech.L**2
    assert A[2, 1] == pytest.approx((mech.m * mech.L) ** 2 * mech.g / d, rel=1e-12)
    assert B[2, 0] == pytest.approx(a / d, rel=1e-12)


def test_seed_gains_are_stable_with_the_poles_of_methods_md():
    poles = closed_loop_poles(Mechanics(), SEED_K)
    assert np.all(poles.real < 0)
    # METHODS.md section 1 quotes -8.2 +- 9.2j, -4.3, -2.3 (two significant digits)
    expected = np.array([-8.2 + 9.2j, -8.2 - 9.2j, -4.3, -2.3])
    for p in expected:
        assert np.min(np.abs(poles - p)) < 0.06


def test_pole_placement_reproduces_the_gains_of_methods_md():
    K = place_gains(Mechanics(), [-3.8 + 0.87j, -3.8 - 0.87j, -10, -10])
    # METHODS.md prints them to one decimal
    np.testing.assert_allclose(K, [-220.3, 509.5, -154.2, 106.2], atol=0.06)
    poles = np.sort_complex(closed_loop_poles(Mechanics(), K))
    np.testing.assert_allclose(
        np.sort_complex(poles), np.sort_complex([-10, -10, -3.8 - 0.87j, -3.8 + 0.87j]),
        atol=1e-4)  # a double pole is sensitive: 1e-4 is the numerical floor here


def test_lqr_gains_stabilise_the_rig():
    K = lqr_gains(Mechanics())
    assert np.all(closed_loop_poles(Mechanics(), K).real < 0)


def test_pole_placement_rejects_unpaired_complex_poles_and_plain_axes():
    with pytest.raises(RigError, match="conjugate"):
        place_gains(Mechanics(), [-1 + 1j, -2, -3, -4])
    with pytest.raises(RigError, match="rig.kind.*plain axis"):
        place_gains(Mechanics(m=0.0), [-1, -2, -3, -4])


@pytest.mark.parametrize("mech", [Mechanics(m=0.0), Mechanics(kind="rotary", J=0.0065,
                                                              mgl=0.48)])
def test_gain_design_refuses_rigs_without_a_rod(mech):
    # LQR on a rotary joint failed inside scipy (LinAlgError: no finite solution)
    name = {"axis": "plain axis", "rotary": "rotary joint"}[mech.kind]
    for design in (lambda: lqr_gains(mech), lambda: place_gains(mech, [-1, -2, -3, -4])):
        with pytest.raises(RigError, match=f"cart with a rod.*{name}"):
            design()
