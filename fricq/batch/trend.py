"""Friction drift across logs: each parameter against the log's time, and a change test.

The drift test looks for one step change in the mean (a machine that wears, or was
serviced): for every split of the time-ordered series, Welch's t statistic of the means
before and after; the largest is compared with the same statistic on random permutations
of the series (no drift means the order carries no information), which makes the p-value
honest about having searched every split.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import InputError

__all__ = ["Trend", "drift_test", "trends"]

_SKIP_SUFFIXES = (".lo", ".hi", ".status", ".reason")


@dataclass(frozen=True, slots=True)
class Trend:
    """One parameter over the logs.

    Attributes
    ----------
    field : str
        Result field, e.g. ``karnopp_ls.Fc_neg``.
    x : list of str
        Log times (ISO) or file names, in order.
    values, lo, hi : list of float
        Estimate and interval per log (NaN where the log had none).
    change : bool
        A significant step change (p below the level).
    p_value : float
        Permutation p-value of the largest split statistic.
    size : float
        Mean after minus mean before the best split, in the parameter's unit.
    at : str
        The first log after the split.
    unit : str
        Unit of `values`, `lo`, `hi` and `size` (the batch's ``units``; ``""`` if unknown).
    """

    field: str
    x: list[str]
    values: list[float]
    lo: list[float]
    hi: list[float]
    change: bool
    p_value: float
    size: float
    at: str
    unit: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {k: getattr(self, k) for k in self.__slots__}


def _split_stat(y: FloatArray, min_side: int) -> tuple[float, int]:
    n = y.size
    best, at = 0.0, -1
    cs, cs2 = np.cumsum(y), np.cumsum(y * y)
    for k in range(min_side, n - min_side + 1):
        n1, n2 = k, n - k
        m1, m2 = cs[k - 1] / n1, (cs[-1] - cs[k - 1]) / n2
        v1 = max(cs2[k - 1] / n1 - m1 * m1, 0.0) * n1 / max(n1 - 1, 1)
        v2 = max((cs2[-1] - cs2[k - 1]) / n2 - m2 * m2, 0.0) * n2 / max(n2 - 1, 1)
        t = abs(m2 - m1) / np.sqrt(v1 / n1 + v2 / n2 + 1e-300)
        if t > best:
            best, at = float(t), k
    return best, at


def drift_test(values: Sequence[float], *, n_perm: int = 999, seed: int = 0,
               min_side: int = 3) -> tuple[float, float, int]:
    """``(p_value, size, split)`` of the most likely single step change in `values`.

    Raises
    ------
    InputError
        With fewer than ``2 * min_side`` finite values.
    """
    y = np.asarray([v for v in values if np.isfinite(v)], dtype=float)
    if y.size < 2 * min_side:
        msg = f"a drift test needs at least {2 * min_side} values, got {y.size}"
        raise InputError(msg)
    stat, at = _split_stat(y, min_side)
    rng = np.random.default_rng(seed)
    exceed = sum(_split_stat(rng.permutation(y), min_side)[0] >= stat for _ in range(n_perm))
    p = (1 + exceed) / (n_perm + 1)
    return float(p), float(y[at:].mean() - y[:at].mean()), at


def trends(rows: Sequence[dict[str, Any]], *, by: Literal["time", "file"] = "time",
           level: float = 0.01, n_perm: int = 999,
           units: Mapping[str, str] | None = None) -> list[Trend]:
    """One :class:`Trend` per numeric parameter field of the processed rows.

    `units` is the batch's column -> unit map (``results.json``'s ``units``); without it
    (an older results.json) the trends carry no unit."""
    ok = [r for r in rows if r.get("status") == "ok"]
    key = (lambda r: r.get("time", "")) if by == "time" else (lambda r: r["log"])
    ok.sort(key=key)
    fields = sorted({k for r in ok for k, v in r.items()
                     if isinstance(v, float) and "." in k and not k.endswith(_SKIP_SUFFIXES)})
    out = []
    for f in fields:
        vals = [float(r.get(f, np.nan)) for r in ok]
        finite = [v for v in vals if np.isfinite(v)]
        if len(finite) < 6 or np.ptp(finite) == 0:
            p, size, at_index = 1.0, 0.0, 0
        else:
            p, size, at_index = drift_test(vals, n_perm=n_perm)
        xs = [str(key(r)) for r in ok]
        at_label = xs[[k for k, v in enumerate(vals) if np.isfinite(v)][at_index]] if (
            at_index) else ""
        out.append(Trend(field=f, x=xs, values=vals,
                         lo=[float(r.get(f"{f}.lo", np.nan)) for r in ok],
                         hi=[float(r.get(f"{f}.hi", np.nan)) for r in ok],
                         change=p < level, p_value=p, size=size, at=at_label,
                         unit=(units or {}).get(f, "")))
    return out
