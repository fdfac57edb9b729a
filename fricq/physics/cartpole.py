"""Cart-pendulum mechanics: equations of motion, linearisation, gain design.

Equations of motion (METHODS.md section 1, seed 2.3-2.4 with the pivot torque kept),
``theta = 0`` upright::

    (J + m L^2) thetadd = m L g sin(theta) + m L cos(theta) xdd - tau_pivot
    (M + m) xdd = F_e - m L sin(theta) thetadot^2 + m L cos(theta) thetadd - F

Linearised at the upright equilibrium with ``u = F_e - F`` and ``X = [x, theta, xdot,
thetadot]``, ``a = J + m L^2``, ``b = m L``, ``c = M + m``, ``d = a c - b^2``::

    xdd = (a u + b^2 g theta) / d        thetadd = (b c g theta + b u) / d

(the seed prints ``d`` as ``(M+m)J + MmL``: a typo, ``d = (M+m)J + M m L^2``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from fricq._typing import FloatArray
from fricq.errors import RigError
from fricq.physics import poles as _poles
from fricq.rig import Mechanics

__all__ = [
    "closed_loop_poles",
    "hanging_period",
    "holding_force",
    "linearise",
    "lqr_gains",
    "place_gains",
    "rod_terms",
]


def linearise(mech: Mechanics) -> tuple[FloatArray, FloatArray]:
    """Return ``(A, B)`` of the upright linearisation, ``Xdot = A X + B u``.

    Returns
    -------
    A : ndarray of float, shape (4, 4)
    B : ndarray of float, shape (4, 1)
        Input is the net force ``u = F_e - F`` [N]. For a plain axis (``m = 0``) the rod
        rows are zero.
    """
    a = mech.J + mech.m * mech.L**2
    b, c = mech.m * mech.L, mech.M + mech.m
    A = np.zeros((4, 4))
    B = np.zeros((4, 1))
    A[0, 2] = A[1, 3] = 1.0
    if mech.m > 0:
        d = a * c - b * b
        A[2, 1] = b * b * mech.g / d
        A[3, 1] = b * c * mech.g / d
        B[2, 0] = a / d
        B[3, 0] = b / d
    else:
        B[2, 0] = 1.0 / mech.M
    return A, B


def closed_loop_poles(mech: Mechanics, K: Sequence[float] | FloatArray
                      ) -> npt.NDArray[np.complex128]:
    """Eigenvalues [1/s] of ``A - B K`` for the linearised rig under ``u = -K X``.

    Computed without NumPy by :func:`fricq.physics.poles.closed_loop_poles` (the roots of
    the characteristic quartic); returned as an array, sorted by real then imaginary part.
    """
    return np.asarray(_poles.closed_loop_poles(mech, [float(k) for k in np.ravel(K)]),
                      dtype=np.complex128)


def _check_cart(mech: Mechanics, what: str) -> None:
    """Raise :class:`RigError` unless `mech` is a cart with a rod: the gains ``u = -K X``
    stabilise its upright rod; a plain axis's rod states are uncontrollable and a rotary
    joint runs its own controller (``[controller] kind = "pid"`` or ``"none"``)."""
    if mech.kind != "cart":
        name = {"axis": "a plain axis (m = 0)", "rotary": "a rotary joint"}[mech.kind]
        msg = (f"{what} designs state feedback for a cart with a rod (m > 0); this rig is "
               f"{name}")
        raise RigError(msg, key="rig.kind")


def place_gains(mech: Mechanics, poles: Sequence[complex]) -> FloatArray:
    """State-feedback gains ``K`` (shape (4,)) placing the closed-loop poles.

    Uses Ackermann's formula, exact for this single-input system and able to place
    repeated poles (the seed's ``-10, -10``), which ``scipy.signal.place_poles`` refuses.

    Raises
    ------
    RigError
        If not 4 poles, complex poles lack their conjugates, or the rig is not a cart
        with a rod (:func:`_check_cart`).
    """
    p = np.asarray(poles, dtype=complex)
    if p.size != 4:
        msg = f"expected 4 poles, got {p.size}"
        raise RigError(msg, key="poles")
    coeffs = np.poly(p)
    if np.max(np.abs(coeffs.imag)) > 1e-9 * np.max(np.abs(coeffs)):
        msg = "complex poles must come in conjugate pairs"
        raise RigError(msg, key="poles")
    _check_cart(mech, "pole placement")
    A, B = linearise(mech)
    ctrb = np.hstack([B, A @ B, A @ A @ B, A @ A @ A @ B])
    phi = sum(c * np.linalg.matrix_power(A, 4 - n) for n, c in enumerate(coeffs.real))
    e4 = np.array([[0.0, 0.0, 0.0, 1.0]])
    return (e4 @ np.linalg.solve(ctrb, phi)).ravel()


def lqr_gains(
    mech: Mechanics, *, Q: Sequence[float] = (1e4, 1e3, 1.0, 1.0), R: float = 1.0
) -> FloatArray:
    """Continuous-time LQR gains ``K`` (shape (4,)) for diagonal weights.

    Parameters
    ----------
    Q : sequence of 4 float
        State weights on ``[x, theta, xdot, thetadot]`` [1/m^2, 1/rad^2, ...].
    R : float
        Input weight [1/N^2].

    Raises
    ------
    RigError
        If the weights are not 4 non-negative values and ``R > 0``, or the rig is not a
        cart with a rod (:func:`_check_cart`).
    """
    if len(Q) != 4 or min(Q) < 0 or R <= 0:
        msg = "Q needs 4 non-negative weights and R > 0"
        raise RigError(msg, key="lqr")
    _check_cart(mech, "LQR")
    A, B = linearise(mech)
    import scipy.linalg  # here: rig show and the simulator never need it

    P = scipy.linalg.solve_continuous_are(A, B, np.diag(Q), np.array([[R]]))
    return (B.T @ P / R).ravel()


def rod_terms(
    mech: Mechanics, theta: FloatArray, omega: FloatArray, *, pivot: bool = True
) -> tuple[FloatArray, FloatArray]:
    """Rod contributions ``(M_rod, F_rod)`` to the cart equation with the rod substituted.

    Solving the rod equation for ``thetadd`` and substituting it into the cart equation
    gives ``(M + M_rod) xdd = F_e + F_rod - F`` (METHODS.md section 3.3, the corrected
    seed eq. 3.4), with ``a = J + m L^2``::

        M_rod = m - m^2 L^2 cos^2(theta) / a                                  [kg]
        F_rod = -m L sin(theta) thetadot^2 + m^2 L^2 g sin(theta) cos(theta) / a
                - m L cos(theta) tau_pivot / a                                 [N]

    ``tau_pivot = pivot_viscous thetadot + pivot_coulomb sgn(thetadot)`` is dropped with
    ``pivot=False`` (the regression keeps it out). Both are zero on a plain axis.
    """
    theta = np.asarray(theta, dtype=float)
    omega = np.asarray(omega, dtype=float)
    if mech.m <= 0:
        return np.zeros_like(theta), np.zeros_like(theta)
    a = mech.J + mech.m * mech.L**2
    bL = mech.m * mech.L
    s, c = np.sin(theta), np.cos(theta)
    m_rod = mech.m - bL * bL * c * c / a
    f_rod = -bL * s * omega**2 + bL * bL * mech.g * s * c / a
    if pivot:
        tau = mech.pivot_viscous * omega + mech.pivot_coulomb * np.sign(omega)
        f_rod = f_rod - bL * c * tau / a
    return m_rod, f_rod


def holding_force(
    mech: Mechanics, F_e: FloatArray, theta: FloatArray, thetadot: FloatArray
) -> FloatArray:
    """Friction [N] that keeps the cart still (``xdd = 0``): ``F_e + F_rod``.

    See :func:`rod_terms` and the derivation in :mod:`fricq.physics.friction`.
    """
    return np.asarray(F_e, dtype=float) + rod_terms(mech, theta, thetadot)[1]


def hanging_period(mech: Mechanics) -> float:
    """Small-swing period [s] of the hanging rod on a free, frictionless cart.

    About ``theta = pi`` the linearised dynamics give ``omega^2 = b c g / d`` (the same
    magnitude as the unstable upright eigenvalue), so ``T = 2 pi sqrt(d / (b c g))``.
    """
    a = mech.J + mech.m * mech.L**2
    b, c = mech.m * mech.L, mech.M + mech.m
    return float(2.0 * np.pi * np.sqrt((a * c - b * b) / (b * c * mech.g)))
