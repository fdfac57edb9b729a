"""Weak-form (integral) residuals of the cart and rod equations (DIAGNOSE.md 3.2).

Nothing here differentiates encoder counts twice. With fricq's sign convention
(:mod:`fricq.physics.cartpole`) the cart equation is a total second derivative::

    d2/dt2 [(M + m) x - m L sin(theta)] = beta i - F_fric - F_extra

so against a bump ``phi`` that vanishes with its derivative at the window ends::

    y_k = int phi beta i dt - int phi'' [(M + m) x - m L sin(theta)] dt = int phi F dt

The rod equation ``a thetadd = m L g sin(theta) + m L cos(theta) xdd - tau`` needs one
integration by parts of the coupling, ``int phi cos(theta) xdd = -int (phi' cos(theta) -
phi sin(theta) omega) v``, so it uses first derivatives from a short Savitzky-Golay smoother
only. Friction-type regressors use the same smoothed velocity.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numba import njit
from scipy.signal import savgol_filter

from fricq._typing import FloatArray
from fricq.errors import InputError
from fricq.io.recording import Recording, check_recording
from fricq.rig import Mechanics

__all__ = ["SG_FAST_S", "SG_S", "WeakData", "edge_angle", "pool_pieces", "rod_windows",
           "per_piece", "slice_samples", "weak_data", "within_pieces"]

#: Smoother length [s] of the Stribeck regressor's velocity. The 21 ms smoother of the
#: other regressors is longer than the time the cart spends below a few vs: the heavy
#: cart decelerates at ~3 m/s^2, through 0.01-0.04 m/s in ~10 ms, where a quadratic fit
#: over 21 ms misreads the speed, and exp(-(v/vs)^2) magnifies that (plant2 S1: delta_F
#: 1.47 instead of 2.0 N at the best vs with 21 ms, 1.86 N with 11 ms; the counting
#: noise of the shorter slope, ~6e-4 m/s at a 23 um count and 2 ms, stays far below vs).
SG_FAST_S = 0.011
#: Smoother length [s] of the other velocity regressors (and of the rod's rate).
SG_S = 0.021


@dataclass(frozen=True, slots=True, eq=False)
class WeakData:
    """Samples and weak-form windows of one recording.

    Attributes
    ----------
    t, i, x, theta : ndarray, shape (n,)
        Uniform time [s], current [A], position [m], unwrapped angle [rad].
    v, omega : ndarray, shape (n,)
        Savitzky-Golay velocities [m/s], [rad/s] (regressors only).
    dt : float
        Sample interval [s].
    starts : ndarray of int, shape (n_win,)
        First sample of each window.
    width : int
        Window length [samples].
    phi, dphi, ddphi : ndarray, shape (width,)
        Test function and its derivatives [1, 1/s, 1/s^2], scaled by ``dt``.
    slide : ndarray of bool, shape (n_win,)
        Clean-slide windows: ``|v| > v_min`` throughout, one direction.
    direction : ndarray, shape (n_win,)
        Sign of the velocity in each window.
    hold : float
        Weight of the previous sample in the current the weak form integrates: the
        logged command holds for one controller period, so it is centred half a
        controller period after its sample (0.5 when the log holds every command).
    v_fast : ndarray, shape (n,), optional
        Velocity [m/s] from a shorter smoother, for regressors nonlinear on a short speed
        scale (see :data:`SG_FAST_S`).
    pieces : ndarray of int, shape (k + 1,), optional
        Several records pooled end to end (:func:`pool_pieces`): the first sample of each
        piece, then the sample count. No window or segment spans two pieces. None: one
        record.
    piece_origin : tuple of (int, float), optional
        Per piece: the index of the record it comes from and that record's time [s] at
        the piece's first sample (what the report's time windows are given in).
    """

    t: FloatArray
    i: FloatArray
    x: FloatArray
    theta: FloatArray
    v: FloatArray
    omega: FloatArray
    dt: float
    starts: np.ndarray
    width: int
    phi: FloatArray
    dphi: FloatArray
    ddphi: FloatArray
    slide: np.ndarray
    direction: FloatArray
    hold: float = 0.5
    #: Savitzky-Golay velocity [m/s] over the shorter :data:`SG_FAST_S` (the Stribeck
    #: regressor; None: use `v`)
    v_fast: FloatArray | None = None
    pieces: np.ndarray | None = None
    piece_origin: tuple[tuple[int, float], ...] | None = None

    def project(self, signal: FloatArray, kernel: str = "phi") -> FloatArray:
        """``int phi_k signal dt`` for every window (`kernel`: phi, dphi or ddphi)."""
        w = {"phi": self.phi, "dphi": self.dphi, "ddphi": self.ddphi}[kernel]
        # only the windows' own sums: a full correlation computes `stride` times more
        # (10x for the 10 ms stride) and was a third of a diagnosis
        return _window_sums(np.ascontiguousarray(signal, dtype=np.float64),
                            np.ascontiguousarray(w, dtype=np.float64),
                            np.ascontiguousarray(self.starts, dtype=np.int64))

    def cart_target(self, mech: Mechanics, i: FloatArray | None = None) -> FloatArray:
        """``y_k = int phi beta i - int phi'' [(M+m) x - m L sin(theta)]`` [N s]."""
        cur = self.i if i is None else i
        # the drive holds each command for a controller period (zero-order hold): read as
        # point values the samples would lag the applied force by half a period
        cur = (1.0 - self.hold) * cur + self.hold * np.concatenate([cur[:1], cur[:-1]])
        inertia = (mech.M + mech.m) * self.x - mech.m * mech.L * np.sin(self.theta)
        return self.project(mech.beta * cur) - self.project(inertia, "ddphi")

    def rod_target(self, mech: Mechanics) -> FloatArray:
        """Weak rod residual torque with the nominal pivot viscous term [N m s]."""
        a = mech.J + mech.m * mech.L**2
        mL = mech.m * mech.L
        th, v, om = self.theta, self.v, self.omega
        coupling = (self.project(np.cos(th) * v, "dphi")
                    - self.project(np.sin(th) * om * v))
        return (a * self.project(th, "ddphi") - mL * mech.g * self.project(np.sin(th))
                + mL * coupling + mech.pivot_viscous * self.project(om))


@njit(cache=True, nogil=True)
def _window_sums(signal: FloatArray, w: FloatArray, starts: np.ndarray
                 ) -> FloatArray:  # pragma: no cover - compiled
    """``sum_j w[j] signal[s + j]`` for each start ``s``."""
    # windows innermost: independent sums, no dependency chain on one accumulator
    out = np.zeros(starts.size)
    for j in range(w.size):
        wj = w[j]
        for k in range(starts.size):
            out[k] += wj * signal[starts[k] + j]
    return out


def edge_angle(theta: FloatArray, x: FloatArray, ratio: float) -> FloatArray:
    """The rod angle [rad] through the angle encoder's edges, for the rod equation.

    Where the count changes (between samples ``k`` and ``k + 1``) the true angle is at
    the edge between the two levels: their midpoint up to a constant (half a count for
    a floor- or ceiling-type encoder), which the rod's constant column takes. Between two
    edges, a few ms apart, the rod's own motion is the one the cart drives,
    ``theta'' ~ (m L / a) x''`` (gravity and the pivot torque move it far less in that
    time), so the angle is the chord between the edges plus `ratio` = m L / a times the
    cart position's deviation from its chord between the same instants. Why: under
    closed loop the rod reverses just after each edge the controller sees (on plant2's
    light rig 94 % of the count changes are reversals), so the logged count sits on the
    side the rod came from, an angle error correlated with the direction of swing; in
    the rod equation its gravity and inertia terms are a torque ``c sgn(omega)``, i.e. a
    pivot friction, 0.36-0.47e-3 N m on the light rig's nulls (0 with the plant's true
    angle), and ``sgn(omega)`` from the counts agreed with the true swing 72 % of the
    time. Through the edges: rms angle error 0.42 -> 0.09 counts, direction agreement
    72 -> 90 %. A signal that is not quantised (every sample a change) comes back
    nearly unchanged.
    """
    d = np.diff(theta)
    ad = np.abs(d)
    if ad.size < 2 or not np.any(ad > 0):
        return np.asarray(theta, dtype=np.float64).copy()
    # the count: the smallest steps (tiny differences from resampling the log excluded)
    ad = ad[ad > 1e-6 * ad.max()]
    q0 = float(np.percentile(ad, 1))
    near = ad[(ad > 0.5 * q0) & (ad < 1.5 * q0)]
    q = float(np.median(near)) if near.size else q0
    k = np.flatnonzero(np.abs(d) > 0.5 * q)
    if k.size < 2:
        return np.asarray(theta, dtype=np.float64).copy()
    tk = k + 0.5  # the edge is passed between the two samples
    n = np.arange(theta.size, dtype=float)
    chord_th = np.interp(n, tk, 0.5 * (theta[k] + theta[k + 1]))
    chord_x = np.interp(n, tk, 0.5 * (x[k] + x[k + 1]))
    inside = (n > tk[0]) & (n < tk[-1])
    return np.asarray(chord_th + np.where(inside, ratio * (x - chord_x), 0.0),
                      dtype=np.float64)


def rod_windows(wd: WeakData, mech: Mechanics | None = None, *, window_s: float = 1.0,
                stride_s: float = 0.05) -> WeakData:
    """The same record with the long windows of the rod equation (all windows used).

    With a 1.5 mrad angle encoder the 100 ms weak rod residual is dominated by
    quantisation; over 1 s a pivot Coulomb torque of 1e-3 N m stands out (measured on the
    benchmark plant: the 100 ms fit gave nothing, 1 s windows recover it to ~10 %). With
    `mech` the angle and its rate are read through the encoder's edges
    (:func:`edge_angle`).
    """
    width = max(9, int(round(window_s / wd.dt)))
    starts = np.arange(0, wd.t.size - width, max(1, int(round(stride_s / wd.dt))))
    starts = starts[within_pieces(wd, starts, width)]  # pooled records: within one
    phi, dphi, ddphi = _bump(width, wd.dt)
    theta, omega = wd.theta, wd.omega
    if mech is not None and mech.has_rod and mech.m > 0:
        ratio = mech.m * mech.L / (mech.J + mech.m * mech.L**2)
        # pooled records: each piece through its own edges, no chord across a junction
        bounds = [0, wd.theta.size] if wd.pieces is None else list(wd.pieces)
        theta = np.concatenate([edge_angle(wd.theta[a:b], wd.x[a:b], ratio)
                                for a, b in zip(bounds[:-1], bounds[1:], strict=True)])
        n_sg = max(5, int(round(SG_S / wd.dt)) | 1)
        omega = savgol_filter(theta, n_sg, 2, deriv=1, delta=wd.dt)
    return replace(wd, starts=starts, width=width, phi=phi, dphi=dphi, ddphi=ddphi,
                   slide=np.ones(starts.size, dtype=bool),
                   direction=np.sign(wd.v[starts + width // 2]), theta=theta, omega=omega)


def _bump(width: int, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    # phi = (1 - s^2)^4 on s in [-1, 1]: phi, phi' and phi'' vanish at both ends
    s = np.linspace(-1.0, 1.0, width)
    half = 0.5 * (width - 1) * dt
    u = 1.0 - s * s
    phi = u**4
    dphi = -8.0 * s * u**3 / half
    ddphi = (-8.0 * u**3 + 48.0 * s * s * u**2) / half**2
    return phi * dt, dphi * dt, ddphi * dt


def weak_data(rec: Recording, *, window_s: float = 0.1, stride_s: float = 0.01,
              v_min: float = 0.01, sg_s: float = SG_S, hold: float = 0.5,
              dt: float | None = None) -> WeakData:
    """Windows and smoothed derivatives of `rec` for the weak form.

    Parameters
    ----------
    rec : Recording
        A closed-loop log with a rod angle, about uniformly sampled.
    window_s, stride_s : float
        Test-function width and stride [s].
    v_min : float
        Smallest speed of a clean-slide window [m/s].
    sg_s : float
        Savitzky-Golay smoother length [s] for the velocity regressors.
    hold : float
        See :attr:`WeakData.hold` (``0.5 control period / log period``).
    dt : float, optional
        Sample interval [s] of the uniform grid (default: the log's median interval);
        records pooled by :func:`pool_pieces` share one.

    Raises
    ------
    InputError
        If the log is too short, has no rod angle, or holds no clean-slide window.
    """
    check_recording(rec, min_samples=50)
    if rec.theta is None:
        msg = "diagnose needs a rod angle (a cart-pendulum log)"
        raise InputError(msg, source=rec.source)
    dt = rec.sample_time if dt is None else float(dt)
    t = rec.t[0] + np.arange(int(np.floor(rec.duration / dt)) + 1) * dt
    x = np.interp(t, rec.t, rec.x)
    theta = np.interp(t, rec.t, np.unwrap(rec.theta))
    i = np.interp(t, rec.t, rec.i)
    width = max(9, int(round(window_s / dt)))
    if t.size < 4 * width:
        msg = f"recording of {rec.duration:.3g} s is too short (need > {4 * window_s:.3g} s)"
        raise InputError(msg, source=rec.source)
    n_sg = max(5, int(round(sg_s / dt)) | 1)
    v = savgol_filter(x, n_sg, 2, deriv=1, delta=dt)
    v_fast = savgol_filter(x, max(5, int(round(SG_FAST_S / dt)) | 1), 2, deriv=1, delta=dt)
    omega = savgol_filter(theta, n_sg, 2, deriv=1, delta=dt)
    starts = np.arange(0, t.size - width, max(1, int(round(stride_s / dt))))
    vmin_w = np.array([np.min(np.abs(v[s:s + width])) for s in starts])
    sgn = np.array([np.sign(v[s + width // 2]) for s in starts])
    signs_ok = np.array([np.all(np.sign(v[s:s + width]) == d) for s, d in zip(starts, sgn,
                                                                              strict=True)])
    slide = (vmin_w > v_min) & signs_ok
    if np.count_nonzero(slide) < 40:
        msg = ("fewer than 40 clean-slide windows: the axis hardly slides in this log "
               "(diagnose needs a friction limit cycle or other motion)")
        raise InputError(msg, source=rec.source)
    phi, dphi, ddphi = _bump(width, dt)
    return WeakData(t=t, i=i, x=x, theta=theta, v=v, omega=omega, dt=dt, starts=starts,
                    width=width, phi=phi, dphi=dphi, ddphi=ddphi, slide=slide,
                    direction=sgn, hold=float(hold), v_fast=v_fast)


def within_pieces(wd: WeakData, starts: np.ndarray, length: int, lead: int = 0
                  ) -> np.ndarray:
    """Mask of the `starts` whose samples ``[s - lead, s + length)`` lie in one piece of
    a pooled record (all True for one record): no window, shooting segment or shifted
    current reads across the end of one run into the next."""
    starts = np.asarray(starts, dtype=int)
    if wd.pieces is None or starts.size == 0:
        return np.ones(starts.size, dtype=bool)
    k = np.searchsorted(wd.pieces, starts, side="right") - 1
    k = np.clip(k, 0, wd.pieces.size - 2)
    return (starts - lead >= wd.pieces[k]) & (starts + length <= wd.pieces[k + 1])


def per_piece(wd: WeakData, i: FloatArray, f: Callable[[FloatArray], FloatArray]
              ) -> FloatArray:
    """`f` of each pooled piece of the per-sample signal `i` on its own (of `i` for one
    record): a delayed or lagged current starts each run from its own first value, as a
    record does, instead of reading the end of the run before it."""
    if wd.pieces is None:
        return f(i)
    out = np.empty_like(i)
    for a, b in zip(wd.pieces[:-1], wd.pieces[1:], strict=True):
        out[a:b] = f(i[a:b])
    return out


def slice_samples(wd: WeakData, a: int, b: int) -> WeakData:
    """Samples ``[a, b)`` of one record's `wd` with the windows that lie inside them.

    The smoothed velocities and known forces are the whole record's (no new edge at the
    cut); the windows keep their stride grid.
    """
    keep = (wd.starts >= a) & (wd.starts + wd.width <= b)
    cut = {f.name: getattr(wd, f.name)[a:b] for f in fields(wd)
           if isinstance(getattr(wd, f.name), np.ndarray) and f.name not in
           ("starts", "slide", "direction", "phi", "dphi", "ddphi", "pieces")
           and getattr(wd, f.name).shape == wd.t.shape}
    return replace(wd, **cut, starts=wd.starts[keep] - a, slide=wd.slide[keep],
                   direction=wd.direction[keep], pieces=None, piece_origin=None)


def pool_pieces(pieces: Sequence[WeakData], origins: Sequence[tuple[int, float]]
                ) -> WeakData:
    """Several pieces of records of one rig as one :class:`WeakData`, end to end.

    The pieces must share the sample interval, window and hold (the caller builds them
    with :func:`weak_data`'s ``dt``); the pooled time runs on uniformly from 0. Each
    piece's windows stay its own, so no weak-form row spans two pieces; multiple-shooting
    segments are kept inside one piece by :func:`within_pieces`.
    """
    first = pieces[0]
    n = [p.t.size for p in pieces]
    offsets = np.concatenate([[0], np.cumsum(n)]).astype(int)
    skip = ("t", "starts", "phi", "dphi", "ddphi", "pieces")
    arrays: dict[str, Any] = {
        f.name: np.concatenate([getattr(p, f.name) for p in pieces]) for f in fields(first)
        if isinstance(getattr(first, f.name), np.ndarray) and f.name not in skip}
    starts = np.concatenate([p.starts + o for p, o in zip(pieces, offsets[:-1], strict=True)])
    return replace(first, **arrays, t=np.arange(offsets[-1]) * first.dt, starts=starts,
                   pieces=offsets, piece_origin=tuple((int(k), float(t0))
                                                      for k, t0 in origins))
