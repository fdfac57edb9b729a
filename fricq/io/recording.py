"""The canonical recording every fricq method consumes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fricq._typing import BoolArray, FloatArray
from fricq.errors import InputError

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SIGNALS", "Recording", "check_driven", "check_recording"]

#: Canonical signal names, in column order.
#: ``enable`` is the one boolean signal (the others are float64).
SIGNALS = ("t", "i", "x", "theta", "xdot", "thetadot", "x_ref", "enable")

#: Median sample interval bounds [s]: outside, the time column is in another unit (or
#: scaled wrong) and the methods' sample rates would overflow or be meaningless.
MIN_SAMPLE_TIME = 1e-9
MAX_SAMPLE_TIME = 86_400.0
#: A uniform grid over the time span at the median interval may hold at most
#: ``GRID_FACTOR * n + GRID_EXTRA`` points: more means a stray time stamp (1e12 s among
#: seconds), and resampling would ask for petabytes.
GRID_FACTOR = 50
GRID_EXTRA = 1_000_000
_PROBE = 10_001  # intervals sampled to estimate the median


@dataclass(frozen=True, slots=True, eq=False)
class Recording:
    """One log in canonical form, SI units.

    Attributes
    ----------
    t : ndarray of float, shape (n,)
        Time [s], strictly increasing.
    i : ndarray of float, shape (n,)
        Command: motor current [A] (or drive voltage [V] on a voltage-driven axis, whose
        rig ``beta`` is then in N/V).
    x : ndarray of float, shape (n,)
        Cart (axis) position [m].
    theta : ndarray of float, shape (n,) or None
        Rod angle [rad], 0 = upright, wrapped to (-pi, pi]; None on a plain axis.
    xdot, thetadot : ndarray of float, shape (n,) or None
        Velocities [m/s], [rad/s] when the log carries them.
    x_ref : ndarray of float, shape (n,) or None
        Position reference [m] of a rig under position control (a ``pid`` controller in
        the rig file) when the log carries it.
    enable : ndarray of bool, shape (n,) or None
        True where the drive is switched on (torque enabled); where False the actuator
        applies no force at all (an open H-bridge: no drive, no back-EMF braking). None:
        always on.
    source : str
        Where the recording came from (file name), used in messages.
    meta : dict
        Free-form provenance: format, notes, dropped rows, gaps, sidecar truth.
    """

    t: FloatArray
    i: FloatArray
    x: FloatArray
    theta: FloatArray | None = None
    xdot: FloatArray | None = None
    thetadot: FloatArray | None = None
    x_ref: FloatArray | None = None
    enable: BoolArray | None = None
    source: str = "<memory>"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Time span [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def sample_time(self) -> float:
        """Median sample interval [s]."""
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else float("nan")

    @property
    def has_rod(self) -> bool:
        """True when the recording carries a rod angle."""
        return self.theta is not None

    @property
    def disabled_fraction(self) -> float:
        """Fraction of the samples where the drive is off (0.0 without an enable signal)."""
        if self.enable is None or self.enable.size == 0:
            return 0.0
        return 1.0 - float(np.count_nonzero(self.enable)) / self.enable.size

    def signals(self) -> dict[str, FloatArray]:
        """Return the present signals by canonical name, in column order (``enable`` as
        bools, the others float)."""
        out = {name: getattr(self, name) for name in SIGNALS}
        return {k: v for k, v in out.items() if v is not None}

    def to_frame(self) -> pd.DataFrame:
        """Return the recording as a DataFrame with the canonical column names."""
        import pandas as pd  # lazily: writing a recording does not need pandas

        return pd.DataFrame(self.signals())

    def select(self, mask: np.ndarray) -> Recording:
        """Return the samples where boolean `mask` is true, with the same metadata."""
        arrays = {k: v[mask] for k, v in self.signals().items()}
        return Recording(**arrays, source=self.source, meta=dict(self.meta))

    def between(self, t0: float, t1: float) -> Recording:
        """Return the samples with ``t0 <= t <= t1`` [s]."""
        return self.select((self.t >= t0) & (self.t <= t1))


def all_finite(values: FloatArray) -> bool:
    """True when `values` holds no NaN or inf, in one pass without a temporary array.

    Any NaN or inf makes the sum NaN or inf, so a finite sum proves every value finite; a
    sum that overflowed is settled by the exact (slower) test.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        total = np.add.reduce(values, axis=None)
    return bool(np.isfinite(total)) or bool(np.isfinite(values).all())


def check_recording(rec: Recording, *, min_samples: int = 2) -> Recording:
    """Validate the canonical invariants of `rec` and return it unchanged.

    Raises
    ------
    InputError
        If arrays differ in length, hold non-finite values, the time stamps are not strictly
        increasing, or there are fewer than `min_samples` samples.
    """
    n = rec.t.size
    for name, arr in rec.signals().items():
        if arr.ndim != 1 or arr.size != n:
            msg = f"signal {name!r} has {arr.size} samples, time has {n}"
            raise InputError(msg, source=rec.source)
        if name == "enable":
            if arr.dtype != np.bool_:
                msg = f"signal 'enable' must be boolean, got {arr.dtype}"
                raise InputError(msg, source=rec.source)
            continue
        if not all_finite(arr):
            bad = int(np.count_nonzero(~np.isfinite(arr)))
            msg = f"signal {name!r} holds {bad} non-finite values"
            raise InputError(msg, source=rec.source)
    if n < min_samples:
        msg = f"recording holds {n} samples, at least {min_samples} needed"
        raise InputError(msg, source=rec.source)
    if n > 1 and not np.greater(rec.t[1:], rec.t[:-1]).all():
        dt = np.diff(rec.t)
        k = int(np.argmax(dt <= 0))
        kind = "duplicate" if dt[k] == 0 else "decreasing"
        msg = f"{kind} time stamp at row {k + 1} (t = {rec.t[k + 1]:.6g} s)"
        raise InputError(msg, source=rec.source)
    if n > 2:
        _check_span(rec.t, rec.source)
    return rec


def check_driven(rec: Recording, what: str) -> Recording:
    """Return `rec` unchanged if its drive is never off; else raise :class:`InputError`.

    For methods that model the drive throughout (`what` says which and why, e.g.
    ``"diagnose models a driven record"``).
    """
    if (off := rec.disabled_fraction) > 0.0:
        n_off = int(np.count_nonzero(~rec.enable)) if rec.enable is not None else 0
        msg = (f"the drive is off on {100 * off:.3g} % of the samples ({n_off} of"
               f" {rec.n_samples}, enable); {what}: give the enabled part")
        raise InputError(msg, source=rec.source)
    return rec


def _check_span(t: FloatArray, source: str) -> None:
    """Refuse time stamps whose median interval or span no method could resample.

    The median interval is estimated from at most :data:`_PROBE` intervals spread over
    the log (exact for shorter logs), so the check costs no pass over the data.
    """
    n = t.size
    idx = np.unique(np.linspace(0, n - 2, min(n - 1, _PROBE)).astype(np.intp))
    dt = float(np.median(t[idx + 1] - t[idx]))
    if not MIN_SAMPLE_TIME <= dt <= MAX_SAMPLE_TIME:
        msg = (f"median sample interval {dt:.3g} s is outside {MIN_SAMPLE_TIME:g} s to"
               f" {MAX_SAMPLE_TIME:g} s: time in another unit? (map units.t or"
               " options.t_scale)")
        raise InputError(msg, source=source)
    span = float(t[-1] - t[0])
    limit = GRID_FACTOR * n + GRID_EXTRA
    if span / dt > limit:
        steps = np.diff(t)
        k = int(np.argmax(steps))
        msg = (f"time stamps span {span:.6g} s, {span / dt:.3g} median intervals of"
               f" {dt:.3g} s for {n} samples; the longest step is at row {k + 2}"
               f" ({t[k]:.9g} s to {t[k + 1]:.9g} s): a stray time stamp?")
        raise InputError(msg, source=source)
