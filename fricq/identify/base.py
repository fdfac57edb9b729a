"""What every identification method shares: the result type and data preparation.

Preparation (issue 4, pipeline step 1): resample the recording to a uniform grid (default
100 Hz like the seed), low-pass with a linear-phase FIR applied without phase lag, and
differentiate. The regression and the ellipse use different filters, so each method calls
:func:`prepare` with its own settings.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import InputError
from fricq.io.recording import Recording, check_recording
from fricq.signal import derivative, fir_lowpass, resample_derivatives, resample_uniform

__all__ = ["BootInterval", "IdentificationResult", "Prepared", "Status", "boot_interval",
           "prepare", "unwrap_angle"]

Status = Literal["ok", "inconclusive", "skipped", "failed"]


@dataclass(frozen=True, slots=True)
class IdentificationResult:
    """The outcome of one method on one recording.

    Attributes
    ----------
    method : str
        Registry name (``ellipse``, ``karnopp_ls``, ...).
    status : {"ok", "inconclusive", "skipped", "failed"}
        ``ok``: `params` hold estimates; otherwise `reason` says why not.
    reason : str
        One line; empty when ``ok``.
    params : dict of str to float
        Estimates in SI (N, N s/m, m/s, kg).
    intervals : dict of str to (float, float)
        95 % confidence intervals of `params`, same units.
    std_errors : dict of str to float
        Standard errors of `params`, same units.
    diagnostics : dict
        Method-specific numbers (regularity, expansion, threshold, conditioning ...), JSON-ready.
    warnings : tuple of str
        Messages about identifiability or data quality.
    """

    method: str
    status: Status
    reason: str = ""
    params: dict[str, float] = field(default_factory=dict)
    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)
    std_errors: dict[str, float] = field(default_factory=dict)
    diagnostics: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form: ``status``, ``reason``, the parameters flat, ``ci``, ``se``."""
        out: dict[str, Any] = {"status": self.status, "reason": self.reason}
        out.update(self.params)
        if self.intervals:
            out["ci"] = {k: list(v) for k, v in self.intervals.items()}
        if self.std_errors:
            out["se"] = dict(self.std_errors)
        out.update(self.diagnostics)
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return out


@dataclass(frozen=True, slots=True)
class BootInterval:
    """A bootstrap's 95 % interval read so that it always contains its estimate.

    Attributes
    ----------
    lo, hi : float
        Interval bounds, unit of the estimate; ``lo <= estimate <= hi``.
    se : float
        Standard deviation of the replicates.
    bias : float
        Median replicate minus the estimate.
    one_sided : bool
        The estimate lies outside the replicates' 2.5-97.5 % range: the resampling
        measures a bias of the estimator (a statistic set by extreme points, a fit whose
        replicates see fewer distinct cycles), not only its spread.
    """

    lo: float
    hi: float
    se: float
    bias: float
    one_sided: bool


def _expanded_tail(n_units: int | None) -> float:
    """Lower tail probability of the expanded percentile interval (Hesterberg 2015, "What
    teachers should know about the bootstrap", section 4.2): a bootstrap over `n_units`
    resampled blocks is too narrow by ``sqrt((n - 1) / n)`` and by the normal quantile
    standing in for Student's; the tails are moved out to ``Phi(-sqrt(n / (n - 1))
    t_{0.975, n-1})``. None or fewer than 3 units: the plain 2.5 %."""
    if n_units is None or n_units < 3:
        return 0.025
    from scipy import stats

    t = float(stats.t.ppf(0.975, n_units - 1))
    return float(stats.norm.cdf(-np.sqrt(n_units / (n_units - 1)) * t))


def boot_interval(estimate: float, replicates: FloatArray, *, n_units: int | None = None
                  ) -> BootInterval:
    """95 % interval from bootstrap `replicates` of `estimate` (any unit).

    The percentile interval, expanded for the number of resampled units `n_units` (blocks,
    periods, phases: :func:`_expanded_tail`), when it holds the estimate. When the
    replicates sit to one side, their spread is placed about the estimate instead
    (``estimate - (median - q_lo) .. estimate + (q_hi - median)``) and the offset is
    reported as ``bias``: the interval then says how much the estimate would scatter, the
    bias how far the resampled estimator drifts, and the caller flags it.
    """
    tail = 100.0 * _expanded_tail(n_units)
    q_lo, med, q_hi = (float(q) for q in np.percentile(replicates, [tail, 50.0, 100 - tail]))
    se = float(np.std(replicates, ddof=1)) if replicates.size > 1 else 0.0
    bias = med - float(estimate)
    if q_lo <= estimate <= q_hi:
        return BootInterval(lo=q_lo, hi=q_hi, se=se, bias=bias, one_sided=False)
    return BootInterval(lo=float(estimate) - (med - q_lo), hi=float(estimate) + (q_hi - med),
                        se=se, bias=bias, one_sided=True)


@dataclass(frozen=True, slots=True, eq=False)
class Prepared:
    """A recording on a uniform grid, filtered, with derivatives (SI units).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Uniform time [s].
    fs : float
        Sampling frequency [Hz].
    i, x, theta : ndarray, shape (n,)
        Filtered command [A], position [m], angle [rad] (zeros on a plain axis).
    v, a : ndarray, shape (n,)
        Cart velocity [m/s] and acceleration [m/s^2] of the filtered position.
    omega : ndarray, shape (n,)
        Rod angular velocity [rad/s] of the filtered angle.
    has_rod : bool
        False on a plain axis.
    """

    t: FloatArray
    fs: float
    i: FloatArray
    x: FloatArray
    theta: FloatArray
    v: FloatArray
    a: FloatArray
    omega: FloatArray
    has_rod: bool


def unwrap_angle(theta: FloatArray) -> FloatArray:
    """``np.unwrap`` [rad], skipped (the input returned) when nothing wraps."""
    if theta.size < 2 or np.max(np.abs(np.diff(theta))) < np.pi:
        return theta
    return np.unwrap(theta)


@functools.lru_cache(maxsize=4)
def _resampled(rec: Recording, fs: float) -> tuple[FloatArray, dict[str, FloatArray]]:
    """Steps 1-3 of :func:`prepare`, shared by the methods run on one recording (the
    cache holds the last few recordings; a Recording hashes by identity)."""
    check_recording(rec, min_samples=3)
    sig = {"i": rec.i, "x": rec.x}
    if rec.theta is not None:
        # unwrap before averaging so a rod crossing +-pi is not averaged to zero
        sig["theta"] = unwrap_angle(rec.theta)
    dt = np.diff(rec.t)
    step = float((rec.t[-1] - rec.t[0]) / (rec.t.size - 1))
    uniform = bool(np.ptp(dt) <= 1e-6 * step)
    if not uniform:
        step = float(np.median(dt))  # robust to gaps; on a uniform log it is the mean
    fs_native = 1.0 / step
    if uniform:
        tn, nat = rec.t, dict(sig)  # already uniform
    else:
        # Each command sample is paired with the measurements of its own time stamp
        # (linear reading, like the seed's resampling and the EMPS reference's
        # decimation), not held forward: a command-to-force delay is an effect of its
        # own, not a resampling choice.
        tn, nat = resample_uniform(rec.t, sig, fs=fs_native, hold=(), antialias=False)
    if fs_native > fs * (1 + 1e-9):
        # the derivatives' box means straight from the samples: no hour-long derivative
        wanted = {"v": (nat["x"], 1), "a": (nat["x"], 2)}
        if "theta" in nat:
            wanted["omega"] = (nat["theta"], 1)
        fast = resample_derivatives(tn, wanted, fs=fs)
        if fast is not None:
            t_out, out = resample_uniform(tn, nat, fs=fs, hold=())
            return t_out, out | fast
    nat["v"] = derivative(nat["x"], fs=fs_native)
    nat["a"] = derivative(nat["v"], fs=fs_native)
    if "theta" in nat:
        nat["omega"] = derivative(nat["theta"], fs=fs_native)
    if fs_native > fs * (1 + 1e-9):
        return resample_uniform(tn, nat, fs=fs, hold=())
    return tn, nat


def prepare(rec: Recording, *, fs: float, fir_order: int, fir_cutoff: float) -> Prepared:
    """Differentiate `rec` at its own rate, average it down to `fs`, low-pass without lag.

    1. interpolate onto a uniform grid at the log's own (median) rate;
    2. central differences there give velocities and the acceleration;
    3. every signal is box-averaged onto the analysis grid (:func:`resample_uniform`). The
       mean of a derivative over a box is the difference quotient across the box, so the
       averaged derivatives are long-baseline differences: no 100 Hz differentiation error
       (it biased the EMPS mass by 5 %) and the encoder's count noise averages out;
    4. an optional zero-phase FIR at `fs` on every signal alike.

    Parameters
    ----------
    rec : Recording
        Canonical recording.
    fs : float
        Analysis sampling frequency [Hz].
    fir_order : int
        FIR order (even); 0 disables the filter.
    fir_cutoff : float
        FIR cut-off normalised to Nyquist (MATLAB ``fir1`` convention).

    Raises
    ------
    InputError
        If the recording is too short for the filter.
    """
    t, res = _resampled(rec, float(fs))
    if t.size < 8:
        msg = f"only {t.size} samples at {fs:g} Hz ({rec.duration:.3g} s); too short"
        raise InputError(msg, source=rec.source)
    if fir_order > 0:
        res = {k: fir_lowpass(v, order=fir_order, cutoff=fir_cutoff) for k, v in res.items()}
    else:
        res = dict(res)
    zeros = np.zeros_like(res["x"])
    return Prepared(t=t, fs=float(1.0 / np.median(np.diff(t))), i=res["i"], x=res["x"],
                    theta=res.get("theta", zeros), v=res["v"], a=res["a"],
                    omega=res.get("omega", zeros), has_rod=rec.theta is not None)
