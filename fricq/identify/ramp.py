"""Open-loop ramp identification of ``Fs, Fc, Fv`` per direction (METHODS.md section 3.1).

A ramp test holds the rod hanging and ramps the motor current slowly in one direction: the
cart sticks until the holding force reaches ``Fs``, slides over its travel while the ramp
goes on, and stops once the current has returned to zero. One *test* is one such ramp.
Per test, ``Fs, Fc, Fv`` of the test's direction minimise the position error

    J = sum_k (x(t_k) - x_hat(t_k))^2

where ``x_hat`` is the full nonlinear cart-pendulum (:mod:`fricq.physics.simulate`, rod
included) driven by the measured current from the test's initial state, with the Karnopp
friction model and a fixed band ``DV``. The constraint ``Fs >= Fc >= 0, Fv >= 0`` of the seed
(MATLAB ``fmincon``) becomes simple bounds on ``(Fc, Fs - Fc, Fv) >= 0`` for
``scipy.optimize.least_squares``; its Jacobian is a forward-difference stencil simulated as
one :func:`~fricq.physics.simulate_batch` call in parallel threads, or as serial runs inside
the worker processes that fit many tests at once (each parameter set counts as one
simulator call in ``n_sim_calls``).

The start is read off the data, so the fit needs few simulator calls: ``Fs`` is the largest
holding force (:func:`fricq.physics.holding_force`, the motor force plus the swinging rod's
reaction) while the cart was still stuck, and ``Fc, Fv`` come from a straight-line fit of
``F_hold - M_eff xdd`` against the velocity of the sliding phase.

Why Karnopp with a fixed ``DV``: it is the model the seed fits, and it is continuous enough
in its parameters for a gradient method. ``DV`` itself is not identifiable from position
data of a slow ramp (it only delays the break-away by the time the cart needs to leave the
band, ``sqrt(2 M DV / (beta rate))``); a wrong ``DV`` shifts ``Fs`` slightly (measured in
``docs/ramp.md``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize
import scipy.signal
import scipy.stats
from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d

from fricq._typing import FloatArray
from fricq.errors import MethodError
from fricq.identify.base import IdentificationResult
from fricq.io.recording import Recording, check_recording
from fricq.parallel import default_jobs, in_worker, map_jobs
from fricq.physics.cartpole import holding_force, rod_terms
from fricq.physics.simulate import simulate, simulate_batch
from fricq.rig import FrictionParams, Rig

__all__ = [
    "RAMP_PARAMS",
    "RampFit",
    "RampMethod",
    "RampSegment",
    "RampTestFit",
    "find_ramps",
    "fit_ramp_test",
    "pool_ramp_results",
    "pool_ramp_tests",
    "ramp_start",
    "state_at",
]

#: Parameters a ramp fit estimates, in the identify JSON's order.
RAMP_PARAMS = ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg")
_SIDE = {1: "pos", -1: "neg"}
# Rod-state fit half-window [s]: a quadratic through +-20 ms of a quantised angle gives the
# swing rate to ~1e-2 rad/s; the cubic term of a 1.4 s swing is below 1e-4 rad there.
_ROD_FIT_S = 0.02
# Savitzky-Golay window for the start's velocity and acceleration [s].
_SG_WINDOW_S = 0.04
# Moving average of the current for finding ramps [s] (a 0.02 A noise becomes ~3 mA).
_SMOOTH_I_S = 0.02
# Time before the ramp kept at the start of a window [s] (the cart rests there).
_LEAD_S = 0.05
_XTOL, _FTOL = 1e-5, 1e-6


@dataclass(frozen=True, slots=True)
class RampSegment:
    """One ramp test found in a recording.

    Attributes
    ----------
    direction : int
        +1 for a ramp pushing towards +x, -1 towards -x.
    start, stop : int
        Sample indices of the test window in the recording (``stop`` exclusive): from just
        before the current leaves zero to shortly after the cart has stopped.
    t0, t1 : float
        Times of the first and last sample of the window [s].
    i_peak : float
        Largest current magnitude of the ramp [A].
    travel : float
        Distance the cart moved in the window [m], positive.
    """

    direction: int
    start: int
    stop: int
    t0: float
    t1: float
    i_peak: float
    travel: float

    @property
    def side(self) -> str:
        """``pos`` or ``neg``: the parameter suffix of the direction."""
        return _SIDE[self.direction]


@dataclass(frozen=True, slots=True, eq=False)
class RampTestFit:
    """The fit of one ramp test.

    Attributes
    ----------
    segment : RampSegment
        Where the test lies in its recording.
    Fs, Fc, Fv : float
        Estimates for the test's direction [N, N, N s/m].
    start : tuple of 3 float
        ``(Fs, Fc, Fv)`` the optimiser started from.
    fit_rmse_m : float
        Root-mean-square position error of the fitted model [m].
    fit_pct : float
        ``100 (1 - ||x - x_hat|| / ||x - mean(x)||)`` over the window [%].
    n_sim_calls : int
        Simulated parameter sets, stencils included.
    converged : bool
        Whether the optimiser met its tolerance within the budget.
    t, i, x, x_sim : ndarray, shape (n,)
        The window's time [s], current [A], measured and simulated position [m].
    """

    segment: RampSegment
    Fs: float
    Fc: float
    Fv: float
    start: tuple[float, float, float]
    fit_rmse_m: float
    fit_pct: float
    n_sim_calls: int
    converged: bool
    t: FloatArray
    i: FloatArray
    x: FloatArray
    x_sim: FloatArray

    @property
    def params(self) -> dict[str, float]:
        """The estimates under their identify names (``Fs_pos`` ... for the direction)."""
        s = self.segment.side
        return {f"Fs_{s}": self.Fs, f"Fc_{s}": self.Fc, f"Fv_{s}": self.Fv}

    def summary(self) -> dict[str, Any]:
        """The test's entry in ``diagnostics["tests"]`` (JSON-ready)."""
        return {"direction": self.segment.side, "t0": self.segment.t0, "t1": self.segment.t1,
                "params": self.params, "fit_rmse_m": self.fit_rmse_m,
                "fit_pct": self.fit_pct, "n_sim_calls": self.n_sim_calls,
                "converged": self.converged}


@dataclass(frozen=True, slots=True, eq=False)
class RampFit:
    """Every test of a recording and the pooled result."""

    result: IdentificationResult
    tests: tuple[RampTestFit, ...]


# ---------------------------------------------------------------------------------------
# finding the tests


def _rest_runs(x: FloatArray, n_rest: int, x_tol: float) -> FloatArray:
    """Boolean mask: sample k starts ``n_rest`` samples within which x moves <= x_tol."""
    n_rest = max(1, min(n_rest, x.size))
    hi = maximum_filter1d(x, n_rest, origin=-(n_rest // 2))
    lo = minimum_filter1d(x, n_rest, origin=-(n_rest // 2))
    rest = np.asarray((hi - lo) <= x_tol)
    rest[x.size - n_rest + 1:] = False
    return rest


def _sign_runs(active: FloatArray) -> list[tuple[int, int, int]]:
    """(sign, start, stop) of each maximal run of equal nonzero sign."""
    edges = np.flatnonzero(np.diff(active) != 0) + 1
    bounds = np.concatenate([[0], edges, [active.size]])
    return [(int(active[a]), int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:],
                                                            strict=True) if active[a] != 0]


def _current_zero(i: FloatArray) -> float:
    """Current below which the command counts as off [A]: noise-robust, 2 % of the peak."""
    noise = 1.4826 * float(np.median(np.abs(np.diff(i) - np.median(np.diff(i))))) / math.sqrt(2)
    return max(0.02 * float(np.max(np.abs(i))), 5.0 * noise, 1e-9)


def _is_ramp(t: FloatArray, mag: FloatArray) -> bool:
    """A slow monotone rise that ends in a drop from near its peak.

    `mag` is the smoothed current magnitude of one sign run. The last sample at 90 % of
    the run's (95th-percentile) peak must lie in the run's last tenth, and a straight line
    must explain the rise before it (R^2 > 0.9). A limit cycle's current also rises while
    the cart sticks, but it decays while the cart slides, so it fails the first test.
    """
    peak = float(np.percentile(mag, 95))
    k_peak = int(np.flatnonzero(mag >= 0.9 * peak)[-1])
    dur = t[-1] - t[0]
    if k_peak < 5 or t[-1] - t[k_peak] > 0.1 * dur + 2.0 * (t[1] - t[0]):
        return False
    tr, mr = t[: k_peak + 1], mag[: k_peak + 1]
    slope, icpt = np.polyfit(tr, mr, 1)
    ss_res = float(np.sum((mr - (slope * tr + icpt)) ** 2))
    ss_tot = float(np.sum((mr - mr.mean()) ** 2))
    return bool(slope > 0 and ss_tot > 0 and 1.0 - ss_res / ss_tot > 0.9)


def _box(y: FloatArray, n: int) -> FloatArray:
    """Centred moving average over `n` samples (zero phase; straight lines pass unchanged
    away from the ends, a step keeps its area)."""
    n = n | 1  # an even window is centred half a sample off: a lag
    if n <= 1:
        return y
    return np.asarray(uniform_filter1d(y, n, mode="nearest"), dtype=np.float64)


def find_ramps(
    rec: Recording,
    *,
    x_tol: float = 1e-4,
    min_travel: float = 0.005,
    rest_s: float = 0.1,
    settle_s: float = 0.2,
    min_rise_s: float = 0.2,
) -> tuple[RampSegment, ...]:
    """Find the ramp tests of `rec` and their directions.

    Parameters
    ----------
    rec : Recording
        A log of ramp tests: rod hanging (when it has an angle), current ramped slowly
        from zero in one direction, then back to zero, in either order and any number.
    x_tol : float
        Position band that counts as rest [m] (a few encoder counts).
    min_travel : float
        Least cart travel for a ramp to count as a test [m].
    rest_s : float
        How long the cart must stay within `x_tol` to count as stopped [s].
    settle_s : float
        Rest kept in the window after the cart has stopped [s].
    min_rise_s : float
        Shortest ramp (current leaving zero to its peak) [s].

    Returns
    -------
    tuple of RampSegment
        In time order.

    Raises
    ------
    MethodError
        If the log holds no ramp test (rod not hanging, no slow monotone current ramp, or
        the cart does not move); the message names the file and the reason.
    """
    check_recording(rec, min_samples=10)
    if rec.theta is not None:
        hanging = float(np.mean(np.abs(rec.theta) > 0.5 * np.pi))
        if hanging < 0.9:
            msg = (f"no ramp test found: the rod hangs in only {100 * hanging:.0f} % of the "
                   "samples (ramp tests need the rod hanging, theta near pi)")
            raise MethodError(msg, source=rec.source)
    t, i, x = rec.t, rec.i, rec.x
    dt = rec.sample_time
    i0 = _current_zero(i)
    i = _box(i, int(round(_SMOOTH_I_S / dt)))
    active = np.where(i > i0, 1, np.where(i < -i0, -1, 0))
    rest = _rest_runs(x, int(round(rest_s / dt)), x_tol)
    runs = [r for r in _sign_runs(active) if t[r[2] - 1] - t[r[1]] >= min_rise_s]
    found: list[RampSegment] = []
    last_stop = 0
    for j, (sign, a, b) in enumerate(runs):
        if not _is_ramp(t[a:b], sign * i[a:b]):
            continue
        nxt = runs[j + 1][1] if j + 1 < len(runs) else t.size
        stopped = np.flatnonzero(rest[b:nxt])
        if stopped.size == 0:
            continue
        stop = min(nxt, b + int(stopped[0]) + int(round((rest_s + settle_s) / dt)))
        start = max(last_stop, a - int(round(_LEAD_S / dt)), 0)
        travel = sign * float(x[stop - 1] - x[start])
        if travel < min_travel or not rest[start]:
            continue
        found.append(RampSegment(direction=sign, start=start, stop=stop, t0=float(t[start]),
                                 t1=float(t[stop - 1]),
                                 i_peak=float(np.max(np.abs(rec.i[a:b]))),
                                 travel=travel))
        last_stop = stop
    if not found:
        msg = (f"no ramp test found: no slow monotone current ramp from rest that moves the "
               f"cart by {1e3 * min_travel:g} mm or more (rod hanging, current to zero after)")
        raise MethodError(msg, source=rec.source)
    return tuple(found)


# ---------------------------------------------------------------------------------------
# one test


@dataclass(frozen=True, slots=True, eq=False)
class _Window:
    """A test window on a uniform time base with what the fit and the start need."""

    t: FloatArray
    i: FloatArray
    x: FloatArray
    theta: FloatArray
    omega: FloatArray
    x0: tuple[float, float, float, float]


def state_at(rec: Recording, t0: float, *, half_window_s: float = _ROD_FIT_S
             ) -> tuple[float, float, float, float]:
    """Plant state ``(x, theta, xdot, thetadot)`` [m, rad, m/s, rad/s] of `rec` at `t0`.

    Quadratic least-squares fits through the samples within `half_window_s` of `t0`
    (one-sided at the ends of the log), evaluated at `t0`: a quantised encoder gives
    rates to ~1e-2 rad/s over +-20 ms, where a derivative of neighbouring samples would
    jump by a whole count per sample interval. The angle is unwrapped for the fit and
    wrapped back to (-pi, pi]; zeros on a plain axis.

    Parameters
    ----------
    rec : Recording
        The log.
    t0 : float
        Time of the state [s], within the log.
    half_window_s : float
        Half-width of the fit window [s].
    """
    near = np.flatnonzero(np.abs(rec.t - t0) <= half_window_s)
    if near.size < 3:
        k = int(np.argmin(np.abs(rec.t - t0)))
        near = np.arange(max(0, k - 1), min(rec.t.size, k + 2))
    tt = rec.t[near] - t0

    def value_rate(y: FloatArray) -> tuple[float, float]:
        if tt.size < 3:
            return float(y[np.argmin(np.abs(tt))]), 0.0
        c = np.polyfit(tt, y, 2)
        return float(c[2]), float(c[1])

    x0, v0 = value_rate(rec.x[near])
    if rec.theta is None:
        return x0, 0.0, v0, 0.0
    th0, om0 = value_rate(np.unwrap(rec.theta[near]))
    return x0, float(np.angle(np.exp(1j * th0))), v0, om0


def _window(rec: Recording, seg: RampSegment, i_smooth_s: float = 0.0) -> _Window:
    t = rec.t[seg.start: seg.stop]
    i = _box(rec.i[seg.start: seg.stop], int(round(i_smooth_s / rec.sample_time)))
    x = rec.x[seg.start: seg.stop]
    if rec.theta is None:
        zero = np.zeros_like(t)
        return _Window(t, i, x, zero, zero, (float(x[0]), 0.0, 0.0, 0.0))
    # the branch of the angle does not matter: only sin and cos of it enter the model
    theta = np.unwrap(rec.theta[seg.start: seg.stop])
    _, th0, _, om0 = state_at(rec, seg.t0)
    # the cart rests at the window start (find_ramps checks it): x as measured, v = 0
    return _Window(t, i, x, theta, _smooth_derivative(t, theta, 1),
                   (float(x[0]), th0, 0.0, om0))


def _smooth_derivative(t: FloatArray, y: FloatArray, order: int) -> FloatArray:
    """Savitzky-Golay derivative of `y` sampled at `t` (treated as uniform)."""
    dt = float(np.median(np.diff(t)))
    n = max(5, int(round(_SG_WINDOW_S / dt)) | 1)
    if n >= y.size:
        n = y.size - 1 if y.size % 2 == 0 else y.size
    poly = min(3, n - 1)
    return np.asarray(scipy.signal.savgol_filter(y, n, poly, deriv=order, delta=dt,
                                                 mode="interp"), dtype=np.float64)


def ramp_start(rec: Recording, rig: Rig, seg: RampSegment) -> tuple[float, float, float]:
    """Data-driven start ``(Fs, Fc, Fv)`` [N, N, N s/m] for the fit of test `seg`.

    ``Fs`` is the largest holding force (motor force plus rod reaction,
    :func:`fricq.physics.holding_force`) while the cart still rests; ``Fc, Fv`` are a
    straight-line fit of ``F_hold - M_eff xdd`` against the velocity over the fast part of
    the slide (the cart equation with the rod substituted, METHODS.md section 3.3).
    """
    w = _window(rec, seg)
    return _start(w, rig, seg.direction, x_tol=_x_tol(rig))


def _start(w: _Window, rig: Rig, s: int, *, x_tol: float) -> tuple[float, float, float]:
    mech = rig.mechanics
    f_hold = s * holding_force(mech, mech.beta * w.i, w.theta, w.omega)
    moved = np.flatnonzero(s * (w.x - w.x[0]) > x_tol)
    k_b = int(moved[0]) if moved.size else w.x.size - 1
    fs0 = float(np.max(f_hold[: max(k_b, 1)]))
    v = s * _smooth_derivative(w.t, w.x, 1)
    a = s * _smooth_derivative(w.t, w.x, 2)
    m_rod, _ = rod_terms(mech, w.theta, w.omega)
    y = f_hold - (mech.M + m_rod) * a
    fast = v > 0.2 * float(np.max(v))
    fc0, fv0 = 0.9 * fs0, 0.0
    if np.count_nonzero(fast) >= 5:
        fv0, fc0 = (float(c) for c in np.polyfit(v[fast], y[fast], 1))
        if fv0 < 0:
            fv0, fc0 = 0.0, float(np.mean(y[fast]))
    fs0 = max(fs0, 1e-3)
    fc0 = min(max(fc0, 0.0), fs0)
    return fs0, fc0, max(fv0, 0.0)


def _feasible_start(w: _Window, rig: Rig, s: int, start: tuple[float, float, float]
                    ) -> tuple[float, float, float]:
    """`start` moved inside what the data allow: the cart broke away, so ``Fs`` lies
    below the largest holding force of the window; a model that never moves has no
    gradient to leave from. Then ``0 <= Fc <= Fs`` and ``Fv >= 0``."""
    mech = rig.mechanics
    f_max = float(np.max(s * holding_force(mech, mech.beta * w.i, w.theta, w.omega)))
    fs = min(max(start[0], 0.0), 0.95 * f_max)
    return fs, min(max(start[1], 0.0), fs), max(start[2], 0.0)


def _x_tol(rig: Rig) -> float:
    """Motion threshold: three encoder counts, or 30 um with an ideal encoder [m]."""
    res = rig.sensors.x_resolution
    return 3.0 * res if res > 0 else 3e-5


class _Model:
    """Position of the window simulated for parameter vectors ``z = (Fc, Fs - Fc, Fv)``."""

    def __init__(self, w: _Window, rig: Rig, s: int, DV: float, n_sub: int) -> None:
        self.w, self.rig, self.side, self.DV, self.n_sub = w, rig, _SIDE[s], DV, n_sub
        T = rig.controller.sample_time
        n = int(round((w.t[-1] - w.t[0]) / T)) + 1
        self.duration = n * T
        # the current read linearly onto the controller ticks: a log slower than the
        # controller holds each sample for several ticks, and a zero-order hold of a drop
        # that happened between two log samples adds up to a whole log interval of force
        ticks = w.t[0] + np.arange(n) * T
        self.i_open = (ticks, np.interp(ticks, w.t, w.i))
        self.calls = 0
        self._last: tuple[FloatArray, FloatArray] | None = None

    def friction(self, z: FloatArray) -> FrictionParams:
        # the other direction gets the same values: the test hardly moves that way (a
        # small back-slide while the rod swings after the stop) and needs some friction
        fc, dfs, fv = (float(v) for v in z)
        return FrictionParams(model="karnopp", DV=self.DV, Fs_pos=fc + dfs, Fs_neg=fc + dfs,
                              Fc_pos=fc, Fc_neg=fc, Fv_pos=fv, Fv_neg=fv)

    def positions(self, zs: Sequence[FloatArray]) -> FloatArray:
        """Simulated positions at the window's samples, one row per parameter vector."""
        self.calls += len(zs)
        out = np.empty((len(zs), self.w.t.size))
        if in_worker():
            # a forked worker must not enter the OpenMP runtime its parent started: the
            # single-run kernel is serial, and the processes fill the cores already
            for j, z in enumerate(zs):
                r = simulate(self.rig.with_friction(self.friction(z)), duration=self.duration,
                             mode="open", i_open=self.i_open, x0=self.w.x0, n_sub=self.n_sub)
                out[j] = np.interp(self.w.t, r.t, r.x_true)
            return out
        b = simulate_batch(self.rig, [self.friction(z) for z in zs], duration=self.duration,
                           mode="open", i_open=self.i_open, x0=[self.w.x0] * len(zs),
                           n_sub=self.n_sub)
        for j in range(len(zs)):
            out[j] = np.interp(self.w.t, b.t, b.x_true[j])
        return out

    def residual(self, z: FloatArray) -> FloatArray:
        r: FloatArray = self.positions([z])[0] - self.w.x
        self._last = (np.array(z, dtype=float), r)
        return r

    def jacobian(self, z: FloatArray, steps: FloatArray) -> FloatArray:
        if self._last is not None and np.array_equal(self._last[0], z):
            base = self._last[1] + self.w.x
            pert = self.positions([z + np.eye(3)[j] * steps[j] for j in range(3)])
        else:
            rows = self.positions([z] + [z + np.eye(3)[j] * steps[j] for j in range(3)])
            base, pert = rows[0], rows[1:]
        jac: FloatArray = ((pert - base) / steps[:, None]).T
        return jac


def fit_ramp_test(
    rec: Recording,
    rig: Rig,
    seg: RampSegment,
    *,
    DV: float = 0.002,
    start: tuple[float, float, float] | None = None,
    max_sim_calls: int = 300,
    rel_step: float = 0.01,
    n_sub: int = 8,
    i_smooth_s: float = 0.01,
) -> RampTestFit:
    """Fit ``Fs, Fc, Fv`` of one test by the simulated position error.

    Parameters
    ----------
    rec : Recording
        The log holding the test.
    rig : Rig
        Mechanics, ``beta``, sensors and controller rate of the rig; its friction is unused.
    seg : RampSegment
        The test (from :func:`find_ramps`).
    DV : float
        Karnopp band of the fitted model [m/s], fixed.
    start : (Fs, Fc, Fv), optional
        Start [N, N, N s/m]; default :func:`ramp_start`.
    max_sim_calls : int
        Budget of simulated parameter sets; the optimiser stops when it would exceed it.
    rel_step : float
        Forward-difference step relative to the parameter scale.
    n_sub : int
        Integration sub-steps per controller period of the fit's simulations.
    i_smooth_s : float
        Centred moving average of the measured current before it drives the model [s]
        (0: none). Current noise would otherwise break the model away early.

    Returns
    -------
    RampTestFit
    """
    w = _window(rec, seg, i_smooth_s)
    s = seg.direction
    if start is None:
        start = _start(w, rig, s, x_tol=_x_tol(rig))
    fs0, fc0, fv0 = _feasible_start(w, rig, s, start)
    model = _Model(w, rig, s, DV, n_sub)
    v_top = max(seg.travel / max(seg.t1 - seg.t0, 1e-3), 1e-3)
    scale = np.array([max(fs0, 0.1), max(fs0, 0.1), max(fs0, 0.1) / v_top])
    steps = rel_step * scale
    z0 = np.array([fc0, max(fs0 - fc0, 0.0), fv0])
    # each optimiser iteration costs one residual and a three-set stencil
    max_nfev = max(2, max_sim_calls // 4)
    sol = scipy.optimize.least_squares(
        model.residual, z0, jac=lambda z: model.jacobian(z, steps), bounds=(0.0, np.inf),
        x_scale=scale, method="trf", xtol=_XTOL, ftol=_FTOL, gtol=1e-10, max_nfev=max_nfev)
    fc, dfs, fv = (float(v) for v in sol.x)
    r = sol.fun
    x_sim = r + w.x
    norm = float(np.linalg.norm(w.x - w.x.mean()))
    fit_pct = 100.0 * (1.0 - float(np.linalg.norm(r)) / norm) if norm > 0 else 0.0
    return RampTestFit(segment=seg, Fs=fc + dfs, Fc=fc, Fv=fv, start=(fs0, fc0, fv0),
                       fit_rmse_m=float(np.sqrt(np.mean(r**2))), fit_pct=fit_pct,
                       n_sim_calls=model.calls, converged=bool(sol.status > 0),
                       t=w.t, i=w.i, x=w.x, x_sim=x_sim)


# ---------------------------------------------------------------------------------------
# pooling


def pool_ramp_tests(
    tests: Sequence[dict[str, Any]], *, DV: float, source: str = ""
) -> IdentificationResult:
    """Mean and standard deviation per parameter over test summaries (seed Table 3.2).

    Parameters
    ----------
    tests : sequence of dict
        :meth:`RampTestFit.summary` entries, from one or many recordings.
    DV : float
        The band the tests were fitted with [m/s] (reported, makes the model complete).
    source : str
        Named in the reason when there are no tests.

    Returns
    -------
    IdentificationResult
        ``params``: the means; ``std_errors``: standard errors of the means;
        ``intervals``: 95 % t-intervals of the means (both need two tests of a
        direction); ``diagnostics``: ``n_tests``, ``std`` (sample standard deviation,
        ``ddof=1``, None with one test), ``tests``. ``ok`` needs tests in both directions;
        with one direction only the result is ``inconclusive`` and holds that direction.
    """
    values: dict[str, list[float]] = {k: [] for k in RAMP_PARAMS}
    for test in tests:
        for k, v in test["params"].items():
            values[k].append(float(v))
    params, std, se, ci = {}, {}, {}, {}
    for k, vals in values.items():
        if not vals:
            continue
        arr = np.asarray(vals)
        params[k] = float(arr.mean())
        std[k] = float(arr.std(ddof=1)) if arr.size > 1 else None
        if arr.size > 1:
            se[k] = float(std[k]) / math.sqrt(arr.size)  # type: ignore[arg-type]
            half = float(scipy.stats.t.ppf(0.975, arr.size - 1)) * se[k]
            ci[k] = (params[k] - half, params[k] + half)
    counts = {side: sum(1 for t in tests if t["direction"] == side) for side in ("pos", "neg")}
    diag = {"n_tests": len(tests), "n_tests_pos": counts["pos"], "n_tests_neg": counts["neg"],
            "std": std, "DV": DV, "friction_model": "karnopp", "tests": list(tests)}
    warnings = tuple(f"test at t = {t['t0']:.3g} s ({t['direction']}) did not converge "
                     f"within its simulator budget" for t in tests if not t["converged"])
    missing = [side for side, n in counts.items() if n == 0]
    if len(missing) == 2:
        return IdentificationResult(method="ramp", status="failed", diagnostics=diag,
                                    reason=f"{source}: no ramp tests to pool".lstrip(": "))
    if missing:
        only = "+x" if missing == ["neg"] else "-x"
        absent = ", ".join(f"{p}_{missing[0]}" for p in ("Fs", "Fc", "Fv"))
        reason = f"ramp tests in {only} only: no {absent}"
        return IdentificationResult(method="ramp", status="inconclusive", reason=reason,
                                    params=params, intervals=ci, std_errors=se,
                                    diagnostics=diag, warnings=warnings)
    return IdentificationResult(method="ramp", status="ok", params=params, intervals=ci,
                                std_errors=se, diagnostics=diag, warnings=warnings)


def pool_ramp_results(results: Sequence[IdentificationResult]) -> IdentificationResult:
    """Pool the tests of several recordings' ramp results into one (seed Table 3.2).

    ``fricq identify --method ramp A.csv B.csv`` reports each log on its own; this gives
    the statistics over every test of every log. Results that failed contribute nothing.

    Parameters
    ----------
    results : sequence of IdentificationResult
        ``ramp`` results (``RampMethod().identify`` or the ``methods["ramp"]`` entries of
        :func:`fricq.identify.identify` reports).

    Returns
    -------
    IdentificationResult
        As :func:`pool_ramp_tests` over all their tests.

    Raises
    ------
    MethodError
        If the results were fitted with different ``DV``.
    """
    tests: list[dict[str, Any]] = []
    bands = set()
    for res in results:
        if res.method != "ramp":
            msg = f"can only pool ramp results, got {res.method!r}"
            raise MethodError(msg)
        if "tests" in res.diagnostics:
            tests.extend(res.diagnostics["tests"])
            bands.add(float(res.diagnostics["DV"]))
    if len(bands) > 1:
        msg = f"ramp results were fitted with different DV ({sorted(bands)}): not comparable"
        raise MethodError(msg)
    return pool_ramp_tests(tests, DV=bands.pop() if bands else 0.0, source="pooled")


# ---------------------------------------------------------------------------------------
# the method


def _fit_job(args: tuple[Recording, Rig, RampSegment, dict[str, Any]]) -> RampTestFit:
    rec, rig, seg, opts = args
    return fit_ramp_test(rec, rig, seg, **opts)


def _crop(rec: Recording, seg: RampSegment) -> tuple[Recording, RampSegment]:
    """The test's samples only (plus the rod-fit margin), so a worker gets little to copy."""
    lo = int(np.searchsorted(rec.t, seg.t0 - 2 * _ROD_FIT_S))
    sub = rec.select(np.arange(lo, seg.stop))
    moved = RampSegment(seg.direction, seg.start - lo, seg.stop - lo, seg.t0, seg.t1,
                        seg.i_peak, seg.travel)
    return sub, moved


def _n_workers(n_jobs: int, n_tests: int) -> int:
    if in_worker():
        return 1  # already one of several processes: no pool inside a pool
    n = default_jobs() if n_jobs <= 0 else n_jobs
    # below ~2 tests per worker the process start-up costs more than it saves
    return max(1, min(n, n_tests // 2))


@dataclass(frozen=True, slots=True)
class RampMethod:
    """Open-loop ramp tests: ``Fs, Fc, Fv`` per direction by simulated position error.

    Parameters
    ----------
    DV : float
        Karnopp band of the fitted model [m/s], fixed (the seed's Table 3.1 value).
    min_travel : float
        Least cart travel for a ramp to count as a test [m].
    max_sim_calls : int
        Simulator budget per test (stencil sets counted one by one).
    rel_step : float
        Forward-difference step relative to the parameter scale.
    n_sub : int
        Integration sub-steps per controller period in the fit.
    i_smooth_s : float
        Centred moving average of the current that drives the model [s].
    n_jobs : int
        Worker processes for the tests; 0 or negative: one per core. A log with fewer
        than two tests per worker is fitted in this process, and so is every log when
        this process is itself a worker (``fricq batch``).
    """

    DV: float = 0.002
    min_travel: float = 0.005
    max_sim_calls: int = 300
    rel_step: float = 0.01
    n_sub: int = 8
    i_smooth_s: float = 0.01
    n_jobs: int = 0
    name: str = field(default="ramp", init=False)

    def identify(self, rec: Recording, rig: Rig) -> IdentificationResult:
        """Estimate ``Fs±, Fc±, Fv±`` as means over the ramp tests of `rec`."""
        return self.fit(rec, rig).result

    def fit(self, rec: Recording, rig: Rig) -> RampFit:
        """Like :meth:`identify`, also returning every test's fit and trajectories."""
        return self.fit_many([rec], rig)

    def fit_many(self, recs: Sequence[Recording], rig: Rig) -> RampFit:
        """Fit every test of every recording (in parallel) and pool them.

        Raises
        ------
        MethodError
            If a recording holds no ramp test, or the rig has a rod and a log no angle.
        """
        jobs = []
        for rec in recs:
            if rig.mechanics.has_rod and rec.theta is None:
                msg = ("the rig has a rod (m > 0) but the log has no angle; use a rig with "
                       "m = 0 for a plain axis")
                raise MethodError(msg, source=rec.source)
            for seg in find_ramps(rec, x_tol=_x_tol(rig), min_travel=self.min_travel):
                jobs.append((*_crop(rec, seg), seg))
        opts = {"DV": self.DV, "max_sim_calls": self.max_sim_calls,
                "rel_step": self.rel_step, "n_sub": self.n_sub, "i_smooth_s": self.i_smooth_s}
        n_workers = _n_workers(self.n_jobs, len(jobs))
        args = [(sub, rig, moved, opts) for sub, moved, _ in jobs]
        fits = map_jobs(_fit_job, args, jobs=n_workers)
        # report the windows in the original recordings' time and indices
        tests = tuple(_replace_segment(f, seg) for f, (_, _, seg) in zip(fits, jobs,
                                                                          strict=True))
        source = recs[0].source if len(recs) == 1 else "pooled"
        result = pool_ramp_tests([f.summary() for f in tests], DV=self.DV, source=source)
        return RampFit(result=result, tests=tests)


def _replace_segment(fit: RampTestFit, seg: RampSegment) -> RampTestFit:
    return RampTestFit(segment=seg, Fs=fit.Fs, Fc=fit.Fc, Fv=fit.Fv, start=fit.start,
                       fit_rmse_m=fit.fit_rmse_m, fit_pct=fit.fit_pct,
                       n_sim_calls=fit.n_sim_calls, converged=fit.converged, t=fit.t,
                       i=fit.i, x=fit.x, x_sim=fit.x_sim)
