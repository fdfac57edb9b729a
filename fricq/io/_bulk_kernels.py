"""Compiled record walkers of the bulk storage readers (numba; imported only when needed).

Module-level functions so that numba's on-disk cache (``cache=True``) is found again by
every new process: kernels defined inside a function are compiled anew each time.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

__all__ = ["mcap_records", "sqlite_leaves"]


@njit(cache=True, nogil=True)  # type: ignore[untyped-decorator]
def varint(buf: Any, p: int) -> tuple[int, int]:  # pragma: no cover
    v = 0
    for i in range(8):
        b = buf[p + i]
        v = (v << 7) | (b & 0x7F)
        if b < 0x80:
            return v, p + i + 1
    return (v << 8) | buf[p + 8], p + 9


@njit(cache=True, nogil=True)  # type: ignore[untyped-decorator]
def intsize(t: int) -> int:  # pragma: no cover
    if t <= 4:
        return t
    if t == 5:
        return 6
    if t == 6 or t == 7:
        return 8
    if t == 8 or t == 9:
        return 0
    if t >= 12:
        return (t - 12) // 2 if t % 2 == 0 else (t - 13) // 2
    return -1


@njit(cache=True, nogil=True)  # type: ignore[untyped-decorator]
def readint(buf: Any, p: int, t: int) -> int:  # pragma: no cover
    if t == 8:
        return 0
    if t == 9:
        return 1
    n = intsize(t)
    v = np.int64(buf[p])
    if v >= 128:
        v -= 256
    for i in range(1, n):
        v = (v << 8) | buf[p + i]
    return v  # type: ignore[return-value,assignment]


@njit(cache=True, nogil=True)  # type: ignore[untyped-decorator]
def sqlite_leaves(buf: Any, npages: int, page_size: int, usable: int, want: Any) -> Any:
    """Cells (topic, timestamp, blob start, blob length) of the wanted topics.

    Status: 0 ok, 1 a cell this kernel does not read (overflow, other shape), 2 damage;
    the last value is the page index where it stopped.
    """  # pragma: no cover
    total = 0
    for k in range(npages):
        h = k * page_size
        total += (buf[h + 3] << 8) | buf[h + 4]
    topic = np.empty(total, np.int64)
    ts = np.empty(total, np.int64)
    off = np.empty(total, np.int64)
    ln = np.empty(total, np.int64)
    n = 0
    limit = usable - 35
    for k in range(npages):
        h = k * page_size
        end = h + page_size
        if buf[h] != 0x0D:
            return topic[:n], ts[:n], off[:n], ln[:n], 2, k
        ncell = (buf[h + 3] << 8) | buf[h + 4]
        if 8 + 2 * ncell > page_size:
            return topic[:n], ts[:n], off[:n], ln[:n], 2, k
        for i in range(ncell):
            ptr = h + ((buf[h + 8 + 2 * i] << 8) | buf[h + 9 + 2 * i])
            if ptr < h + 8 or ptr >= end:
                return topic[:n], ts[:n], off[:n], ln[:n], 2, k
            # The caller pads the buffer, so varints read near a page end stay inside.
            plen, p = varint(buf, ptr)
            _, p = varint(buf, p)
            if plen > limit:
                return topic[:n], ts[:n], off[:n], ln[:n], 1, k
            if plen < 0 or p + plen > end:
                return topic[:n], ts[:n], off[:n], ln[:n], 2, k
            hsize, q = varint(buf, p)
            if hsize > plen or hsize < 5:
                return topic[:n], ts[:n], off[:n], ln[:n], 1, k
            t0, q = varint(buf, q)
            t1, q = varint(buf, q)
            t2, q = varint(buf, q)
            t3, q = varint(buf, q)
            ints_ok = (t0 <= 6 or t0 in (8, 9)) and (t1 <= 6 or t1 in (8, 9)) and (
                t2 <= 6 or t2 in (8, 9)
            )
            if q != p + hsize or not ints_ok or t3 < 12 or t3 % 2 == 1:
                return topic[:n], ts[:n], off[:n], ln[:n], 1, k
            pos = p + hsize + intsize(t0)
            tid = readint(buf, pos, t1)
            pos += intsize(t1)
            stamp = readint(buf, pos, t2)
            pos += intsize(t2)
            blen = (t3 - 12) // 2
            if pos + blen > p + plen:
                return topic[:n], ts[:n], off[:n], ln[:n], 2, k
            if 0 <= tid < want.size and want[tid]:
                topic[n] = tid
                ts[n] = stamp
                off[n] = pos
                ln[n] = blen
                n += 1
    return topic[:n], ts[:n], off[:n], ln[:n], 0, npages


@njit(cache=True, nogil=True)  # type: ignore[untyped-decorator]
def mcap_records(buf: Any, start: int, stop: int, want: Any) -> Any:
    """Message records (channel, log time, data start, data length) of wanted channels.

    Also the offsets of chunk records (opcode 6) met on the way. Status 0 ok, 2 a record
    length running past `stop` (the offset where it happened is returned).
    """  # pragma: no cover
    cap = max(16, (stop - start) // 31 + 1)
    chan = np.empty(cap, np.int64)
    ts = np.empty(cap, np.int64)
    off = np.empty(cap, np.int64)
    ln = np.empty(cap, np.int64)
    chunks = np.empty(max(16, (stop - start) // 50 + 1), np.int64)
    n = 0
    nc = 0
    p = start
    while p < stop:
        if p + 9 > stop:
            return chan[:n], ts[:n], off[:n], ln[:n], chunks[:nc], 2, p
        op = buf[p]
        size = np.int64(0)
        for i in range(8):
            size |= np.int64(buf[p + 1 + i]) << (8 * i)
        if size < 0 or size > stop - p - 9:
            return chan[:n], ts[:n], off[:n], ln[:n], chunks[:nc], 2, p
        if op == 0x05:
            if size < 22:
                return chan[:n], ts[:n], off[:n], ln[:n], chunks[:nc], 2, p
            c = np.int64(buf[p + 9]) | (np.int64(buf[p + 10]) << 8)
            if c < want.size and want[c]:
                t = np.int64(0)
                for i in range(8):
                    t |= np.int64(buf[p + 15 + i]) << (8 * i)
                chan[n] = c
                ts[n] = t
                off[n] = p + 31
                ln[n] = size - 22
                n += 1
        elif op == 0x06:
            chunks[nc] = p
            nc += 1
        p += 9 + size  # type: ignore[return-value,assignment]
    return chan[:n], ts[:n], off[:n], ln[:n], chunks[:nc], 0, p
