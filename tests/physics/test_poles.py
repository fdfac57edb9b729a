"""The NumPy-free closed-loop poles of ``rig show`` against numpy's eigenvalues."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.physics.cartpole import linearise
from fricq.physics.poles import characteristic_polynomial, closed_loop_poles, polynomial_roots
from fricq.rig import SEED_K, Mechanics

gains = st.floats(-1e3, 1e3, allow_nan=False)
mechanics = st.builds(Mechanics, M=st.floats(0.2, 20.0),
                      m=st.one_of(st.just(0.0), st.floats(0.01, 2.0)),
                      L=st.floats(0.05, 1.0), J=st.floats(0.0, 0.05))


def _matched_error(got, want) -> float:
    """Largest distance between the two sets of roots, matched greedily nearest first."""
    left = list(want)
    worst = 0.0
    for z in got:
        k = int(np.argmin([abs(z - w) for w in left]))
        worst = max(worst, abs(z - left.pop(k)))
    return worst


@settings(max_examples=200, deadline=None)
@given(mech=mechanics, K=st.tuples(gains, gains, gains, gains))
def test_the_quartic_is_the_characteristic_polynomial_of_a_minus_bk(mech, K):
    A, B = linearise(mech)
    M = A - B @ np.asarray(K).reshape(1, 4)
    want = np.poly(M)  # numpy's characteristic polynomial from the eigenvalues
    got = characteristic_polynomial(mech, K)
    scale = np.max(np.abs(want)) + 1.0
    np.testing.assert_allclose(got, want, atol=1e-9 * scale, rtol=1e-7)


@settings(max_examples=200, deadline=None)
@given(mech=mechanics, K=st.tuples(gains, gains, gains, gains))
def test_poles_match_numpy_eigenvalues(mech, K):
    A, B = linearise(mech)
    want = np.linalg.eigvals(A - B @ np.asarray(K).reshape(1, 4))
    got = closed_loop_poles(mech, K)
    assert len(got) == 4
    # A root of multiplicity r is only defined to eps**(1/r) of its size: 1e-4 covers a
    # triple root of these magnitudes; separated roots agree far closer (next test).
    scale = 1.0 + max(abs(w) for w in want)
    assert _matched_error(got, want) <= 1e-4 * scale


@settings(max_examples=200, deadline=None)
@given(st.lists(st.complex_numbers(max_magnitude=50, allow_nan=False, allow_infinity=False),
                min_size=1, max_size=3),
       st.lists(st.floats(-50, 50), max_size=3))
def test_separated_roots_of_a_real_polynomial_are_found_to_round_off(pairs, reals):
    roots = [*reals]
    for z in pairs:
        roots += [z, z.conjugate()] if abs(z.imag) > 1e-3 else [z.real]
    spaced = all(abs(a - b) > 0.5 for i, a in enumerate(roots) for b in roots[:i])
    coeffs = np.real(np.poly(roots))
    got = polynomial_roots(coeffs)
    assert len(got) == len(roots)
    if spaced:
        assert _matched_error(got, roots) <= 1e-7 * (1 + max(abs(r) for r in roots))


def test_seed_gains_give_the_poles_of_methods_md():
    # METHODS.md section 1: -8.2 +- 9.2j, -4.3, -2.3
    poles = closed_loop_poles(Mechanics(), SEED_K)
    assert _matched_error(poles, [-8.2 + 9.2j, -8.2 - 9.2j, -4.3, -2.3]) < 0.06


def test_a_plain_axis_has_two_exact_zero_poles_and_a_double_pole_prints_real():
    poles = closed_loop_poles(Mechanics(m=0.0), (100.0, 0.0, 20.0, 0.0))
    assert poles.count(0j) == 2
    # s^2 + 20/M s + 100/M: the axis's own pair
    M = Mechanics().M
    assert _matched_error([p for p in poles if p != 0], np.roots([1, 20 / M, 100 / M])) < 1e-9
    from fricq.physics.cartpole import place_gains
    K = place_gains(Mechanics(), [-3.8 + 0.87j, -3.8 - 0.87j, -10, -10])
    assert [p for p in closed_loop_poles(Mechanics(), K) if p.imag == 0] == pytest.approx(
        [-10, -10], abs=1e-5)


def test_bad_coefficients_are_refused():
    with pytest.raises(ValueError, match="zero polynomial"):
        polynomial_roots([0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        polynomial_roots([1.0, float("nan")])
    assert polynomial_roots([2.0]) == []
