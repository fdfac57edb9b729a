"""Shared by the table formats (CSV, Parquet, .mat): column lookup and number conversion."""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import numpy as np
import pandas as pd

from fricq._typing import FloatArray
from fricq.errors import InputError
from fricq.io.mapping import Mapping
from fricq.io.recording import SIGNALS

__all__ = ["REQUIRED", "column_values", "combined_parts", "found", "table_specs", "to_float"]

#: Signals every table must provide; the others are used when present.
REQUIRED = ("t", "i", "x")


def found(names: Collection[str], limit: int = 20) -> str:
    """Return ``a, b, c`` (cut after `limit` names) for "found: ..." hints."""
    names = list(dict.fromkeys(names))  # each once (a reader may list a name twice)
    text = ", ".join(names[:limit]) or "none"
    return text + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def combined_parts(spec: str, names: Collection[str]) -> list[str] | None:
    """Return the columns of a ``date+time`` source when all exist, else None."""
    if "+" not in spec or spec in names:
        return None
    parts = [p.strip() for p in spec.split("+")]
    return parts if all(p in names for p in parts) else None


def table_specs(
    mapping: Mapping | None, names: Collection[str], *, source: str, what: str = "column"
) -> dict[str, str]:
    """Resolve each canonical signal to a column (or ``a+b`` date-time) of a table.

    Unmapped signals default to their own name; ``t``, ``i`` and ``x`` must exist, the
    others are used when present.

    Raises
    ------
    InputError
        If a mapped or required column is missing; the message lists what exists.
    """
    signals = mapping.signals if mapping is not None else {}
    out: dict[str, str] = {}
    for name in SIGNALS:
        spec = signals.get(name)
        if spec is None:
            if name in names:
                out[name] = name
            elif name in REQUIRED:
                msg = f"{what} {name!r} missing (found: {found(names)}); map it with --map FILE"
                raise InputError(msg, source=source)
            continue
        if spec in names or combined_parts(spec, names) is not None:
            out[name] = spec
            continue
        msg = f"{what} {spec!r} (for {name}) missing (found: {found(names)})"
        raise InputError(msg, source=source)
    return out


def to_float(values: Any, *, column: str, time: bool, source: str) -> FloatArray:
    """Return `values` as float64: numbers as they are, date-times as Unix seconds.

    Parameters
    ----------
    values : pandas Series or ndarray
        One column.
    column : str
        Its name, for messages.
    time : bool
        The column is time: text is parsed as date-times (naive ones taken as UTC).
    source : str
        File name for messages.

    Raises
    ------
    InputError
        If the column holds text that is neither numbers nor (for time) date-times.
    """
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values  # already numbers: no copy (columns can be 30 MB each)
    s = values if isinstance(values, pd.Series) else pd.Series(np.asarray(values))
    if pd.api.types.is_bool_dtype(s.dtype) or pd.api.types.is_numeric_dtype(s.dtype):
        return s.to_numpy(dtype=np.float64, na_value=np.nan)
    if pd.api.types.is_datetime64_any_dtype(s.dtype):
        return _unix_seconds(s)
    try:
        numbers = pd.to_numeric(s, errors="coerce")
    except (OverflowError, TypeError, ValueError):  # e.g. a 400-digit integer
        numbers = pd.Series([_float_or_nan(v) for v in s], index=s.index, dtype=np.float64)
    n_text = int(numbers.isna().sum() - s.isna().sum())
    if n_text == 0 or (not time and numbers.notna().any()):
        return numbers.to_numpy(dtype=np.float64, na_value=np.nan)
    if time:
        try:
            return _unix_seconds(pd.to_datetime(s.astype(str), format="mixed"))
        except (ValueError, TypeError, OverflowError) as err:
            first = s.dropna().iloc[0] if s.notna().any() else ""
            msg = f"time column {column!r} holds neither numbers nor date-times (e.g. {first!r})"
            raise InputError(msg, source=source) from err
    first = s.dropna().iloc[0]
    msg = f"column {column!r} is not numeric (e.g. {first!r}); map another column"
    raise InputError(msg, source=source)


def _float_or_nan(value: Any) -> float:
    """`value` as a float; NaN for text, inf for numbers beyond float range."""
    try:
        return float(value)
    except OverflowError:
        return float("inf")
    except (TypeError, ValueError):
        return float("nan")


def _unix_seconds(s: pd.Series) -> FloatArray:
    if getattr(s.dt, "tz", None) is not None:
        s = s.dt.tz_convert("UTC").dt.tz_localize(None)
    delta = s - pd.Timestamp("1970-01-01")
    return (delta / pd.Timedelta(seconds=1)).to_numpy(dtype=np.float64, na_value=np.nan)


def column_values(
    get: Any, spec: str, names: Collection[str], *, signal: str, source: str
) -> FloatArray:
    """Read source `spec` of `signal` through ``get(column) -> values`` as float64.

    A ``date+time`` spec joins the text of its columns with spaces and parses date-times.
    """
    try:
        parts = combined_parts(spec, names)
        if parts is None:
            return to_float(get(spec), column=spec, time=signal == "t", source=source)
        text = pd.Series(get(parts[0])).astype(str)
        for p in parts[1:]:
            text = text + " " + pd.Series(get(p)).astype(str)
        return to_float(text, column=spec, time=True, source=source)
    except UnicodeDecodeError as err:
        msg = f"column {spec!r} holds bytes that are not UTF-8 text ({err.reason})"
        raise InputError(msg, source=source) from err
