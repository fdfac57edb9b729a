"""Resampling irregular logs onto a uniform grid, and derivatives of uniform data.

The rig's controller runs at 2 kHz with jittery time stamps; the analysis works at 100 Hz
(METHODS.md §1). :func:`resample_uniform` puts every channel on one uniform grid, with an
anti-alias average when it decimates; :func:`derivative` differentiates the result.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping

import numpy as np
import numpy.typing as npt

from fricq._typing import FloatArray, IntArray
from fricq.errors import InputError
from fricq.signal._checks import check_positive, finite, finite_1d

__all__ = ["derivative", "resample_derivatives", "resample_uniform"]

# Decimation factor from which the box average is applied in automatic mode.
_AUTO_BOX_FACTOR = 2.0


def resample_uniform(
    t: npt.ArrayLike,
    signals: Mapping[str, npt.ArrayLike],
    *,
    fs: float,
    hold: Collection[str] = ("i",),
    antialias: bool | None = None,
) -> tuple[FloatArray, dict[str, FloatArray]]:
    """Put irregularly sampled signals onto a uniform time grid.

    Parameters
    ----------
    t : array_like of float, shape (n,)
        Sample times [s], strictly increasing.
    signals : mapping of str to array_like of float, shape (n,)
        Channels sampled at `t`, any unit.
    fs : float
        Output sampling frequency [Hz].
    hold : collection of str
        Names in `signals` that are commands (piecewise constant between samples, e.g. the
        current ``i``): read by zero-order hold. The others are measurements, read by linear
        interpolation. Names not in `signals` are ignored.
    antialias : bool or None
        Average each channel over the output sample interval before reading it (see Notes).
        ``None`` (default) does so when the median input interval is at most half the output
        interval, that is when decimating by a factor of two or more.

    Returns
    -------
    t_new : ndarray of float, shape (m,)
        Uniform grid ``t[0] + k / fs`` [s] for every ``k`` with ``t_new[k] <= t[-1]``.
    resampled : dict of str to ndarray of float, shape (m,)
        Each channel of `signals` on `t_new`, same unit, same keys.

    Raises
    ------
    InputError
        If `t` is not a strictly increasing finite 1-D array of at least two samples, a
        channel's length differs from `t`'s or it holds NaN or infinity, or `fs` is not
        positive.

    Notes
    -----
    The anti-alias filter is a centred box: output sample ``k`` is the mean, over
    ``[t_new[k] - h, t_new[k] + h]`` with ``h = 1 / (2 fs)``, of the channel's
    continuous-time reading (the linear interpolant or the zero-order hold), integrated
    exactly from the samples. Near the ends ``h`` shrinks to stay inside ``[t[0], t[-1]]``
    so the box stays centred: the first sample is then the plain reading at ``t[0]``.

    Why a box rather than ``scipy.signal.decimate``: it needs no integer ratio or regular
    input stamps (the rig's 2 kHz stamps jitter), has no phase lag, keeps straight lines
    exact, and its nulls at every multiple of `fs` cancel any chatter whose period divides
    the output interval (a 2 kHz sign toggle averages to exactly zero). Its weakness is a
    gentle roll-off (gain 0.64 at ``fs / 2``): content just below the output Nyquist
    frequency is only partly removed. What aliases into a band ``[0, f_b]`` comes from near
    ``j fs``, where the box gain is at most about ``f_b / (j fs)``: for the seed's 100 Hz and
    the few hertz the later FIR keeps, that is below 0.03 (-30 dB).
    """
    times = _check_time(t)
    check_positive(fs, "output sampling frequency fs [Hz]")
    t_new, t_read = _output_grid(times, fs)
    if antialias is None:
        # The relative slack keeps an exact factor of two (stamps k / 200, fs 100) in.
        spacing = float(np.median(np.diff(times))) * fs * _AUTO_BOX_FACTOR
        antialias = spacing <= 1.0 + 1e-9
    half = _box_half_widths(times, t_read, 0.5 / fs) if antialias else None
    resampled: dict[str, FloatArray] = {}
    ratio = _even_ratio(times, fs) if half is not None else None
    # the box edges and the samples they fall after are the same for every channel
    segments: dict[bool, tuple[IntArray, IntArray]] = {}
    for name, raw in signals.items():
        values = _check_channel(name, raw, times.size)
        zoh = name in hold
        if half is None:
            resampled[name] = _read(times, values, t_read, zoh=zoh)
        elif ratio is not None and not zoh:
            resampled[name] = _box_mean_even(times, values, t_read, half, ratio)
        else:
            if zoh not in segments:
                last = times.size - 1 if zoh else times.size - 2
                segments[zoh] = (_segment(times, t_read - half, last=last),
                                 _segment(times, t_read + half, last=last))
            resampled[name] = _box_mean(times, values, t_read, half, zoh=zoh,
                                        segments=segments[zoh])
    return t_new, resampled


def _check_time(t: npt.ArrayLike) -> FloatArray:
    times = finite_1d(t, "time stamps t", min_size=2)
    steps = np.diff(times)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        msg = f"time stamps t must be strictly increasing; t[{k}] = {times[k]} does not"
        raise InputError(msg)
    return times


def _check_channel(name: str, raw: npt.ArrayLike, n: int) -> FloatArray:
    values = np.asarray(raw, dtype=np.float64)
    if values.shape != (n,):
        msg = f"channel {name!r} has shape {values.shape}, time stamps have ({n},)"
        raise InputError(msg)
    return finite(values, f"channel {name!r}")


def _segment(t: FloatArray, tau: FloatArray, *, last: int) -> IntArray:
    """Index ``j`` of the sample at or before each `tau`, clipped to ``[0, last]``."""
    j = np.searchsorted(t, tau, side="right") - 1
    return np.clip(j, 0, last).astype(np.int64)


def _read(t: FloatArray, v: FloatArray, tau: FloatArray, *, zoh: bool) -> FloatArray:
    """Read the continuous-time channel at `tau` inside ``[t[0], t[-1]]``."""
    if zoh:
        return v[_segment(t, tau, last=t.size - 1)]
    return np.interp(tau, t, v)


def _box_half_widths(t: FloatArray, t_read: FloatArray, half: float) -> FloatArray:
    """Centred box half-widths [s], shrunk near the ends to stay inside the record."""
    return np.asarray(np.minimum(half, np.minimum(t_read - t[0], t[-1] - t_read)))


def _primitive(t: FloatArray, v: FloatArray, tau: FloatArray, *, zoh: bool,
               j: IntArray | None = None) -> FloatArray:
    """Exact integral from ``t[0]`` to each `tau` of the channel's continuous reading;
    `j` is ``_segment(t, tau)`` when the caller has it already."""
    dt = np.diff(t)
    if zoh:
        knots = np.concatenate([[0.0], np.cumsum(v[:-1] * dt)])
        j = _segment(t, tau, last=t.size - 1) if j is None else j
        return knots[j] + (tau - t[j]) * v[j]
    knots = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    j = _segment(t, tau, last=t.size - 2) if j is None else j
    slope = (v[j + 1] - v[j]) / dt[j]
    step = tau - t[j]
    return knots[j] + step * v[j] + 0.5 * step**2 * slope


def _box_mean(
    t: FloatArray, v: FloatArray, t_read: FloatArray, half: FloatArray, *, zoh: bool,
    segments: tuple[IntArray, IntArray] | None = None,
) -> FloatArray:
    """Mean of the channel over the centred boxes; a plain reading where the box is empty."""
    # Integrating deviations from the mean keeps the cumulative sums small, so a constant
    # offset costs no precision in the difference of two primitives.
    offset = float(np.mean(v))
    dev = v - offset
    j_lo, j_hi = segments if segments is not None else (None, None)
    lo = _primitive(t, dev, t_read - half, zoh=zoh, j=j_lo)
    hi = _primitive(t, dev, t_read + half, zoh=zoh, j=j_hi)
    width = 2.0 * half
    empty = width <= 0
    mean = (hi - lo) / np.where(empty, 1.0, width)
    mean[empty] = _read(t, dev, t_read[empty], zoh=zoh)
    return mean + offset


def _even_ratio(t: FloatArray, fs: float) -> int | None:
    """The decimation factor when `t` is uniform and ``1/fs`` is an even number of its
    intervals (the boxes then start and end on samples), else None."""
    step = (t[-1] - t[0]) / (t.size - 1)
    if np.ptp(np.diff(t)) > 1e-6 * step:
        return None
    r = 1.0 / (fs * step)
    k = int(round(r))
    return k if k >= 2 and k % 2 == 0 and abs(r - k) < 1e-9 * k else None


def _box_mean_even(t: FloatArray, v: FloatArray, t_read: FloatArray, half: FloatArray,
                   ratio: int) -> FloatArray:
    """:func:`_box_mean` of a linear reading on uniform samples with boxes of `ratio`
    (even) intervals: trapezoid sums, no search. The boxes shrunk at the ends are left to
    :func:`_box_mean`."""
    out = np.empty(t_read.size)
    r2 = ratio // 2
    centre = np.rint((t_read - t[0]) / (t[1] - t[0])).astype(np.int64)
    full = (centre - r2 >= 0) & (centre + r2 <= v.size - 1) & (half > 0)
    a, b = centre[full] - r2, centre[full] + r2
    if a.size and np.array_equal(a, a[0] + ratio * np.arange(a.size)):
        # the boxes tile the record `ratio` samples apart: block sums of a reshape (one
        # pass; local sums need no offset for precision), the trapezoid's ends added back
        blocks = v[a[0]: a[0] + ratio * a.size].reshape(a.size, ratio).sum(axis=1)
        out[full] = (blocks + 0.5 * (v[b] - v[a])) / ratio
    elif a.size:
        # summing deviations from the mean keeps the cumulative sum small
        offset = float(np.mean(v))
        csum = np.concatenate([[0.0], np.cumsum(v - offset)])
        out[full] = offset + (csum[b + 1] - csum[a] - 0.5 * (v[a] + v[b]) + offset) / ratio
    # the few shrunk boxes at the ends: the exact integral over just their samples (on the
    # whole record each would cost a cumulative sum of every sample)
    for j in np.flatnonzero(~full):
        lo, hi = _box_window(t, t_read[j], half[j])
        out[j] = _box_mean(t[lo:hi], v[lo:hi], t_read[j:j + 1], half[j:j + 1], zoh=False)[0]
    return out


def _output_grid(times: FloatArray, fs: float) -> tuple[FloatArray, FloatArray]:
    """The uniform output grid ``t[0] + k / fs`` and where it is read (clipped to the
    record)."""
    n_new = int(np.floor(round((times[-1] - times[0]) * fs, 9))) + 1
    t_new = times[0] + np.arange(n_new, dtype=np.float64) / fs
    return t_new, np.minimum(t_new, times[-1])


def _box_window(t: FloatArray, t_read: float, half: float) -> tuple[int, int]:
    """Samples ``[lo, hi)`` that hold the box around `t_read`, with a margin of two."""
    lo = max(int(np.searchsorted(t, t_read - half, side="right")) - 2, 0)
    hi = min(int(np.searchsorted(t, t_read + half, side="left")) + 2, t.size)
    return lo, max(hi, lo + 2)


def resample_derivatives(t: npt.ArrayLike, signals: Mapping[str, tuple[npt.ArrayLike, int]],
                         *, fs: float) -> dict[str, FloatArray] | None:
    """Box means of derivatives on the grid of :func:`resample_uniform`, without forming
    the derivatives at the input rate.

    Parameters
    ----------
    t : array_like of float, shape (n,)
        Sample times [s], uniform.
    signals : mapping of str to (array_like of float, int)
        Per output name, the signal (shape (n,), unit U) and which derivative of it:
        1 or 2 (:func:`derivative` applied once or twice at the input rate).
    fs : float
        Output sampling frequency [Hz].

    Returns
    -------
    dict of str to ndarray of float, shape (m,), or None
        Per name, ``resample_uniform(t, {name: derivative^order(x)}, fs=fs, hold=())``
        [U/s^order] to rounding; None when `t` is not uniform with an even decimation
        ratio (compute the derivatives and resample them then).

    Notes
    -----
    A box mean of central differences telescopes: over the trapezoid box ``[a, b]`` of
    ``R`` intervals the mean of ``g = (x[k+1] - x[k-1]) fs / 2`` is
    ``(S[b] - S[a]) fs / (2 R)`` with ``S[k] = x[k+1] / 2 + x[k] + x[k-1] / 2``, and the
    second derivative the same with ``g`` for ``x``. Only six samples per output point are
    read, instead of several passes over an hour-long log; the few boxes at the ends, where
    :func:`derivative` is one-sided, are computed on short windows of it.
    """
    times = _check_time(t)
    check_positive(fs, "output sampling frequency fs [Hz]")
    ratio = _even_ratio(times, fs)
    if ratio is None or times.size < 8:
        return None
    n = times.size
    _t_new, t_read = _output_grid(times, fs)
    n_new = t_read.size
    half = _box_half_widths(times, t_read, 0.5 / fs)
    fs_in = 1.0 / (times[1] - times[0])
    r2 = ratio // 2
    centre = np.rint((t_read - times[0]) * fs_in).astype(np.int64)
    a, b = centre - r2, centre + r2
    out: dict[str, FloatArray] = {}
    checked: dict[int, FloatArray] = {}
    for name, (raw, order) in signals.items():
        if order not in (1, 2):
            msg = f"derivative order of {name!r} must be 1 or 2, got {order}"
            raise InputError(msg)
        if id(raw) not in checked:
            checked[id(raw)] = _check_channel(name, raw, n)
        x = checked[id(raw)]
        inner = (a >= order) & (b <= n - 1 - order) & (half > 0)
        ka, kb = a[inner], b[inner]
        if order == 1:
            s_a = 0.5 * x[ka + 1] + x[ka] + 0.5 * x[ka - 1]
            s_b = 0.5 * x[kb + 1] + x[kb] + 0.5 * x[kb - 1]
        else:
            s_a = 0.5 * fs_in * (0.5 * x[ka + 2] + x[ka + 1] - x[ka - 1] - 0.5 * x[ka - 2])
            s_b = 0.5 * fs_in * (0.5 * x[kb + 2] + x[kb + 1] - x[kb - 1] - 0.5 * x[kb - 2])
        res = np.empty(n_new)
        res[inner] = (s_b - s_a) * fs_in / (2.0 * ratio)
        for j in np.flatnonzero(~inner):
            lo, hi = _box_window(times, t_read[j], half[j])
            d = _derivative_window(x, lo, hi, fs_in, order)
            res[j] = _box_mean(times[lo:hi], d, t_read[j:j + 1], half[j:j + 1], zoh=False)[0]
        out[name] = res
    return out


def _derivative_window(x: FloatArray, lo: int, hi: int, fs: float, order: int) -> FloatArray:
    """``derivative`` applied `order` times to all of `x`, read on ``[lo, hi)``, computed
    from a window of `x` two samples wider per order (one-sided only at the true ends)."""
    if order == 0:
        return x[lo:hi]
    p0, p1 = max(lo - 2, 0), min(hi + 2, x.size)
    prev = _derivative_window(x, p0, p1, fs, order - 1)
    return derivative(prev, fs=fs)[lo - p0: hi - p0]


def derivative(x: npt.ArrayLike, *, fs: float, axis: int = -1) -> FloatArray:
    """Differentiate uniformly sampled data by central differences.

    Parameters
    ----------
    x : array_like of float, shape (..., n, ...)
        Uniformly sampled signal(s), unit U; time runs along `axis`.
    fs : float
        Sampling frequency [Hz].
    axis : int
        Axis of `x` along which time runs.

    Returns
    -------
    ndarray of float, same shape as `x`
        Time derivative [U/s].

    Raises
    ------
    InputError
        If `x` has fewer than 3 samples along `axis` or holds NaN or infinity, or `fs` is
        not positive.

    Notes
    -----
    ``np.gradient`` with ``edge_order=2``: ``(x[k+1] - x[k-1]) fs / 2`` inside, second-order
    one-sided differences at the two ends, so a quadratic is differentiated exactly
    everywhere. The central difference has no phase lag but amplifies noise by up to
    ``fs``; low-pass the signal first (:func:`fricq.signal.fir_lowpass`).
    """
    check_positive(fs, "sampling frequency fs [Hz]")
    data = finite(x, "derivative input")
    if data.ndim == 0 or data.shape[axis] < 3:
        msg = f"derivative needs at least 3 samples along axis {axis}, got shape {data.shape}"
        raise InputError(msg)
    if data.ndim == 1:
        # the same formulas as np.gradient(edge_order=2), written out: 3x faster on the
        # hour-long logs identify differentiates three times
        out = np.empty_like(data, dtype=np.float64)
        half_fs = 0.5 * fs
        np.subtract(data[2:], data[:-2], out=out[1:-1])
        out[1:-1] *= half_fs
        out[0] = (-3.0 * data[0] + 4.0 * data[1] - data[2]) * half_fs
        out[-1] = (3.0 * data[-1] - 4.0 * data[-2] + data[-3]) * half_fs
        return out
    return np.asarray(np.gradient(data, 1.0 / fs, axis=axis, edge_order=2), dtype=np.float64)
