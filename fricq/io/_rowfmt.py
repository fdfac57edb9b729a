"""The CSV writer's row formatter, importable without numba.

The digits and the spelling come from the compiled kernels of :mod:`fricq.io._fastfloat`
(exact shortest round-trip digits, pyarrow's spelling; the algorithm is described there).
This module picks where those kernels come from: the ahead-of-time compiled extension of
:mod:`fricq._aot` when it is built (the same code, bit-identical output, and no numba import:
about a second less start-up for ``fricq simulate``), else numba's cached JIT. The status
codes are copied from ``_fastfloat`` (whose numba cache is keyed by that file alone);
tests/physics/test_aot.py checks they agree.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["RowFormatter", "digits_into", "format_float", "kernels"]

#: Status codes of the digits kernel, per value (as ``fricq.io._fastfloat``).
OK, FALLBACK, ZERO, INF, NAN = 0, 1, 2, 3, 4
#: Bytes one value can take: sign, 17 digits, point, ``e-324``, separator.
MAX_FIELD = 26

Kernels = tuple[Callable[..., int], Callable[..., int]]


def kernels() -> Kernels:
    """``(digits_kernel, write_rows)``: compiled ahead of time if built, else numba's."""
    from fricq import _aot

    return _aot.kernel("digits_kernel"), _aot.kernel("write_rows")


def repr_digits(v: float) -> tuple[int, int]:
    """(digits, decimal exponent of the first digit) of ``repr(abs(v))``, finite non-zero."""
    text = repr(abs(v))
    mant, _, ex = text.partition("e")
    whole, _, frac = mant.partition(".")
    raw = (whole + frac).lstrip("0")
    point = len(whole) + int(ex or 0)  # the decimal point after this many digits of whole+frac
    lead = len(whole + frac) - len((whole + frac).lstrip("0"))
    x = point - lead - 1
    return int(raw.rstrip("0")), x


def digits_into(a: np.ndarray, status: np.ndarray, digits: np.ndarray, exp10: np.ndarray,
                digits_kernel: Callable[..., int]) -> None:
    """`digits_kernel` on the 1-D float64 `a`, the values it flags taken from ``repr``."""
    if digits_kernel(a.view(np.uint64), status, digits, exp10):
        for j in np.flatnonzero(status == FALLBACK).tolist():
            d, x = repr_digits(float(a[j]))
            digits[j], exp10[j], status[j] = d, x, OK | (len(str(d)) << 3)


class RowFormatter:
    """Formats blocks of rows into buffers it keeps and reuses (one per thread).

    Calling it with a float64 array of shape (n_rows, n_cols) returns the CSV text, one
    line per row, as a view that stays valid until the next call.

    Parameters
    ----------
    backend : (digits_kernel, write_rows), optional
        The compiled kernels (default :func:`kernels`).
    """

    def __init__(self, backend: Kernels | None = None) -> None:
        self._digits_kernel, self._write_rows = backend or kernels()
        self._n = -1
        self._buf = np.empty(0, dtype=np.uint8)

    def _arrays(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if n > self._n:  # grow (page faults of fresh memory cost as much as the formatting)
            self._n = n
            self._status = np.empty(n, dtype=np.uint8)
            self._digits = np.empty(n, dtype=np.int64)
            self._exp10 = np.empty(n, dtype=np.int16)
            self._buf = np.empty(n * MAX_FIELD, dtype=np.uint8)
        return self._status[:n], self._digits[:n], self._exp10[:n], self._buf

    def __call__(self, rows: np.ndarray) -> memoryview:
        a = np.ascontiguousarray(rows, dtype=np.float64)
        n_cols = a.shape[1] if a.ndim == 2 else 1
        flat = a.reshape(-1)
        status, digits, exp10, buf = self._arrays(flat.size)
        digits_into(flat, status, digits, exp10, self._digits_kernel)
        n = self._write_rows(flat.view(np.uint64), status, digits, exp10, n_cols, buf)
        return memoryview(buf[:n])  # type: ignore[arg-type]


def format_float(v: float) -> str:
    """One float as the formatter writes it (Python; for tests and one-off values)."""
    if v != v:
        return "nan"
    sign = "-" if np.signbit(v) else ""
    if v == 0.0:
        return sign + "0"
    if v in (float("inf"), float("-inf")):
        return sign + "inf"
    d, x = repr_digits(v)
    ds = str(d)
    if -6 <= x <= 9:
        if x < 0:
            return f"{sign}0.{'0' * (-x - 1)}{ds}"
        whole = ds[: x + 1].ljust(x + 1, "0")
        rest = ds[x + 1 :]
        return f"{sign}{whole}.{rest}" if rest else sign + whole
    mant = ds[0] + ("." + ds[1:] if len(ds) > 1 else "")
    return f"{sign}{mant}e{'-' if x < 0 else '+'}{abs(x)}"
