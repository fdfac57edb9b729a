"""Oscillation regularity from the autocorrelation's zero crossings (METHODS.md §3.2 step 2).

Thornhill, Huang & Zhang (2003), "Detection of multiple oscillations in control loops",
J. Process Control 13: the zero crossings of the autocorrelation function (ACF) of an
oscillating signal are half a period apart; the intervals between alternate crossings are
period estimates ``Tp``, and ``r = mean(Tp) / (3 std(Tp))`` measures how alike they are. The
oscillation is called regular when ``r > 1``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.fft

from fricq._typing import FloatArray
from fricq.errors import InputError, MethodError
from fricq.signal._checks import check_positive, finite_1d

__all__ = ["Regularity", "Segment", "most_regular_segment", "oscillation_regularity"]

MIN_CROSSINGS = 10
#: Most windows :func:`most_regular_segment` scores by default (an hour holds ~1000).
MAX_WINDOWS = 200
"""Default least number of ACF zero crossings for a regularity value (Thornhill used 10)."""

# Lags beyond half the record are averaged over fewer than half its samples: too noisy to
# place crossings, so the ACF is searched up to this fraction of the record only.
_MAX_LAG_FRACTION = 0.5
# Relative rounding error of the FFT autocorrelation per log2 of its length.
_ROUNDING = 8 * np.finfo(np.float64).eps


@dataclass(frozen=True, slots=True)
class Regularity:
    """Regularity of an oscillation (Thornhill, Huang & Zhang 2003).

    Attributes
    ----------
    r : float
        Regularity ``mean(Tp) / (3 std(Tp))`` [-]; ``inf`` when all ``Tp`` are equal, ``0.0``
        when there were too few crossings to judge (see `reason`).
    period_s : float or None
        Mean period ``mean(Tp)`` [s]; None with fewer than 3 crossings.
    period_std_s : float or None
        Sample standard deviation of ``Tp`` (``ddof=1``) [s]; None with fewer than 4
        crossings.
    n_crossings : int
        Number of ACF zero crossings found at lags up to half the record.
    crossings_s : tuple of float
        Lags of those crossings [s], interpolated between samples, increasing.
    reason : str
        Empty when `r` was computed; otherwise why ``r = 0``.
    """

    r: float
    period_s: float | None
    period_std_s: float | None
    n_crossings: int
    crossings_s: tuple[float, ...]
    reason: str = ""

    @property
    def is_regular(self) -> bool:
        """Whether the oscillation is regular, ``r > 1``."""
        return self.r > 1.0

    def to_dict(self) -> dict[str, Any]:
        """Return the fields (crossings as a list) and `is_regular` as plain Python values."""
        out = asdict(self)
        out["crossings_s"] = list(self.crossings_s)
        out["is_regular"] = self.is_regular
        return out


@dataclass(frozen=True, slots=True)
class Segment:
    """A window of a signal and its regularity.

    Attributes
    ----------
    start : int
        Index of the window's first sample.
    stop : int
        Index one past its last sample: the window is ``x[start:stop]``.
    t0 : float
        ``start / fs`` [s], time of the first sample from ``x[0]``.
    t1 : float
        ``stop / fs`` [s], so that ``t1 - t0`` is the window's duration.
    regularity : Regularity
        Regularity of ``x[start:stop]``.
    """

    start: int
    stop: int
    t0: float
    t1: float
    regularity: Regularity

    def to_dict(self) -> dict[str, Any]:
        """Return the fields as plain Python values, `regularity` as a nested dict."""
        return {
            "start": self.start,
            "stop": self.stop,
            "t0": self.t0,
            "t1": self.t1,
            "regularity": self.regularity.to_dict(),
        }


def _check_signal(x: npt.ArrayLike, fs: float) -> FloatArray:
    check_positive(fs, "sampling frequency fs [Hz]")
    return finite_1d(x, "signal", min_size=2)


def _check_min_crossings(min_crossings: int) -> None:
    if min_crossings < 4:
        msg = f"min_crossings must be at least 4 (two period estimates), got {min_crossings}"
        raise InputError(msg)


def _autocorrelation(x: FloatArray) -> FloatArray:
    """Biased ACF of mean-removed `x`, normalised to 1 at lag 0, lags 0 .. n-1."""
    n = x.size
    dev = x - np.mean(x)
    nfft = scipy.fft.next_fast_len(2 * n - 1, real=True)
    spectrum = scipy.fft.rfft(dev, nfft)
    acf = scipy.fft.irfft(spectrum.real**2 + spectrum.imag**2, nfft)[:n]
    acf = acf / acf[0]
    # FFT rounding leaves exact zeros of the ACF as +-1e-16-sized noise, which would cross
    # zero at random; snapping values at rounding level keeps such zeros exact.
    acf[np.abs(acf) <= _ROUNDING * np.log2(nfft)] = 0.0
    return np.asarray(acf, dtype=np.float64)


def _zero_crossings(y: FloatArray) -> FloatArray:
    """Positions [samples] where `y` changes sign, linearly interpolated.

    A sample exactly at zero counts as non-positive, so a crossing through it is found once,
    at that sample.
    """
    positive = y > 0
    k = np.nonzero(positive[:-1] != positive[1:])[0]
    return k + y[k] / (y[k] - y[k + 1])


def oscillation_regularity(
    x: npt.ArrayLike, *, fs: float, min_crossings: int = MIN_CROSSINGS
) -> Regularity:
    """Measure how regular the oscillation in `x` is.

    Parameters
    ----------
    x : array_like of float, shape (n,)
        Uniformly sampled signal, any unit, preferably low-passed
        (:func:`fricq.signal.fir_lowpass`).
    fs : float
        Sampling frequency [Hz].
    min_crossings : int
        Least number of ACF zero crossings for which `r` is computed (at least 4); with
        fewer the result has ``r = 0.0`` and a `reason`.

    Returns
    -------
    Regularity
        ``r``, the mean period and its spread, the crossings.

    Raises
    ------
    InputError
        If `x` is not a finite 1-D array of at least 2 samples, `fs` is not positive or
        `min_crossings` is below 4.
    MethodError
        If `x` is constant: there is nothing to oscillate.

    Notes
    -----
    Steps: remove the mean; biased ACF ``c[k] = sum_i x[i] x[i+k] / n`` by FFT, normalised
    to ``c[0] = 1``; zero crossings of ``c`` at lags up to ``n / 2``, linearly interpolated;
    ``Tp[j] = z[j+2] - z[j]`` (alternate crossings, one period apart); ``r = mean(Tp) /
    (3 std(Tp))`` with the sample standard deviation (``ddof=1``). A noise-free sine gives
    ``r`` in the hundreds or more; white noise gives ``r`` well below 1.

    Too few crossings is an answer, not an error: a signal with too few oscillations in the
    record simply is not a regular oscillation, and a sliding search
    (:func:`most_regular_segment`) must be able to score such a window as ``r = 0``.
    """
    data = _check_signal(x, fs)
    _check_min_crossings(min_crossings)
    if np.ptp(data) == 0:
        msg = "signal is constant: no oscillation to measure"
        raise MethodError(msg)
    acf = _autocorrelation(data)
    max_lag = int(_MAX_LAG_FRACTION * data.size)
    crossings = _zero_crossings(acf[: max_lag + 1])  # [samples]
    n_cross = int(crossings.size)
    periods = crossings[2:] - crossings[:-2]
    period = float(np.mean(periods)) / fs if periods.size else None
    spread = float(np.std(periods, ddof=1)) / fs if periods.size >= 2 else None
    reason = ""
    if n_cross < min_crossings or period is None or spread is None:
        r = 0.0
        reason = (
            f"only {n_cross} zero crossings of the autocorrelation at lags up to "
            f"{max_lag / fs:g} s (need {min_crossings}): too few oscillations in the record"
        )
    else:
        r = period / (3.0 * spread) if spread > 0 else float("inf")
    return Regularity(
        r=r,
        period_s=period,
        period_std_s=spread,
        n_crossings=n_cross,
        crossings_s=tuple(float(c) / fs for c in crossings),
        reason=reason,
    )


def most_regular_segment(
    x: npt.ArrayLike,
    *,
    fs: float,
    window_s: float | None = None,
    step_s: float | None = None,
    min_crossings: int = MIN_CROSSINGS,
) -> Segment:
    """Find the window of `x` whose oscillation is the most regular.

    Parameters
    ----------
    x : array_like of float, shape (n,)
        Uniformly sampled signal, any unit, preferably low-passed.
    fs : float
        Sampling frequency [Hz].
    window_s : float or None
        Window duration [s]. None: ``min_crossings + 2`` periods of the whole record's
        oscillation (the median of its ``Tp``), so that the ACF up to half a window holds
        about ``min_crossings + 2`` crossings; or the whole record if that is shorter.
    step_s : float or None
        Shift between windows [s]. None: a tenth of the window, or coarser on long records
        so that at most ``MAX_WINDOWS`` (200) windows are scored.
    min_crossings : int
        Passed to :func:`oscillation_regularity` for each window.

    Returns
    -------
    Segment
        The window with the highest ``r``; ties go to the earliest. Its regularity may still
        be ``r <= 1``: check ``segment.regularity.is_regular``.

    Raises
    ------
    InputError
        If `x` or `fs` are unusable (as in :func:`oscillation_regularity`), or `window_s` or
        `step_s` is not positive or the window is longer than the record.
    MethodError
        If `x` is constant, or `window_s` is None and the whole record has too few ACF
        crossings to estimate a period from which to size the window.

    Notes
    -----
    Windows start at ``0, step, 2 step, ...``, plus one ending at the last sample, so the
    whole record is covered. All windows have the same length.
    """
    data = _check_signal(x, fs)
    _check_min_crossings(min_crossings)
    n = data.size
    width = _window_samples(data, fs, window_s, min_crossings)
    if step_s is None:
        step = max(1, width // 10, -(-(n - width) // MAX_WINDOWS))
    else:
        step = _positive_samples("step_s", step_s, fs)
    starts = list(range(0, n - width + 1, step))
    if starts[-1] != n - width:
        starts.append(n - width)
    scores = [
        oscillation_regularity(data[s : s + width], fs=fs, min_crossings=min_crossings)
        for s in starts
    ]
    best = int(np.argmax([score.r for score in scores]))
    start = starts[best]
    return Segment(start, start + width, start / fs, (start + width) / fs, scores[best])


def _positive_samples(name: str, seconds: float, fs: float) -> int:
    check_positive(seconds, f"{name} [s]")
    return max(1, round(seconds * fs))


def _window_samples(data: FloatArray, fs: float, window_s: float | None, min_cross: int) -> int:
    n = data.size
    if window_s is not None:
        width = _positive_samples("window_s", window_s, fs)
        if width > n:
            msg = f"window_s = {window_s} s is longer than the record ({n / fs:g} s)"
            raise InputError(msg)
        return width
    crossings = np.array(oscillation_regularity(data, fs=fs, min_crossings=4).crossings_s)
    if crossings.size < 3:
        msg = (
            f"cannot size the window: the record's autocorrelation has only "
            f"{crossings.size} zero crossings; pass window_s"
        )
        raise MethodError(msg)
    # The median, not the mean: where part of the record is noise, the ACF's late lags
    # cross zero at random, and those short intervals must not shrink the window.
    period = float(np.median(crossings[2:] - crossings[:-2]))
    return min(n, max(2, round((min_cross + 2) * period * fs)))
