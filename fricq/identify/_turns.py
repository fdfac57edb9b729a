"""Where the motion turns or sticks, read from the encoder at the log's own rate.

A zero-phase low-pass smears every signal over its window. An analysis sample whose window
spans a reversal or a stuck phase carries a velocity that is neither the sliding speed nor
zero, with the force of a contact that was not sliding: stuck pushes below ``Fc`` look like
slow sliding, and the Karnopp regression reads them as a lower Coulomb level and a steeper
viscous slope (measured: Fc -5 %, Fv +9 % on a 1 kHz simulated log at 100 Hz, Fc -3.5 % on
the EMPS record at 100 Hz). :func:`turn_zones` marks those moments from the raw encoder
steps; :func:`near_turns` projects them, widened by the window, onto the analysis grid.
"""

from __future__ import annotations

import numpy as np

from fricq._typing import BoolArray, FloatArray

__all__ = ["encoder_step", "near_turns", "turn_zones"]

# Fewest steps that are whole multiples of the count (within 1 %) for a position to be
# called quantised: a continuous, noisy position has no common step.
_QUANTISED_FRACTION = 0.9


def encoder_step(x: FloatArray) -> float:
    """Encoder count [m] of a quantised position, 0 if `x` is not quantised.

    The count is the smallest common non-zero step (10th percentile, robust to rare
    sub-count jitter from a resampled log); the position is quantised when nearly every
    step is a whole number of counts.
    """
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0]
    if steps.size < 10:
        return 0.0
    stride = max(1, steps.size // 100_000)
    sample = steps[::stride]
    count = float(np.percentile(sample, 10))
    if count <= 0:
        return 0.0
    ratio = sample / count
    whole = np.abs(ratio - np.round(ratio)) <= 0.01
    return count if np.mean(whole) >= _QUANTISED_FRACTION else 0.0


def turn_zones(t: FloatArray, x: FloatArray, *, count: float, min_gap_s: float
               ) -> list[tuple[float, float]]:
    """Time spans [s] in which a quantised position turns or stays put.

    Between two consecutive count changes the cart is somewhere inside one count. When
    the two changes have opposite signs (a reversal, or the dither of a stuck encoder) or
    lie more than `min_gap_s` apart (a stop), the span between them is a zone: its
    velocity is not a sliding speed.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time [s].
    x : ndarray, shape (n,)
        Position [m], quantised to `count`.
    count : float
        Encoder step [m], > 0.
    min_gap_s : float
        Shortest pause between two steps in one direction that counts as a stop [s].
    """
    dx = np.diff(x)
    k = np.flatnonzero(np.abs(dx) > 0.5 * count)
    if k.size < 2:
        return [(float(t[0]), float(t[-1]))]
    sign = np.sign(dx[k])
    t_step = 0.5 * (t[k] + t[k + 1])
    gap = np.diff(t_step)
    turn = (sign[1:] != sign[:-1]) | (gap > min_gap_s)
    zones = [(float(a), float(b)) for a, b in
             zip(t_step[:-1][turn], t_step[1:][turn], strict=True)]
    # before the first and after the last step the cart rests
    zones.insert(0, (float(t[0]), float(t_step[0])))
    zones.append((float(t_step[-1]), float(t[-1])))
    return zones


def near_turns(t_grid: FloatArray, zones: list[tuple[float, float]], *, half_s: float
               ) -> BoolArray:
    """Analysis samples within `half_s` [s] of a zone (their window reaches into it)."""
    if not zones:
        return np.zeros(t_grid.size, dtype=bool)
    z = np.asarray(zones)
    lo = np.searchsorted(t_grid, z[:, 0] - half_s, side="left")
    hi = np.searchsorted(t_grid, z[:, 1] + half_s, side="right")
    mark = np.zeros(t_grid.size + 1, dtype=np.int64)
    np.add.at(mark, lo, 1)
    np.add.at(mark, hi, -1)
    return np.cumsum(mark[:-1]) > 0
