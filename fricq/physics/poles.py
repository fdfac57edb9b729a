"""Closed-loop poles of the linearised rig in plain Python, so ``fricq rig show`` needs no NumPy.

Importing NumPy alone costs about 0.2 s here, most of ``rig show``'s start-up, and four
poles do not need it. With ``X = [x, theta, xdot, thetadot]`` the upright linearisation
(:func:`fricq.physics.cartpole.linearise`) under ``u = -K X`` has the state matrix
``[[0, I], [P, Q]]`` in 2 x 2 blocks, with ``P = A_p - b k_p^T`` and ``Q = -b k_v^T``
(``A_p`` the gravity column, ``b = [B_x, B_theta]``, ``k_p = [k1, k2]``,
``k_v = [k3, k4]``). Because the blocks ``sI`` and ``-I`` commute,

    det(sI - A + B K) = det(s^2 I - s Q - P),

a quartic in ``s`` whose coefficients are exact sums of products of the rig's numbers; its
roots are found by Aberth-Ehrlich iteration and polished by Newton steps on the quartic.
"""

from __future__ import annotations

import cmath
from collections.abc import Sequence

from fricq.rig import Mechanics

__all__ = ["characteristic_polynomial", "closed_loop_poles", "polynomial_roots"]


def _input_columns(mech: Mechanics) -> tuple[float, float, float, float]:
    """``(g_x, g_theta, b_x, b_theta)``: the gravity column and the input column [SI].

    ``xdd = g_x theta + b_x u`` and ``thetadd = g_theta theta + b_theta u`` (module
    docstring of :mod:`fricq.physics.cartpole`); a plain axis (``m = 0``) has no rod rows.
    """
    if mech.m <= 0:
        return 0.0, 0.0, 1.0 / mech.M, 0.0
    a = mech.J + mech.m * mech.L**2
    b, c = mech.m * mech.L, mech.M + mech.m
    d = a * c - b * b
    return b * b * mech.g / d, b * c * mech.g / d, a / d, b / d


def characteristic_polynomial(mech: Mechanics, K: Sequence[float]) -> tuple[float, ...]:
    """Coefficients, highest power first, of ``det(sI - A + B K)`` (monic quartic).

    ``K`` are the gains of ``u = -K X`` in newtons per SI state unit.
    """
    g_x, g_t, b_x, b_t = _input_columns(mech)
    k1, k2, k3, k4 = (float(k) for k in K)
    # s^2 I - s Q - P, entry by entry, each a quadratic (c2, c1, c0)
    m11 = (1.0, b_x * k3, b_x * k1)
    m12 = (0.0, b_x * k4, b_x * k2 - g_x)
    m21 = (0.0, b_t * k3, b_t * k1)
    m22 = (1.0, b_t * k4, b_t * k2 - g_t)
    return tuple(p - q for p, q in zip(_mul(m11, m22), _mul(m12, m21), strict=True))


def _mul(p: Sequence[float], q: Sequence[float]) -> list[float]:
    out = [0.0] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] += a * b
    return out


def _horner(coeffs: Sequence[float], z: complex) -> tuple[complex, complex]:
    """Value and derivative of the polynomial at ``z``."""
    value, slope = complex(coeffs[0]), 0j
    for c in coeffs[1:]:
        slope = slope * z + value
        value = value * z + c
    return value, slope


def polynomial_roots(coeffs: Sequence[float], *, max_iter: int = 500) -> list[complex]:
    """All complex roots of a real polynomial given highest power first.

    Zero leading coefficients are dropped and roots at zero taken out exactly. A root of
    multiplicity ``r`` is found to about ``eps**(1/r)`` relative accuracy, the limit any
    method has for it (numpy.linalg.eigvals' too).

    Raises
    ------
    ValueError
        If every coefficient is zero or one is not finite.
    """
    c = [float(v) for v in coeffs]
    if not all(cmath.isfinite(v) for v in c):
        msg = "polynomial coefficients must be finite"
        raise ValueError(msg)
    while c and c[0] == 0.0:
        c.pop(0)
    if not c:
        msg = "the zero polynomial has no roots"
        raise ValueError(msg)
    zeros = 0
    while len(c) > 1 and c[-1] == 0.0:
        c.pop()
        zeros += 1
    n = len(c) - 1
    if n == 0:
        return [0j] * zeros
    monic = [v / c[0] for v in c]
    # Start on a circle of the Cauchy bound's radius, off the real axis so conjugate roots
    # are not started symmetric (Aberth's usual start).
    radius = 1.0 + max(abs(v) for v in monic[1:])
    z = [radius * cmath.exp(1j * (2 * cmath.pi * k / n + 0.4)) for k in range(n)]
    for _ in range(max_iter):
        worst = 0.0
        for k in range(n):
            value, slope = _horner(monic, z[k])
            if value == 0:
                continue
            ratio = value / slope if slope != 0 else complex(radius)
            repel = sum(1.0 / (z[k] - z[j]) for j in range(n) if j != k and z[k] != z[j])
            step = ratio / (1.0 - ratio * repel)
            z[k] -= step
            worst = max(worst, abs(step) / max(abs(z[k]), 1e-300))
        if worst < 1e-15:
            break
    roots = [_polish(monic, r) for r in z]
    return roots + [0j] * zeros


def _polish(coeffs: Sequence[float], z: complex, steps: int = 3) -> complex:
    for _ in range(steps):
        value, slope = _horner(coeffs, z)
        if slope == 0 or value == 0:
            break
        new = z - value / slope
        if abs(_horner(coeffs, new)[0]) >= abs(value):
            break  # at the rounding floor (or a multiple root): Newton no longer helps
        z = new
    return z


def closed_loop_poles(mech: Mechanics, K: Sequence[float]) -> tuple[complex, ...]:
    """Eigenvalues [1/s] of ``A - B K`` for the linearised rig under ``u = -K X``.

    Sorted by real part, then imaginary part. Imaginary parts below ``1e-6 |s|`` are the
    numerical floor of a repeated real pole (e.g. the seed's designed ``-10, -10``) and are
    set to zero.
    """
    poles = []
    for s in polynomial_roots(characteristic_polynomial(mech, K)):
        poles.append(complex(s.real, 0.0) if abs(s.imag) <= 1e-6 * abs(s) else s)
    return tuple(sorted(poles, key=lambda s: (s.real, s.imag)))
