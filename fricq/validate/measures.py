"""What a control engineer reads off a position record, on plain arrays.

Point-by-point measures (:func:`fit_percent`) compare two records sample by sample; the
others describe one record on its own (amplitude, period, stick phases) and are compared
afterwards, so they do not care where in its cycle each record is. A friction limit cycle
is chaotic enough that two runs from the same state drift apart in phase within a few
cycles: over a long log even a perfect model scores a poor point-by-point fit, while the
phase-insensitive measures agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from fricq._typing import FloatArray
from fricq.errors import InputError, MethodError
from fricq.signal import oscillation_regularity

__all__ = [
    "StickPhases",
    "amplitude",
    "fit_percent",
    "oscillation_period",
    "rmse",
    "stick_phases",
    "uniform",
]

#: Rate at which the period is measured [Hz] (the seed's analysis rate).
PERIOD_FS = 100.0


def fit_percent(y: FloatArray, y_hat: FloatArray) -> float:
    """Fit ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` [%] (MATLAB ``compare``).

    100 is a perfect match, 0 is no better than the mean of `y`, negative is worse.

    Parameters
    ----------
    y : ndarray of float, shape (n,)
        Measured signal, any unit.
    y_hat : ndarray of float, shape (n,)
        Model output, same unit and time stamps.

    Raises
    ------
    InputError
        If the shapes differ or `y` is constant (the fit is undefined).
    """
    y = np.asarray(y, dtype=float)
    y_hat = np.asarray(y_hat, dtype=float)
    if y.shape != y_hat.shape:
        msg = f"fit needs equal shapes, got {y.shape} and {y_hat.shape}"
        raise InputError(msg)
    spread = float(np.linalg.norm(y - y.mean()))
    if spread == 0.0:
        msg = "fit is undefined for a constant signal"
        raise InputError(msg)
    return 100.0 * (1.0 - float(np.linalg.norm(y - y_hat)) / spread)


def rmse(y: FloatArray, y_hat: FloatArray) -> float:
    """Root mean square of ``y_hat - y`` [unit of y].

    Raises
    ------
    InputError
        If the shapes differ or there are no samples.
    """
    y = np.asarray(y, dtype=float)
    y_hat = np.asarray(y_hat, dtype=float)
    if y.shape != y_hat.shape or y.size == 0:
        msg = f"RMSE needs equal, non-empty shapes, got {y.shape} and {y_hat.shape}"
        raise InputError(msg)
    return float(np.sqrt(np.mean((y_hat - y) ** 2)))


def uniform(t: FloatArray, y: FloatArray, *, fs: float) -> FloatArray:
    """`y` read linearly on the grid ``t[0] + k / fs`` (no anti-alias: slow signals)."""
    grid = t[0] + np.arange(int(np.floor((t[-1] - t[0]) * fs)) + 1) / fs
    return np.asarray(np.interp(grid, t, y), dtype=np.float64)


def amplitude(x: FloatArray) -> float:
    """Half the spread between the 1st and 99th percentile of `x` [unit of x].

    The percentiles ignore single spikes; on a limit cycle that sticks at its extremes
    they are the stick positions.
    """
    lo, hi = np.percentile(np.asarray(x, dtype=float), [1.0, 99.0])
    return 0.5 * float(hi - lo)


def oscillation_period(t: FloatArray, x: FloatArray) -> float | None:
    """Mean oscillation period of `x` [s] from its autocorrelation's zero crossings.

    Thornhill, Huang & Zhang 2003 (:func:`fricq.signal.oscillation_regularity`) on `x`
    read at 100 Hz. None when the record holds fewer than two periods (four crossings) or
    `x` is constant.
    """
    xu = uniform(t, x, fs=PERIOD_FS)
    if xu.size < 8:
        return None
    try:
        reg = oscillation_regularity(xu, fs=PERIOD_FS, min_crossings=4)
    except MethodError:
        return None
    return reg.period_s if reg.n_crossings >= 4 else None


@dataclass(frozen=True, slots=True)
class StickPhases:
    """Where and how long a position record stands still.

    Attributes
    ----------
    starts, stops : tuple of float
        Start and end of each stick phase [s].
    positions : tuple of float
        Mean position of each phase [m].
    fraction : float
        Share of the record's time spent stuck [-].
    low, high : float or None
        Duration-weighted mean position of the phases in the lowest / highest third of
        the record's range (1st to 99th percentile) [m]: a limit cycle's two stuck sides,
        without the rest at the initial state in the middle; None when there is none.
    """

    starts: tuple[float, ...]
    stops: tuple[float, ...]
    positions: tuple[float, ...]
    fraction: float
    low: float | None
    high: float | None


def stick_phases(t: FloatArray, x: FloatArray, *, x_tol: float, min_stick_s: float = 0.05
                 ) -> StickPhases:
    """Find the phases where `x` stays within `x_tol` for at least `min_stick_s`.

    Parameters
    ----------
    t : ndarray of float, shape (n,)
        Time [s], increasing, about uniform.
    x : ndarray of float, shape (n,)
        Position [m].
    x_tol : float
        Largest movement that still counts as standing still [m] (a few encoder counts,
        so a count that flickers does not end a phase).
    min_stick_s : float
        Shortest stick phase [s]; a velocity reversal stops the cart only for an instant.

    Returns
    -------
    StickPhases
    """
    dt = float(np.median(np.diff(t)))
    n_win = max(2, int(round(min_stick_s / dt)))
    if x.size < n_win:
        return StickPhases((), (), (), 0.0, None, None)
    # sample k opens a still window when x[k : k + n_win] spans at most x_tol
    origin = -(n_win // 2)
    span = (maximum_filter1d(x, n_win, origin=origin) -
            minimum_filter1d(x, n_win, origin=origin))
    opens = span <= x_tol
    opens[x.size - n_win + 1:] = False
    # a still sample lies in some open window: dilate the window starts forwards
    still = np.convolve(opens.astype(float), np.ones(n_win), mode="full")[: x.size] > 0
    edges = np.diff(np.concatenate([[0], still.astype(np.int8), [0]]))
    a, b = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    positions = np.array([np.mean(x[i:j]) for i, j in zip(a, b, strict=True)])
    lengths = (b - a).astype(float)
    lo, hi = np.percentile(x, [1.0, 99.0])
    third = (hi - lo) / 3.0
    return StickPhases(
        starts=tuple(float(t[i]) for i in a), stops=tuple(float(t[j - 1]) for j in b),
        positions=tuple(positions.tolist()), fraction=float(np.count_nonzero(still)) / x.size,
        low=_weighted_mean(positions, lengths, positions < lo + third),
        high=_weighted_mean(positions, lengths, positions > hi - third),
    )


def _weighted_mean(values: FloatArray, weights: FloatArray, sel: FloatArray) -> float | None:
    if not np.any(sel):
        return None
    return float(np.average(values[sel], weights=weights[sel]))
