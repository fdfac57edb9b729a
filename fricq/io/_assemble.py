"""Turn raw signals from any format into a checked canonical :class:`Recording`.

Every format module ends here, so units, NaN handling, time order, gaps and the theta
convention are treated the same whatever the file was. Two entry points:

* :func:`assemble_table` for formats with one time column shared by every signal
  (CSV, Parquet, .mat);
* :func:`assemble_series` for formats where each topic has its own time stamps (bags,
  MCAP); these are merged by :func:`fricq.io._merge.merge_series`.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections import Counter
from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from fricq._typing import BoolArray, FloatArray
from fricq.errors import DataWarning, InputError
from fricq.io._merge import Gap, Series, find_gaps, merge_series
from fricq.io.mapping import Mapping
from fricq.io.recording import SIGNALS, Recording, all_finite, check_recording
from fricq.units import UNITS, to_si

__all__ = ["assemble_series", "assemble_table", "to_canonical", "wrap_angle"]

#: Signals resampled by zero-order hold when rates differ (commands, the drive's switch).
_HOLD = ("i", "enable")


def wrap_angle(theta: FloatArray) -> FloatArray:
    """Wrap angles [rad] to (-pi, pi]; values already inside are returned bit for bit."""
    if theta.size == 0 or (float(theta.min()) > -np.pi and float(theta.max()) <= np.pi):
        return theta  # the usual case, settled without temporary arrays
    bad = (theta <= -np.pi) | (theta > np.pi)
    out = np.array(theta, dtype=np.float64)
    out[bad] = np.pi - np.mod(np.pi - out[bad], 2.0 * np.pi)
    return out


def to_canonical(
    name: str, raw: FloatArray, mapping: Mapping, *, inplace: bool = False
) -> FloatArray:
    """Convert the raw values of signal `name` to SI with the mapping's unit, sign and scale.

    ``value = sign * scale * to_si(raw) + offset``; the theta zero shift and wrap come later
    (after any resampling), in :func:`_finish`. With `inplace` (a float64 array the caller
    owns) the conversion overwrites `raw` instead of allocating new arrays.
    """
    if wrap := mapping.wrap.get(name):
        raw = np.where(raw >= wrap / 2, raw - wrap, raw)  # two's complement register
        inplace = True
    v = _si(raw, name, mapping, inplace=inplace)
    inplace = inplace or v is not raw  # a fresh array from the unit conversion is ours
    k = mapping.sign.get(name, 1.0) * mapping.scale.get(name, 1.0)
    if k != 1.0:
        v = np.multiply(v, k, out=v if inplace else None)
        inplace = True
    if off := mapping.offset.get(name, 0.0):
        v = np.add(v, off, out=v if inplace else None)
    return v


def _si(raw: FloatArray, name: str, mapping: Mapping, *, inplace: bool = False) -> FloatArray:
    """`raw` in SI; no copy when the unit is SI already (the arrays can be 30 MB each)."""
    unit = mapping.unit(name)
    factor = UNITS[name].get(unit)
    if raw.dtype == np.float64 and factor == 1.0:
        return raw
    if inplace and raw.dtype == np.float64 and factor is not None:
        return np.multiply(raw, factor, out=raw)
    return to_si(raw, name, unit, resolution=mapping.resolution.get(name))


def _check_nonfinite(n_bad: int, n_total: int, what: str, mapping: Mapping, source: str,
                     first: str = "") -> None:
    if n_total == 0:
        msg = f"the log holds no {what}"
        raise InputError(msg, source=source)
    frac = n_bad / n_total
    if frac > mapping.max_nonfinite_fraction:
        msg = (
            f"{n_bad} of {n_total} {what} ({100 * frac:.1f} %) hold NaN/inf, above the"
            f" {100 * mapping.max_nonfinite_fraction:g} % limit (clean the log or raise"
            " options.max_nonfinite_fraction)"
        )
        raise InputError(msg, source=source)
    if n_bad:
        at = f" (the first: {first})" if first else ""
        msg = f"{source}: dropped {n_bad} of {n_total} {what} holding NaN/inf{at}"
        warnings.warn(msg, DataWarning, stacklevel=4)


def _row_of(finite: np.ndarray, k: int) -> int:
    """Row of the ``k``-th finite sample (error messages count rows of the file)."""
    return int(np.flatnonzero(finite)[k])


def _check_increasing(
    t: FloatArray,
    where: str,
    source: str,
    *,
    row_of: Callable[[int], int] | None = None,
    dt: FloatArray | None = None,
) -> None:
    """Raise unless `t` increases strictly.

    `where` holds ``{row}`` (the 1-based original row); `row_of(k)` gives the 0-based
    original row of sample k (k itself when None), asked only when there is an error.
    `dt` is ``np.diff(t)`` when the caller has it already.
    """
    if t.size < 2:
        return
    if dt is None:
        if np.greater(t[1:], t[:-1]).all():
            return
        dt = np.diff(t)
    elif float(dt.min()) > 0:
        return
    k = int(np.argmax(dt <= 0))
    kind = "duplicate" if dt[k] == 0 else "decreasing"
    at = where.format(row=(row_of(k + 1) if row_of else k + 1) + 1)
    msg = (
        f"{kind} time stamp at {at} (t = {t[k + 1]:.9g} s,"
        f" previous {t[k]:.9g} s); time must increase strictly"
    )
    raise InputError(msg, source=source)


def _sole_owners(arrays: dict[str, Any]) -> set[str]:
    """Names of the arrays that may be overwritten: float64, writeable, owning their memory,
    and passed once (a column mapped to two signals must keep its values for the second)."""
    counts = Counter(id(a) for a in arrays.values())
    return {
        k
        for k, a in arrays.items()
        if isinstance(a, np.ndarray)
        and a.dtype == np.float64
        and a.base is None
        and a.flags.writeable
        and counts[id(a)] == 1
    }


def _finite_rows(arrays: list[FloatArray]) -> BoolArray | None:
    """Rows where every array is finite; None when all are (told by sums, no temporaries)."""
    if all(all_finite(a) for a in arrays):
        return None
    finite: BoolArray = np.isfinite(arrays[0])
    tmp = np.empty_like(finite)
    for a in arrays[1:]:
        finite &= np.isfinite(a, out=tmp)
    return finite


def assemble_table(
    t_raw: FloatArray,
    columns: dict[str, FloatArray],
    mapping: Mapping,
    *,
    source: str,
    meta: dict[str, Any],
    row_name: str = "data row",
    owned: bool = False,
) -> Recording:
    """Build a recording from columns that share one time column.

    Parameters
    ----------
    t_raw : ndarray of float, shape (n,)
        Time in the mapping's ``t`` unit.
    columns : dict of str to ndarray, shape (n,)
        Raw values by canonical name, in the mapping's units.
    mapping : Mapping
        Units, scale/offset/sign, theta zero and limits.
    source : str
        File name for messages.
    meta : dict
        Provenance to store (format, origins, notes); completed here.
    row_name : str
        How rows are called in messages (``data row``, ``sample``).
    owned : bool
        The arrays were made by the reader for this call and may be overwritten: unit
        conversion, dropping NaN rows and reversal then work in place (no second copy of
        the data). An array passed under two names is still copied.

    Returns
    -------
    Recording
        Checked, SI, theta = 0 upright.
    """
    raw = {"t": np.asarray(t_raw, dtype=np.float64), **columns}
    mine = _sole_owners(raw) if owned else set()
    values: dict[str, FloatArray] = {}
    for k, v in raw.items():
        values[k] = to_canonical(k, v, mapping, inplace=k in mine)  # t too: t_scale, t_offset
        if values[k] is not v:
            mine.add(k)  # a fresh array from the conversion
    del raw
    n = int(values["t"].size)
    finite = _finite_rows(list(values.values()))
    n_bad = 0 if finite is None else n - int(np.count_nonzero(finite))
    first = f"{row_name} {int(np.argmin(finite)) + 1}" if finite is not None and n_bad else ""
    _check_nonfinite(n_bad, n, f"{row_name}s", mapping, source, first)
    if finite is not None and n_bad:
        m = n - n_bad
        for k, v in values.items():
            if k in mine:
                v[:m] = v[finite]  # compacted in place: one column of scratch at a time
                values[k] = v[:m]
            else:
                values[k] = v[finite]
                mine.add(k)
    t = values["t"]
    dt = np.diff(t)
    notes: list[str] = meta.setdefault("notes", [])
    newest_first = t.size > 1 and float(dt.max()) < 0
    if newest_first:
        for k, v in values.items():
            if k in mine:
                v[:] = v[::-1]  # numpy buffers the overlapping copy
            else:
                values[k] = np.ascontiguousarray(v[::-1])
                mine.add(k)
        t = values["t"]
        dt = np.negative(dt, out=dt)[::-1]  # the intervals of the reversed times
        notes.append("rows were newest first; reversed into time order")

    def row_of(k: int) -> int:
        j = t.size - 1 - k if newest_first else k
        return int(np.flatnonzero(finite)[j]) if finite is not None else j

    _check_increasing(t, row_name + " {row}", source, row_of=row_of, dt=dt)
    gaps = find_gaps(t, factor=mapping.gap_factor, origin="t", dt=dt)
    del dt
    meta["dropped_nonfinite"] = n_bad
    del values["t"]
    return _finish(t, values, gaps, mapping, source=source, meta=meta, inplace=mine)


def assemble_series(
    series: dict[str, Series], mapping: Mapping, *, source: str, meta: dict[str, Any]
) -> Recording:
    """Build a recording from signals with their own time stamps (bags, MCAP).

    Parameters
    ----------
    series : dict of str to Series
        Raw values (mapping units) with time [s], by canonical name; must hold ``i`` and
        ``x``. Signals from one topic may share the same ``t`` array.
    mapping : Mapping
        Units, scale/offset/sign, theta zero, gap factor and limits.
    source : str
        File name for messages.
    meta : dict
        Provenance to store; completed here.

    Returns
    -------
    Recording
        On the time stamps of ``x``; see :mod:`fricq.io._merge` for the resampling rules.
    """
    clean: dict[str, Series] = {}
    by_time: dict[int, BoolArray] = {}
    series = _scale_time(series, mapping)
    for name, s in series.items():
        finite = by_time.setdefault(id(s.t), np.isfinite(s.t).copy())
        v = to_canonical(name, s.v, mapping)
        finite &= np.isfinite(v)
        clean[name] = Series(s.t, v, s.origin)
    cache: dict[int, FloatArray] = {}
    for name, s in clean.items():
        finite = by_time[id(s.t)]
        n_bad = int(s.t.size - np.count_nonzero(finite))
        if id(s.t) not in cache:
            _check_nonfinite(n_bad, int(s.t.size), f"messages of {s.origin}", mapping, source)
            t = s.t[finite] if n_bad else s.t  # no copy of clean data
            _check_increasing(
                t,
                f"message {{row}} of {s.origin}",
                source,
                row_of=functools.partial(_row_of, finite),
            )
            cache[id(s.t)] = t
        v = s.v[finite] if n_bad else s.v
        if name == "theta" and len(by_time) > 1:
            v = np.unwrap(v)  # interpolate the continuous angle, wrap afterwards
        clean[name] = Series(cache[id(s.t)], v, s.origin)
    n_bad_total = sum(int(m.size - np.count_nonzero(m)) for m in by_time.values())
    t, values, gaps, n_gap = merge_series(
        clean, base="x", hold=_HOLD, gap_factor=mapping.gap_factor
    )
    if len(by_time) > 1:
        meta.setdefault("notes", []).append(
            "topics at different rates merged onto the time stamps of x"
            " (zero-order hold for i, linear interpolation otherwise)"
        )
    meta["dropped_nonfinite"] = n_bad_total
    meta["dropped_in_gaps"] = n_gap
    return _finish(t, values, gaps, mapping, source=source, meta=meta)


def _scale_time(series: dict[str, Series], mapping: Mapping) -> dict[str, Series]:
    """Apply ``t_scale``/``t_offset`` to every topic's time stamps (each array once)."""
    if mapping.scale.get("t", 1.0) == 1.0 and not mapping.offset.get("t", 0.0):
        return series
    done: dict[int, FloatArray] = {}
    out = {}
    for name, s in series.items():
        if id(s.t) not in done:
            done[id(s.t)] = to_canonical("t", np.asarray(s.t, dtype=np.float64), mapping)
        out[name] = Series(done[id(s.t)], s.v, s.origin)
    return out


def _finish(
    t: FloatArray,
    values: dict[str, FloatArray],
    gaps: list[Gap],
    mapping: Mapping,
    *,
    source: str,
    meta: dict[str, Any],
    inplace: Collection[str] = (),
) -> Recording:
    if "theta" in values:
        theta = values["theta"]
        if mapping.theta_zero == "hanging":
            theta = np.add(theta, math.pi, out=theta if "theta" in inplace else None)
        values["theta"] = wrap_angle(theta)
    if gaps:
        longest = max(g.end - g.start for g in gaps)
        msg = f"{source}: {len(gaps)} gap(s) in the samples, longest {longest:.6g} s"
        warnings.warn(msg, DataWarning, stacklevel=3)
    meta["gaps"] = [g.to_dict() for g in gaps]
    meta["t0"] = float(t[0]) if t.size else float("nan")
    meta["mapping"] = mapping.to_dict()
    enable = _enable(values.pop("enable"), source) if "enable" in values else None
    arrays = {
        k: np.ascontiguousarray(values[k], dtype=np.float64) for k in SIGNALS[1:] if k in values
    }
    rec = Recording(
        t=np.ascontiguousarray(t, dtype=np.float64), **arrays, enable=enable, source=source,
        meta=meta,
    )
    return check_recording(rec, min_samples=1)


def _enable(values: FloatArray, source: str) -> BoolArray:
    """The drive's switch as bools: a log's booleans (read as 1.0 / 0.0) or numbers 0 / 1."""
    bad = (values != 0.0) & (values != 1.0)
    if bad.any():
        k = int(np.argmax(bad))
        msg = (f"signal 'enable' must be a boolean or 0 / 1, sample {k + 1} holds"
               f" {values[k]:.6g}")
        raise InputError(msg, source=source)
    return np.ascontiguousarray(values != 0.0)
