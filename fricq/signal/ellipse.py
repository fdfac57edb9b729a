"""Ellipse fitting for the closed-loop friction estimate (METHODS.md §3.2 steps 3-6).

The filtered ``(x, i)`` points of a friction limit cycle are fitted by an ellipse: a direct
algebraic fit (Fitzgibbon, Pilu & Fisher 1999, in the numerically stable form of Halir &
Flusser 1998) starts a geometric fit that minimises the orthogonal distances of the points to
the ellipse (Gander, Golub & Strebel 1994). The vertical line through the centre meets the
ellipse at the currents that overcome Coulomb friction; the ellipse grown until it holds every
point gives the static ones. Only the significant points (SIPO, Cuadros, Munaro & Munareto
2010), those where the cart moves, are fitted: :func:`sipo_mask`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, replace
from typing import Any, Literal

import numba
import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.optimize

from fricq._typing import BoolArray, FloatArray
from fricq.errors import ConvergenceWarning, InputError, MethodError
from fricq.signal._checks import finite

__all__ = ["Ellipse", "expand_to_contain", "fit_ellipse", "sipo_mask"]

Metric = Literal["standardized", "euclidean"]

MIN_POINTS = 5
"""Fewest points that determine a conic."""
# Below this smaller/larger singular value ratio of the centred, scaled points they are a line.
_COLLINEAR_RATIO = 1e-9
# Least 4AC - B^2 of the unit-norm best conic (scaled coordinates) still called an ellipse.
_ELLIPTIC_DISCRIMINANT = 1e-12
# Fitted ellipses thinner than this axis ratio, or larger than this many standard deviations
# of the data, are degenerate: the points lie on a nearly straight or parabolic arc.
_MIN_AXIS_RATIO = 1e-6
_MAX_SIZE = 1e4
# Relative step at which the foot-point iteration stops, and its iteration cap.
_FOOT_RTOL = 1e-15
_FOOT_MAX_ITER = 100


@dataclass(frozen=True, slots=True)
class Ellipse:
    """An ellipse in the plane, ``x`` horizontal, ``y`` vertical.

    Points on it are ``(xc, yc) + R(phi) (a cos t, b sin t)``, ``R`` the rotation by `phi`.

    Attributes
    ----------
    xc, yc : float
        Centre, in the units of the data's ``x`` and ``y``.
    a, b : float
        Semi-axes along the direction `phi` and perpendicular to it; a fitted ellipse has
        ``a >= b`` (so `a` is the major semi-axis). Mixed units when ``x`` and ``y`` differ.
    phi : float
        Angle of the `a` axis from the ``x`` axis [rad]; in ``[-pi/2, pi/2)`` for a fit.
    rms_orthogonal : float
        Root mean square orthogonal distance of the fitted points, in the fit's metric (see
        :func:`fit_ellipse`); kept unchanged by :meth:`scaled`. 0 if not fitted.
    n_points : int
        Number of points fitted; 0 if not fitted.
    """

    xc: float
    yc: float
    a: float
    b: float
    phi: float
    rms_orthogonal: float = 0.0
    n_points: int = 0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.a) and np.isfinite(self.b) and self.a > 0 and self.b > 0):
            msg = f"ellipse semi-axes must be positive and finite, got a={self.a}, b={self.b}"
            raise InputError(msg)

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as plain Python values."""
        return asdict(self)

    def _frame(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Coordinates of points along the `a` and `b` axes, from the centre."""
        dx = np.asarray(x, dtype=np.float64) - self.xc
        dy = np.asarray(y, dtype=np.float64) - self.yc
        c, s = np.cos(self.phi), np.sin(self.phi)
        return c * dx + s * dy, c * dy - s * dx

    def radius(self, x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray:
        """Return the normalised radius of points: 1 on the ellipse, below 1 inside.

        Parameters
        ----------
        x, y : array_like of float, shape (n,)
            Point coordinates, same units as the ellipse.

        Returns
        -------
        ndarray of float, shape (n,)
            ``sqrt((u / a)^2 + (v / b)^2)`` with ``(u, v)`` the point in the axes' frame: the
            factor by which the radii must be scaled for the ellipse to pass through it.
        """
        u, v = self._frame(x, y)
        return np.asarray(np.hypot(u / self.a, v / self.b), dtype=np.float64)

    def contains(self, x: npt.ArrayLike, y: npt.ArrayLike, *, rtol: float = 1e-12) -> BoolArray:
        """Return whether points lie inside or on the ellipse.

        Parameters
        ----------
        x, y : array_like of float, shape (n,)
            Point coordinates, same units as the ellipse.
        rtol : float
            Tolerance on the normalised radius: a point counts as inside when
            ``radius <= 1 + rtol``, so points on the boundary are in despite rounding.

        Returns
        -------
        ndarray of bool, shape (n,)
            True for points inside or on the ellipse.
        """
        return np.asarray(self.radius(x, y) <= 1.0 + rtol, dtype=np.bool_)

    def points(self, n: int) -> tuple[FloatArray, FloatArray]:
        """Return `n` points on the ellipse at equal steps of its parameter ``t``.

        Parameters
        ----------
        n : int
            Number of points; ``t = 2 pi k / n``, ``k = 0 .. n-1``.

        Returns
        -------
        x, y : ndarray of float, shape (n,)
            The points' coordinates.
        """
        t = 2.0 * np.pi * np.arange(n) / n
        u, v = self.a * np.cos(t), self.b * np.sin(t)
        c, s = np.cos(self.phi), np.sin(self.phi)
        return self.xc + c * u - s * v, self.yc + s * u + c * v

    def intercepts_at_x(self, x0: float) -> tuple[float, float]:
        """Return where the vertical line ``x = x0`` meets the ellipse.

        Parameters
        ----------
        x0 : float
            Abscissa of the line, unit of ``x``.

        Returns
        -------
        y_low, y_high : float
            Ordinates of the two intersections, ``y_low <= y_high`` (equal for a tangent).

        Raises
        ------
        MethodError
            If the line misses the ellipse.

        Notes
        -----
        With ``M = R diag(1/a^2, 1/b^2) R^T`` the ellipse is ``d^T M d = 1``, ``d`` the offset
        from the centre; at ``dx = x0 - xc`` this is a quadratic in ``dy``:
        ``dy = (-M12 dx +- sqrt(M22 - dx^2 / (a b)^2)) / M22``.
        """
        c, s = np.cos(self.phi), np.sin(self.phi)
        ia2, ib2 = 1.0 / self.a**2, 1.0 / self.b**2
        m12 = c * s * (ia2 - ib2)
        m22 = s * s * ia2 + c * c * ib2
        dx = float(x0) - self.xc
        disc = m22 - dx * dx * ia2 * ib2
        if disc < 0:
            if disc < -1e-12 * m22:
                half = np.sqrt(m22) * self.a * self.b
                msg = (
                    f"line x = {x0:g} misses the ellipse (it spans x from "
                    f"{self.xc - half:g} to {self.xc + half:g})"
                )
                raise MethodError(msg)
            disc = 0.0
        root = np.sqrt(disc)
        return self.yc + (-m12 * dx - root) / m22, self.yc + (-m12 * dx + root) / m22

    def scaled(self, s: float) -> Ellipse:
        """Return the ellipse with both radii times `s` about the same centre.

        Parameters
        ----------
        s : float
            Scale factor, positive.

        Returns
        -------
        Ellipse
            Same centre and angle, semi-axes ``s a`` and ``s b``.
        """
        return replace(self, a=self.a * s, b=self.b * s)


def sipo_mask(v: npt.ArrayLike, *, threshold: float) -> BoolArray:
    """Select the significant points (SIPO): the samples where the cart moves.

    Parameters
    ----------
    v : array_like of float, shape (n,)
        Cart velocity [m/s] (any velocity, e.g. a filtered derivative of ``x``).
    threshold : float
        Speed [m/s] above which the cart counts as moving, >= 0.

    Returns
    -------
    ndarray of bool, shape (n,)
        ``|v| > threshold``.

    Raises
    ------
    InputError
        If `v` holds NaN or infinity, or `threshold` is negative or not finite.

    Notes
    -----
    Cuadros, Munaro & Munareto (2010) fit the stiction ellipse only to the points that carry
    information on the motion; in the pendulum's ``(x, i)`` loop the stuck phases pile many
    samples on the two nearly vertical sides, which would otherwise dominate the fit.
    """
    speed = np.abs(np.asarray(v, dtype=np.float64))
    if not np.isfinite(threshold) or threshold < 0:
        msg = f"SIPO threshold must be a non-negative speed [m/s], got {threshold!r}"
        raise InputError(msg)
    finite(speed, "SIPO velocity")
    return np.asarray(speed > threshold, dtype=np.bool_)


def expand_to_contain(
    ellipse: Ellipse, x: npt.ArrayLike, y: npt.ArrayLike
) -> tuple[Ellipse, float]:
    """Grow an ellipse about its centre until it holds every point.

    Parameters
    ----------
    ellipse : Ellipse
        Ellipse to grow.
    x, y : array_like of float, shape (n,)
        Points, same units as the ellipse.

    Returns
    -------
    expanded : Ellipse
        ``ellipse.scaled(scale)``.
    scale : float
        Smallest factor >= 1 on both radii for which every point is inside or on it.

    Raises
    ------
    InputError
        If there are no points, the shapes differ or they hold NaN or infinity.

    Notes
    -----
    The seed searches the factor in one dimension (METHODS.md §3.2 step 6). Scaling the
    radii by ``s`` scales every point's normalised radius by ``1 / s``, so the answer is
    exact in closed form: ``s = max(1, max_k radius(x_k, y_k))``.
    """
    px, py = _check_points(x, y)
    if px.size == 0:
        msg = "no points to contain"
        raise InputError(msg)
    scale = max(1.0, float(np.max(ellipse.radius(px, py))))
    return ellipse.scaled(scale), scale


def _check_points(x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    px = np.asarray(x, dtype=np.float64)
    py = np.asarray(y, dtype=np.float64)
    if px.ndim != 1 or px.shape != py.shape:
        msg = f"x and y must be 1-D arrays of one length, got shapes {px.shape} and {py.shape}"
        raise InputError(msg)
    return finite(px, "x"), finite(py, "y")


def fit_ellipse(x: npt.ArrayLike, y: npt.ArrayLike, *, metric: Metric = "standardized",
                start: Ellipse | None = None, tol: float = 1e-14) -> Ellipse:
    """Fit an ellipse to points by orthogonal-distance least squares.

    Parameters
    ----------
    x, y : array_like of float, shape (n,)
        Point coordinates, e.g. cart position [m] and motor current [A]; n >= 5.
    metric : {"standardized", "euclidean"}
        In which plane distances are measured. ``"standardized"`` (default): each coordinate
        divided by its standard deviation, so the fit does not depend on the units of `x`
        and `y` (m or mm, A or mA): what ``(x, i)`` data need. ``"euclidean"``: distances in
        the data's units, for `x` and `y` of one unit.
    start : Ellipse, optional
        Start the refinement here instead of at the algebraic fit (steps 1-2 below are
        skipped), e.g. the full-data ellipse when refitting bootstrap resamples of it.
    tol : float
        Relative tolerance of the refinement (on the parameters, the cost and its gradient);
        the default polishes to rounding error, 1e-8 is plenty for a bootstrap replicate.

    Returns
    -------
    Ellipse
        The fitted ellipse (``a >= b``, ``phi`` in ``[-pi/2, pi/2)``), with the RMS orthogonal
        distance in the chosen metric (standard deviations, or the data's unit).

    Raises
    ------
    InputError
        If `x` and `y` are not 1-D arrays of one length, or hold NaN or infinity.
    MethodError
        If there are fewer than 5 points, the points are collinear or a coordinate is
        constant, the best conic through them is not an ellipse (a hyperbola or parabola),
        or the fitted ellipse is degenerate (extremely thin or large).

    Warns
    -----
    ConvergenceWarning
        If the geometric refinement stops at its evaluation limit.

    Notes
    -----
    The points are centred on their mean and divided by the metric's scale (one common scale
    for ``"euclidean"``), which keeps every step well conditioned for data such as ``x`` ~
    0.03 m, ``i`` ~ 0.3 A centred far from zero. In that plane:

    1. The unconstrained algebraic conic fit (smallest singular vector of the design matrix)
       must be elliptic, ``4AC - B^2 > 0``: otherwise the data are not an ellipse and the
       ellipse-specific fit below would force one onto them.
    2. The direct ellipse-specific fit of Halir & Flusser (1998) gives the starting ellipse.
    3. Levenberg-Marquardt refines ``(xc, yc, log a, log b, phi)`` on the signed orthogonal
       distances. Each point's nearest point on the ellipse is solved to machine precision
       (:func:`_foot_points`); the Jacobian follows in closed form from it, because the
       distance is stationary in the foot point: ``dd/dp = -n . dX/dp``, ``n`` the unit
       normal and ``X`` the ellipse point.

    The result is mapped back to the data's units exactly (an axis scaling maps an ellipse
    onto an ellipse). Points exactly on an ellipse are fitted to rounding error.
    """
    px, py = _check_points(x, y)
    if px.size < MIN_POINTS:
        msg = f"an ellipse fit needs at least {MIN_POINTS} points, got {px.size}"
        raise MethodError(msg)
    if metric not in ("standardized", "euclidean"):
        msg = f"metric must be 'standardized' or 'euclidean', got {metric!r}"
        raise InputError(msg)
    centre = np.array([np.mean(px), np.mean(py)])
    spread = np.array([np.std(px), np.std(py)])
    if np.any(spread == 0):
        axis = "x" if spread[0] == 0 else "y"
        msg = f"points are collinear: {axis} is constant"
        raise MethodError(msg)
    scale = spread if metric == "standardized" else np.full(2, np.sqrt(np.mean(spread**2)))
    u, w = (px - centre[0]) / scale[0], (py - centre[1]) / scale[1]
    if start is None:
        _check_elliptic(u, w)
        first = _conic_to_geometric(_direct_fit(u, w))
    else:
        first = _to_scaled_plane(start, centre, scale)
    params, rms = _refine(u, w, first, tol)
    fitted = _to_data_units(params, centre, scale)
    # judge the shape in the fit's own (scaled) plane: in data units the axis ratio also
    # carries the ratio of the units (metres against amperes) and says nothing of shape
    if params[2:4].min() < _MIN_AXIS_RATIO * params[2:4].max() or params[2:4].max() > _MAX_SIZE:
        msg = (
            "ellipse fit is degenerate (axis ratio or size extreme): the points lie on a "
            "nearly straight or parabolic arc"
        )
        raise MethodError(msg)
    if metric == "euclidean":
        rms *= float(scale[0])
    return Ellipse(*fitted, rms_orthogonal=rms, n_points=int(px.size))


def _check_elliptic(u: FloatArray, w: FloatArray) -> None:
    """Reject collinear points and points whose best general conic is not an ellipse."""
    sv = np.linalg.svd(np.column_stack([u, w]), compute_uv=False)
    if sv[1] < _COLLINEAR_RATIO * sv[0]:
        msg = "points are collinear: no ellipse through them"
        raise MethodError(msg)
    design = np.column_stack([u * u, u * w, w * w, u, w, np.ones_like(u)])
    conic = np.linalg.svd(design, full_matrices=False)[2][-1]
    disc = 4.0 * conic[0] * conic[2] - conic[1] ** 2
    if disc <= _ELLIPTIC_DISCRIMINANT:
        kind = "parabola" if abs(disc) <= _ELLIPTIC_DISCRIMINANT else "hyperbola"
        msg = f"points are not elliptic: their best conic is a {kind} (4AC - B^2 = {disc:.3g})"
        raise MethodError(msg)


def _direct_fit(u: FloatArray, w: FloatArray) -> FloatArray:
    """Conic ``[A, B, C, D, E, F]`` of the Halir & Flusser (1998) direct ellipse fit."""
    quad = np.column_stack([u * u, u * w, w * w])
    lin = np.column_stack([u, w, np.ones_like(u)])
    s1, s2, s3 = quad.T @ quad, quad.T @ lin, lin.T @ lin
    try:
        t = -scipy.linalg.solve(s3, s2.T, assume_a="pos")
    except (np.linalg.LinAlgError, scipy.linalg.LinAlgError) as err:
        msg = "ellipse fit is singular: the points do not span a conic"
        raise MethodError(msg) from err
    m = s1 + s2 @ t
    # Premultiply by the inverse of the constraint matrix [[0, 0, 2], [0, -1, 0], [2, 0, 0]].
    m = np.vstack([m[2] / 2.0, -m[1], m[0] / 2.0])
    vecs = np.real(np.linalg.eig(m)[1])
    constraint = 4.0 * vecs[0] * vecs[2] - vecs[1] ** 2
    if not np.any(constraint > 0):
        msg = "direct ellipse fit found no elliptic solution"
        raise MethodError(msg)
    quad_coef = vecs[:, int(np.argmax(constraint))]
    return np.concatenate([quad_coef, t @ quad_coef])


def _conic_to_geometric(conic: FloatArray) -> FloatArray:
    """``[xc, yc, a, b, phi]`` of an elliptic conic ``A x^2 + B x y + C y^2 + D x + E y + F``."""
    A, B, C, D, E, F = conic
    q = np.array([[A, B / 2.0], [B / 2.0, C]])
    centre = np.linalg.solve(2.0 * q, -np.array([D, E]))
    value = F + 0.5 * (D * centre[0] + E * centre[1])
    vals, vecs = np.linalg.eigh(q / -value)
    if vals[0] <= 0:
        msg = "ellipse fit is degenerate: its conic has no real interior"
        raise MethodError(msg)
    phi = np.arctan2(vecs[1, 0], vecs[0, 0])
    return np.array([centre[0], centre[1], vals[0] ** -0.5, vals[1] ** -0.5, phi])


@numba.njit(cache=True, error_model="numpy")
def _foot_points(
    q0: FloatArray, q1: FloatArray, a: float, b: float
) -> tuple[FloatArray, FloatArray]:
    """Nearest points on the axis-aligned ellipse ``(f0/a)^2 + (f1/b)^2 = 1`` to ``(q0, q1)``.

    Notes
    -----
    In the first quadrant with ``a >= b`` (other cases by symmetry and swapping), the foot
    is ``f0 = a^2 y0 / (u + a^2 - b^2)``, ``f1 = b^2 y1 / u`` where ``u > 0`` is the root of
    ``(a y0 / (u + a^2 - b^2))^2 + (b y1 / u)^2 = 1`` (``u = t + b^2`` with ``t`` Eberly's
    Lagrange multiplier, shifted so no cancellation occurs near ``t = -b^2``). That function is
    convex and decreasing, and its root lies in ``[max(a y0 - a^2 + b^2, b y1),
    hypot(a y0, b y1)]``: Newton from the lower bound rises monotonically to it; steps leaving
    the bracket bisect instead. Points on the major axis (``y1 = 0``) have a closed form.
    Compiled: each fit evaluates it for every point at every step, and a bootstrap refits
    a hundred times.
    """
    swap = a < b
    if swap:
        a, b = b, a
    d = a * a - b * b
    f0 = np.empty(q0.size)
    f1 = np.empty(q0.size)
    for k in range(q0.size):
        p0, p1 = (q1[k], q0[k]) if swap else (q0[k], q1[k])
        y0, y1 = abs(p0), abs(p1)
        if y1 == 0.0:
            # between the centre and the evolute's cusp the nearest point leaves the axis
            g0 = a * a * y0 / d if a * y0 < d else a
            g1 = b * math.sqrt(max(0.0, 1.0 - (g0 / a) ** 2))
        else:
            ay0, by1 = a * y0, b * y1
            lo, hi = max(ay0 - d, by1), math.hypot(ay0, by1)
            u = lo
            for _ in range(_FOOT_MAX_ITER):
                r0, r1 = ay0 / (u + d), by1 / u
                g = r0 * r0 + r1 * r1 - 1.0
                if g == 0.0:
                    break
                if g > 0.0:
                    lo = u
                else:
                    hi = u
                new = u + g / (2.0 * (r0 * r0 / (u + d) + r1 * r1 / u))
                if not (lo <= new <= hi):
                    new = 0.5 * (lo + hi)
                done = abs(new - u) <= _FOOT_RTOL * u
                u = new
                if done:
                    break
            g0, g1 = a * a * y0 / (u + d), b * b * y1 / u
        g0, g1 = math.copysign(g0, p0), math.copysign(g1, p1)
        if swap:
            f0[k], f1[k] = g1, g0
        else:
            f0[k], f1[k] = g0, g1
    return f0, f1


def _distances(p: FloatArray, u: FloatArray, w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Signed orthogonal distances (outside > 0) and their Jacobian in ``p``.

    ``p = [xc, yc, log a, log b, phi]``; the log keeps the semi-axes positive without bounds.
    """
    xc, yc, log_a, log_b, phi = p
    a, b = np.exp(log_a), np.exp(log_b)
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = u - xc, w - yc
    q0, q1 = c * dx + s * dy, c * dy - s * dx
    f0, f1 = _foot_points(q0, q1, a, b)
    n0, n1 = f0 / (a * a), f1 / (b * b)
    norm = np.hypot(n0, n1)
    n0, n1 = n0 / norm, n1 / norm
    dist = (q0 - f0) * n0 + (q1 - f1) * n1
    jac = np.column_stack(
        [-(c * n0 - s * n1), -(s * n0 + c * n1), -n0 * f0, -n1 * f1, n0 * f1 - n1 * f0]
    )
    return dist, jac


def _refine(u: FloatArray, w: FloatArray, start: FloatArray, tol: float = 1e-14
            ) -> tuple[FloatArray, float]:
    """Orthogonal-distance fit from `start`; returns ``[xc, yc, a, b, phi]`` and the RMS."""
    cache: dict[bytes, tuple[FloatArray, FloatArray]] = {}

    def evaluate(p: FloatArray) -> tuple[FloatArray, FloatArray]:
        key = p.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = _distances(p, u, w)
        return cache[key]

    p0 = np.array([start[0], start[1], np.log(start[2]), np.log(start[3]), start[4]])
    result = scipy.optimize.least_squares(
        lambda p: evaluate(p)[0],
        p0,
        jac=lambda p: evaluate(p)[1],
        method="lm",
        xtol=tol,
        ftol=tol,
        gtol=tol,
    )
    if result.status == 0:
        msg = f"ellipse refinement stopped after {result.nfev} evaluations"
        warnings.warn(msg, ConvergenceWarning, stacklevel=3)
    p = result.x
    rms = float(np.sqrt(np.mean(result.fun**2)))
    return np.array([p[0], p[1], np.exp(p[2]), np.exp(p[3]), p[4]]), rms


def _to_scaled_plane(e: Ellipse, centre: FloatArray, scale: FloatArray) -> FloatArray:
    """``[xc, yc, a, b, phi]`` of `e` in the centred, scaled plane (:func:`_to_data_units`
    inverted)."""
    c, s = np.cos(e.phi), np.sin(e.phi)
    shape = np.diag(1.0 / scale) @ np.array([[c, -s], [s, c]]) @ np.diag([e.a, e.b])
    left, sv, _ = np.linalg.svd(shape)
    angle = float(np.arctan2(left[1, 0], left[0, 0]))
    return np.array([(e.xc - centre[0]) / scale[0], (e.yc - centre[1]) / scale[1],
                     sv[0], sv[1], (angle + np.pi / 2) % np.pi - np.pi / 2])


def _to_data_units(
    params: FloatArray, centre: FloatArray, scale: FloatArray
) -> tuple[float, float, float, float, float]:
    """Map ``[xc, yc, a, b, phi]`` from the centred, scaled plane back to the data's units.

    The ellipse is ``centre + diag(scale) (c' + R(phi') diag(a', b') z)``, ``|z| = 1``; the
    singular value decomposition of ``diag(scale) R(phi') diag(a', b')`` gives its semi-axes
    (singular values) and axis directions (left singular vectors).
    """
    xc, yc, a, b, phi = params
    c, s = np.cos(phi), np.sin(phi)
    shape = np.diag(scale) @ np.array([[c, -s], [s, c]]) @ np.diag([a, b])
    left, sv, _ = np.linalg.svd(shape)
    angle = float(np.arctan2(left[1, 0], left[0, 0]))
    angle = (angle + np.pi / 2) % np.pi - np.pi / 2
    return (
        float(centre[0] + scale[0] * xc),
        float(centre[1] + scale[1] * yc),
        float(sv[0]),
        float(sv[1]),
        angle,
    )
