"""The analysis rate chosen from the log (``--rate auto``).

The regression differentiates the position twice. Two things set how fast it may be read:

* the encoder's count. A sample's displacement is known to one count, so its velocity is
  known to ``count * fs``; at a rate where a typical sliding sample moves
  :data:`COUNTS_PER_SAMPLE` counts that error is a few per cent of the speed before the
  filter averages it further. Faster, the count noise in the velocity regressor pulls
  ``Fv`` down (errors in variables; measured on the bundled seed-rig log: Fv -7 % at
  1 kHz, -0.1 % at 200 Hz, +3 % at 100 Hz where the reversals start to smear);
* the log's own rate, which it cannot exceed.

A position that is not quantised (no common step: a fine encoder scaled to metres, the
EMPS record) is read at its own rate. The rate is a whole fraction of the log's, so the
box means that take the log down to it are exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fricq.identify._turns import encoder_step
from fricq.io.recording import Recording
from fricq.signal import SEED_FS
from fricq.units import axis_units

__all__ = ["COUNTS_PER_SAMPLE", "RateChoice", "choose_rate"]

COUNTS_PER_SAMPLE = 10.0
"""Counts a typical sliding sample moves at the chosen rate (see the module notes)."""

# Window [s] over which the typical speed is measured: long enough to span many counts.
_SPEED_WINDOW_S = 0.01


@dataclass(frozen=True, slots=True)
class RateChoice:
    """The analysis rate and what it was chosen from.

    Attributes
    ----------
    rate : float
        Analysis rate [Hz].
    native : float
        The log's own (median) rate [Hz].
    count : float
        Encoder step [m]; 0 when the position is not quantised.
    speed : float
        Median sliding speed [m/s] over 10 ms windows.
    rule : str
        One line: why this rate.
    """

    rate: float
    native: float
    count: float
    speed: float
    rule: str


def _typical_speed(t: np.ndarray, x: np.ndarray, count: float, native: float) -> float:
    n = max(1, int(round(_SPEED_WINDOW_S * native)))
    if x.size <= n:
        return 0.0
    speed = np.abs(x[n:] - x[:-n]) / (t[n:] - t[:-n])
    moving = speed[speed > 2.0 * count / _SPEED_WINDOW_S] if count > 0 else speed[speed > 0]
    return float(np.median(moving)) if moving.size else 0.0


def choose_rate(rec: Recording) -> RateChoice:
    """The analysis rate [Hz] for the regression on `rec` (see the module notes)."""
    units = axis_units(str(rec.meta.get("rig_kind", "")))
    native = 1.0 / float(np.median(np.diff(rec.t)))
    count = encoder_step(rec.x)
    speed = _typical_speed(rec.t, rec.x, count, native)
    if count == 0 or speed == 0:
        rule = "the log's own rate: its position is not quantised"
        return RateChoice(rate=native, native=native, count=count, speed=speed, rule=rule)
    wanted = speed / (COUNTS_PER_SAMPLE * count)
    # never below the seed's 100 Hz unless the log is slower
    wanted = max(wanted, min(SEED_FS, native))
    k = max(1, int(np.ceil(native / wanted - 1e-9)))
    rate = native / k
    rule = (f"{COUNTS_PER_SAMPLE:g} counts of {count:.3g} {units.position} per sample at "
            f"the typical speed {speed:.3g} {units.speed}: 1/{k} of the log's {native:.4g} Hz")
    return RateChoice(rate=rate, native=native, count=count, speed=speed, rule=rule)
