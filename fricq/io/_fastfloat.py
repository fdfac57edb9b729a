"""Shortest round-trip text of float64 columns, compiled: the CSV writer's formatter.

Each finite non-zero double ``v = m 2**e`` is given the shortest decimal ``d 10**k`` that reads
back (correctly rounded, as Python ``float()``, pandas and pyarrow parse) as exactly ``v``;
among the shortest, the one nearest ``v``. That is what ``repr`` and pyarrow's formatter
(double-conversion) produce, and :func:`format_float` spells it as pyarrow does, so files
written before and after this module are byte-identical.

How the digits are found exactly (no floating-point step decides anything):

* The doubles that read back as ``v`` are those in its rounding interval, ``[v - g_lo, v +
  g_hi]`` with ``g_hi = 2**(e-1)`` and ``g_lo = g_hi`` or ``g_hi / 2`` at a power of two; the
  ends belong to the interval when ``m`` is even (round half to even).
* Scaled by ``10**q`` with ``q = 16 - floor(k2 log10 2)`` (``2**k2 <= v``), the interval ends
  and ``v`` are ``X 5**q / 2**s`` with integers ``X in {4m - 1 or 4m - 2, 4m, 4m + 2}`` and
  ``s = 2 - e - q``. The products ``X 5**q`` are computed exactly in 32-bit limbs (a table of
  ``5**q``) and shifted, giving the integers ``lo <= hi`` of the scaled interval (ends
  included or not by the parity rule) and ``floor(v 10**q)`` with its remainder's sign
  against one half. The scaled interval is at least two units wide, so it holds a 17-digit
  candidate; every shorter decimal that reads back as ``v`` is a multiple of a power of ten
  in it.
* The largest ``r`` with a multiple of ``10**r`` in ``[lo, hi]`` gives the shortest length;
  among those multiples the one nearest ``v 10**q`` is taken.

Values outside what the limbs cover (``|v| >= 1e16``, about) and exact ties between two
nearest shortest candidates are flagged and take their digits from Python's ``repr``.
Zero is ``0`` / ``-0``, infinities ``inf`` / ``-inf``, NaN ``nan`` (pyarrow's spellings).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fricq._jit import light_numba_start
from fricq._typing import FloatArray
from fricq.io import _rowfmt
from fricq.io._rowfmt import RowFormatter, format_float

light_numba_start()  # before the first kernel loads: no scipy.linalg import

__all__ = ["RowFormatter", "format_block", "format_float", "shortest_digits"]

#: Status codes of :func:`_digits_kernel`, per value.
OK, FALLBACK, ZERO, INF, NAN = 0, 1, 2, 3, 4
#: Largest scale ``q`` (the smallest subnormal needs 16 + 324 + 1).
_Q_MAX = 342
_M32 = (1 << 32) - 1
MAX_FIELD = _rowfmt.MAX_FIELD


def _pow5_table() -> tuple[np.ndarray, np.ndarray]:
    """``5**q`` for q = 0.._Q_MAX in little-endian 32-bit limbs, and each one's limb count."""
    n_limbs = ((5**_Q_MAX).bit_length() + 31) // 32
    table = np.zeros((_Q_MAX + 1, n_limbs), dtype=np.uint64)
    lens = np.zeros(_Q_MAX + 1, dtype=np.int64)
    for q in range(_Q_MAX + 1):
        p = 5**q
        j = 0
        while p:
            table[q, j] = p & _M32
            p >>= 32
            j += 1
        lens[q] = j
    return table, lens


_POW5, _POW5_LEN = _pow5_table()
_POW10 = np.array([10**r for r in range(20)], dtype=np.uint64)
_POW10I = _POW10.astype(np.int64)
_SCRATCH_LIMBS = _POW5.shape[1] + 3


@njit(cache=True, nogil=True, error_model="numpy")
def _mul_shift(x: np.uint64, q: int, s: int, pow5: np.ndarray, pow5_len: np.ndarray,
               w: np.ndarray) -> tuple[np.uint64, int, bool]:
    """``floor(x 5**q / 2**s)``, the remainder against ``2**(s-1)`` (-1, 0, +1) and whether
    the quotient fits 63 bits (else the caller falls back). ``x < 2**56``, ``s >= 1``."""
    m32 = np.uint64(0xFFFFFFFF)
    n = pow5_len[q]
    x0 = x & m32
    x1 = x >> np.uint64(32)
    c = np.uint64(0)
    for j in range(n):
        t = pow5[q, j] * x0 + c
        w[j] = t & m32
        c = t >> np.uint64(32)
    w[n] = c
    w[n + 1] = np.uint64(0)
    w[n + 2] = np.uint64(0)
    c = np.uint64(0)
    for j in range(n):
        t = pow5[q, j] * x1 + w[j + 1] + c
        w[j + 1] = t & m32
        c = t >> np.uint64(32)
    w[n + 1] += c
    top = n + 2  # limbs 0 .. top-1 hold the product
    li = s // 32
    b = s - 32 * li
    w0 = w[li] if li < top else np.uint64(0)
    w1 = w[li + 1] if li + 1 < top else np.uint64(0)
    w2 = w[li + 2] if li + 2 < top else np.uint64(0)
    fits = True
    for j in range(li + 3, top):
        if w[j] != 0:
            fits = False
    if b == 0:
        quo = w0 | (w1 << np.uint64(32))
        if w2 != 0:
            fits = False
    else:
        ub = np.uint64(b)
        quo = (w0 >> ub) | (w1 << np.uint64(32 - b)) | (w2 << np.uint64(64 - b))
        if (w2 >> ub) != 0:
            fits = False
    if quo >> np.uint64(63) != 0:
        fits = False
    # remainder = bits 0 .. s-1; its top bit is bit s-1
    if b == 0:
        half_bit = np.uint64(0)
        rest = np.uint64(0)
        if 1 <= li <= top:
            half_bit = (w[li - 1] >> np.uint64(31)) & np.uint64(1)
            rest = w[li - 1] & np.uint64(0x7FFFFFFF)
        below = li - 1
    else:
        half_bit = (w0 >> np.uint64(b - 1)) & np.uint64(1)
        rest = w0 & ((np.uint64(1) << np.uint64(b - 1)) - np.uint64(1))
        below = li
    for j in range(min(below, top)):
        rest |= w[j]
    if half_bit == 0:
        cmp = -1  # below one half (a zero remainder included)
    elif rest == 0:
        cmp = 0
    else:
        cmp = 1
    return quo, cmp, fits


@njit(cache=True, nogil=True, error_model="numpy")
def _is_zero_rem(x: np.uint64, q: int, s: int, pow5: np.ndarray, pow5_len: np.ndarray,
                 w: np.ndarray) -> bool:
    """Whether ``x 5**q`` is a multiple of ``2**s`` (the limbs of the last product are in
    ``w``: call right after :func:`_mul_shift` with the same arguments)."""
    li = s // 32
    b = s - 32 * li
    top = pow5_len[q] + 2
    for j in range(min(li, top)):
        if w[j] != 0:
            return False
    if b > 0 and li < top:
        if w[li] & ((np.uint64(1) << np.uint64(b)) - np.uint64(1)) != 0:
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _shift128(hi: np.uint64, lo: np.uint64, s: int) -> tuple[np.uint64, bool, int, bool]:
    """``floor((hi 2**64 + lo) / 2**s)`` for 1 <= s <= 127: (quotient, whether it fits 63
    bits, remainder against ``2**(s-1)`` as -1/0/+1, whether the remainder is zero)."""
    one = np.uint64(1)
    if s < 64:
        us = np.uint64(s)
        quo = (hi << np.uint64(64 - s)) | (lo >> us)
        fits = (hi >> us) == 0 and (quo >> np.uint64(63)) == 0
        rem = lo & ((one << us) - one)
        half = one << np.uint64(s - 1)
        rem_hi = np.uint64(0)
    elif s == 64:
        quo = hi
        fits = (quo >> np.uint64(63)) == 0
        rem = lo
        half = one << np.uint64(63)
        rem_hi = np.uint64(0)
    else:
        us = np.uint64(s - 64)
        quo = hi >> us
        fits = (quo >> np.uint64(63)) == 0
        rem_hi = hi & ((one << us) - one)
        rem = lo
        half = np.uint64(0)
    if s <= 64:
        cmp = -1 if rem < half else (0 if rem == half else 1)
    else:
        h = one << np.uint64(s - 65)
        cmp = -1 if rem_hi < h else (0 if (rem_hi == h and rem == 0) else 1)
    return quo, fits, cmp, rem == 0 and rem_hi == 0


@njit(cache=True, nogil=True, error_model="numpy")
def _wide_interval(m4: np.uint64, delta: np.uint64, q: int, s: int, w: np.ndarray
                   ) -> tuple[bool, np.int64, bool, np.int64, bool, np.int64, int, bool]:
    """The three products of :func:`_digits_kernel` in limbs, for any ``q`` of the table:
    (fits, lo_q, lo_exact, hi_q, hi_exact, ..., v_q, v_cmp, v_exact) as the fast path's."""
    lo_q, _c, ok1 = _mul_shift(m4 - delta, q, s, _POW5, _POW5_LEN, w)
    lo_exact = _is_zero_rem(m4 - delta, q, s, _POW5, _POW5_LEN, w)
    hi_q, _c, ok2 = _mul_shift(m4 + np.uint64(2), q, s, _POW5, _POW5_LEN, w)
    hi_exact = _is_zero_rem(m4 + np.uint64(2), q, s, _POW5, _POW5_LEN, w)
    v_q, v_cmp, ok3 = _mul_shift(m4, q, s, _POW5, _POW5_LEN, w)
    v_exact = _is_zero_rem(m4, q, s, _POW5, _POW5_LEN, w)
    # int64 casts: the quotients fit 63 bits when ok (numba would make uint64 mixed with an
    # int64 a float64)
    return (ok1 and ok2 and ok3, np.int64(lo_q), lo_exact, np.int64(hi_q), hi_exact,
            np.int64(v_q), v_cmp, v_exact)


@njit(cache=True, nogil=True, error_model="numpy")
def _digits_kernel(bits: np.ndarray, status: np.ndarray, digits: np.ndarray,
                   exp10: np.ndarray) -> int:
    """Status (low 3 bits: ``OK``, ``FALLBACK``, ``ZERO``, ``INF``, ``NAN``; high 5 bits:
    the digit count), shortest digits and decimal exponent of the first digit of every
    double in `bits` (uint64 view of float64, 1-D); return how many need the fallback.

    One loop with everything written out in it (helper calls cost more than the work)."""
    w = np.zeros(_POW5.shape[1] + 3, dtype=np.uint64)
    one = np.uint64(1)
    u32 = np.uint64(32)
    m32 = np.uint64(0xFFFFFFFF)
    q_max = _POW5.shape[0] - 1
    u0, u5, u9, u10 = np.uint64(0), np.uint64(5), np.uint64(9), np.uint64(10)
    u1000, u9999, u10000 = np.uint64(1000), np.uint64(9999), np.uint64(10000)
    n_fb = 0
    for j in range(bits.size):
        u = bits[j]
        be = int((u >> np.uint64(52)) & np.uint64(0x7FF))
        frac = u & np.uint64(0xFFFFFFFFFFFFF)
        digits[j] = 0
        exp10[j] = 0
        if be == 0x7FF:
            status[j] = NAN if frac != 0 else INF
            continue
        if be == 0:
            if frac == 0:
                status[j] = ZERO
                continue
            m = frac
            e = -1074
            k2 = -1075
            f = frac
            while f != 0:  # 2**k2 <= v: k2 = e + bit length of m - 1
                f >>= one
                k2 += 1
            delta = np.uint64(2)
        else:
            m = frac | (one << np.uint64(52))
            e = be - 1075
            k2 = e + 52
            delta = one if (frac == 0 and be > 1) else np.uint64(2)
        # floor(k2 log10 2) is floor(log10 v) or one less (k2 log10 2 is never within 1e-12
        # of a non-zero integer for |k2| < 1100): the scaled v lies in [1e16, 1e18)
        e10 = int(np.floor(k2 * 0.30102999566398120))
        q = 16 - e10
        s = 2 - e - q
        if q < 0 or q > q_max or s < 1:
            status[j] = FALLBACK
            n_fb += 1
            continue
        even = (m & one) == 0
        m4 = m << np.uint64(2)
        if _POW5_LEN[q] <= 2 and (_POW5[q, 1] >> np.uint64(31)) == 0 and s <= 127:
            # 5**q < 2**63: each product fits 128 bits
            p5 = _POW5[q, 0] | (_POW5[q, 1] << u32)
            a0, a1 = m4 & m32, m4 >> u32
            b0, b1 = p5 & m32, p5 >> u32
            ll = a0 * b0
            lh = a0 * b1
            hl = a1 * b0
            mid = (ll >> u32) + (lh & m32) + (hl & m32)
            c_lo = (ll & m32) | (mid << u32)
            c_hi = a1 * b1 + (lh >> u32) + (hl >> u32) + (mid >> u32)
            t_lo = p5 << one  # 2 * 5**q < 2**64
            h_lo = c_lo + t_lo
            h_hi = c_hi + (one if h_lo < c_lo else np.uint64(0))
            t_lo = p5 if delta == one else t_lo
            l_lo = c_lo - t_lo
            l_hi = c_hi - (one if c_lo < t_lo else np.uint64(0))
            lo_q, ok1, _c, lo_exact = _shift128(l_hi, l_lo, s)
            hi_q, ok2, _c, hi_exact = _shift128(h_hi, h_lo, s)
            vq_u, ok3, v_cmp, v_exact = _shift128(c_hi, c_lo, s)
            ok = ok1 and ok2 and ok3
            lo_i, hi_i, v_q = np.int64(lo_q), np.int64(hi_q), np.int64(vq_u)
        else:
            ok, lo_i, lo_exact, hi_i, hi_exact, v_q, v_cmp, v_exact = _wide_interval(
                m4, delta, q, s, w)
        if not ok:
            status[j] = FALLBACK
            n_fb += 1
            continue
        # unsigned from here (every quantity is >= 0 and < 2**63): numba's signed ``//``
        # keeps Python's floor rounding with extra instructions, an unsigned division by a
        # constant is a multiply and a shift
        lo = np.uint64(lo_i) if (lo_exact and even) else np.uint64(lo_i + 1)
        hi = np.uint64(hi_i) if (not hi_exact or even) else np.uint64(hi_i - 1)
        # drop decimal digits while a multiple of the next power of ten stays in [lo, hi];
        # keep what was dropped from v 10**q: its last digit, and whether any below was not 0
        d = np.uint64(v_q)
        last = u0
        sticky = False
        r = 0
        while True:  # four at a time (short numbers), then one at a time
            lo4 = (lo + u9999) // u10000
            hi4 = hi // u10000
            if lo4 > hi4:
                break
            lo, hi = lo4, hi4
            t = d // u1000
            sticky = sticky or last != u0 or (d - t * u1000) != u0
            last = t % u10
            d = t // u10
            r += 4
        while True:
            lo1 = (lo + u9) // u10
            hi1 = hi // u10
            if lo1 > hi1:
                break
            lo, hi = lo1, hi1
            sticky = sticky or last != u0
            t = d // u10
            last = d - u10 * t
            d = t
            r += 1
        if r == 0:
            up = v_cmp > 0
            tie = v_cmp == 0
        else:
            up = bool(last > u5 or (last == u5 and (sticky or not v_exact)))
            tie = bool(last == u5 and not sticky and v_exact)
        if tie or lo > hi:  # an exact tie: repr decides; lo > hi cannot happen
            status[j] = FALLBACK
            n_fb += 1
            continue
        n = (17 if v_q < 100000000000000000 else 18) - r
        if up:
            d += one
        d = min(max(d, lo), hi)
        if d >= _POW10[n]:
            n += 1
        elif d < _POW10[n - 1]:
            n -= 1
        while d % u10 == u0:  # none left (a multiple of ten would have been dropped): safety
            d //= u10
            r += 1
            n -= 1
        status[j] = OK | (n << 3)
        digits[j] = np.int64(d)
        exp10[j] = n - 1 + r - q
    return n_fb


def shortest_digits(values: FloatArray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shortest round-trip digits of every float64 in `values`.

    Returns
    -------
    status : ndarray of uint8
        Low 3 bits: 0 a number, 2 zero, 3 infinity, 4 NaN (the sign is the value's); high
        5 bits: the number of digits.
    digits : ndarray of int64
        The significant digits, no trailing zeros (numbers only).
    exp10 : ndarray of int16
        Decimal exponent of the first digit: ``|v| = 0.d... * 10**(exp10 + 1)``.
    """
    a = np.ascontiguousarray(values, dtype=np.float64).ravel()
    status = np.empty(a.shape, dtype=np.uint8)
    digits = np.empty(a.shape, dtype=np.int64)
    exp10 = np.empty(a.shape, dtype=np.int16)
    _digits_into(a, status, digits, exp10)
    return status, digits, exp10


def _digits_into(a: np.ndarray, status: np.ndarray, digits: np.ndarray,
                 exp10: np.ndarray) -> None:
    """:func:`_digits_kernel` on the 1-D float64 `a`, the flagged values from ``repr``."""
    _rowfmt.digits_into(a, status, digits, exp10, _digits_kernel)


_PAIRS = np.frombuffer("".join(f"{k:02d}" for k in range(100)).encode(), dtype=np.uint8).copy()


@njit(cache=True, nogil=True, error_model="numpy")
def _write_rows(bits: np.ndarray, status: np.ndarray, digits: np.ndarray,
                exp10: np.ndarray, n_cols: int, buf: np.ndarray) -> int:
    """CSV text of row-major values (``n_cols`` per row) into `buf`; return the byte count.

    Spelling as pyarrow's (double-conversion) shortest: plain for decimal exponents -7 <
    x < 10 (``0.00001``, ``1234567``, ``12.5``), else ``d.ddde+x`` / ``d.ddde-x``; ``-0``,
    ``inf``, ``-inf``, ``nan``. One loop, written out (helper calls cost more than the work).
    """
    u1, u2, u10, u48 = np.uint64(1), np.uint64(2), np.uint64(10), np.uint64(48)
    u100, u10000 = np.uint64(100), np.uint64(10000)
    pos = 0
    col = 0
    for j in range(bits.size):
        code = status[j] & 7
        n = status[j] >> 3
        if code == NAN:
            buf[pos], buf[pos + 1], buf[pos + 2] = 110, 97, 110  # nan
            pos += 3
        else:
            if (bits[j] >> np.uint64(63)) != 0:
                buf[pos] = 45  # '-'
                pos += 1
            if code == ZERO:
                buf[pos] = 48
                pos += 1
            elif code == INF:
                buf[pos], buf[pos + 1], buf[pos + 2] = 105, 110, 102  # inf
                pos += 3
            else:
                x = int(exp10[j])
                plain = -6 <= x <= 9
                # where the digits go: after "0.000" (x < 0), or leaving one byte for the
                # point (a point inside the digits, or exponent form: d.ddd)
                if plain and x < 0:
                    buf[pos], buf[pos + 1] = 48, 46
                    pos += 2
                    for _ in range(-x - 1):
                        buf[pos] = 48
                        pos += 1
                    start = pos
                elif plain and n <= x + 1:
                    start = pos
                else:
                    start = pos + 1
                end = start + n
                # right to left, four digits a step then two (unsigned: see _digits_kernel)
                d = np.uint64(digits[j])
                while d >= u10000:
                    t = d // u10000
                    r4 = d - t * u10000
                    r2 = r4 // u100
                    r1 = r4 - r2 * u100
                    end -= 4
                    buf[end] = _PAIRS[u2 * r2]
                    buf[end + 1] = _PAIRS[u2 * r2 + u1]
                    buf[end + 2] = _PAIRS[u2 * r1]
                    buf[end + 3] = _PAIRS[u2 * r1 + u1]
                    d = t
                if d >= u100:
                    t = d // u100
                    r1 = d - t * u100
                    end -= 2
                    buf[end] = _PAIRS[u2 * r1]
                    buf[end + 1] = _PAIRS[u2 * r1 + u1]
                    d = t
                if d >= u10:
                    buf[end - 2] = _PAIRS[u2 * d]
                    buf[end - 1] = _PAIRS[u2 * d + u1]
                else:
                    buf[end - 1] = u48 + d
                if plain and x < 0:
                    pos += n
                elif plain and n <= x + 1:
                    pos += n
                    for _ in range(x + 1 - n):
                        buf[pos] = 48
                        pos += 1
                elif plain:
                    for k in range(x + 1):  # the integer digits one place left, then "."
                        buf[pos + k] = buf[pos + 1 + k]
                    buf[pos + x + 1] = 46
                    pos += n + 1
                else:
                    buf[pos] = buf[pos + 1]
                    if n > 1:
                        buf[pos + 1] = 46
                        pos += n + 1
                    else:
                        pos += 1
                    buf[pos] = 101  # 'e'
                    buf[pos + 1] = 45 if x < 0 else 43
                    pos += 2
                    ax = -x if x < 0 else x
                    if ax >= 100:
                        buf[pos] = 48 + ax // 100
                        pos += 1
                    if ax >= 10:
                        buf[pos] = 48 + (ax // 10) % 10
                        pos += 1
                    buf[pos] = 48 + ax % 10
                    pos += 1
        col += 1
        if col == n_cols:
            buf[pos] = 10  # newline
            col = 0
        else:
            buf[pos] = 44  # ','
        pos += 1
    return pos


def format_block(block: np.ndarray) -> memoryview:
    """CSV text of a float64 array of shape (n_cols, n_rows): one line per row, values
    comma-separated, each in its shortest round-trip form.

    The compiled parts release the GIL, so threads can format blocks side by side.
    """
    fmt = RowFormatter((_digits_kernel, _write_rows))  # this module's (numba) kernels
    return fmt(np.asarray(block, dtype=np.float64).T)
