"""Record walkers of the bulk storage readers, in plain NumPy (no compiled code).

* :func:`sqlite_leaves` parses every cell of a batch of SQLite table-leaf pages at once:
  the cell pointers, the record header varints and the integer columns are read with
  vectorised gathers, one NumPy pass per varint byte over the cells still reading.
* :func:`mcap_index` turns the message index records after an MCAP chunk into the offsets
  of its message records, so a chunk need not be walked record by record.
* :func:`mcap_records` walks MCAP records one by one (Python), for the rare files without
  message indexes.

These replaced numba kernels: importing numba alone added 65 MiB of resident memory and
0.5-0.6 s to a process's first read (loading the cached kernels more), more than the walk
itself costs here.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

__all__ = ["mcap_index", "mcap_records", "sqlite_leaves", "unaligned", "varints"]

IntArray = np.ndarray
_I64 = np.int64
#: Serial type -> size [bytes] of an SQLite integer (types 0 NULL, 8 and 9 constants: 0).
_INTSIZE = np.array([0, 1, 2, 3, 4, 6, 8, 8, 0, 0], dtype=_I64)


def unaligned(buf: np.ndarray, dtype: Any) -> np.ndarray:
    """`buf` seen as `dtype` values starting at every byte: ``view[k]`` is the value whose
    first byte is ``buf[k]`` (a byte-strided view, no copy), so a fancy index reads values
    at any byte offsets in one step."""
    dt = np.dtype(dtype)
    n = max(buf.size - dt.itemsize + 1, 0)
    return np.ndarray((n,), dtype=dt, buffer=buf, strides=(1,))


def varints(buf: np.ndarray, pos: IntArray) -> tuple[IntArray, IntArray]:
    """SQLite varints at every ``pos`` of `buf`: (values, position after each).

    Big-endian base-128: up to eight bytes of 7 bits with the high bit set to go on, a
    ninth byte of 8 bits. Reads past the end of `buf` are clipped (damaged cells are told
    by the caller's range checks, not here).
    """
    b = np.take(buf, pos, mode="clip").astype(_I64)
    val = b & 0x7F
    nxt = pos + 1
    more = np.flatnonzero(b >= 0x80)
    for i in range(1, 9):
        if more.size == 0:
            break
        b = np.take(buf, pos[more] + i, mode="clip").astype(_I64)
        if i < 8:
            val[more] = (val[more] << 7) | (b & 0x7F)
        else:
            val[more] = (val[more] << 8) | b
        nxt[more] = pos[more] + i + 1
        if i < 8:
            more = more[b >= 0x80]
    return val, nxt


def _intcol(buf: np.ndarray, pos: IntArray, t: IntArray) -> IntArray:
    """Signed big-endian integers of serial types `t` (1-6, 8, 9) at `pos`."""
    out = np.zeros(pos.size, dtype=_I64)
    out[t == 9] = 1
    # Serial types are 0-9 here (checked by the caller): a count finds the ones present.
    kinds = np.flatnonzero(np.bincount(t, minlength=10)).tolist() if t.size else []
    for st in kinds:
        n = int(_INTSIZE[st]) if 0 <= st < _INTSIZE.size else 0
        if n == 0:
            continue
        sel: Any = slice(None) if len(kinds) == 1 else np.flatnonzero(t == st)
        p = pos[sel]
        if n in (1, 2, 4, 8):
            out[sel] = unaligned(buf, f">i{n}")[p]
        else:  # 3 or 6 bytes: a signed high part and an unsigned low part
            hi, lo = (1, 2) if n == 3 else (2, 4)
            top = unaligned(buf, f">i{hi}")[p].astype(_I64)
            out[sel] = (top << (8 * lo)) | unaligned(buf, f">u{lo}")[p + hi]
    return out


def sqlite_leaves(buf: np.ndarray, npages: int, page_size: int, usable: int, want: Any) -> Any:
    """Cells (topic, timestamp, blob start, blob length) of the wanted topics.

    `buf` holds `npages` table-leaf pages back to back (padded by at least 64 bytes) of a
    ``messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB)``
    table. Status: 0 ok, 1 a cell read here cannot hold (overflow pages, NULL or non-integer
    columns, another shape: the caller reads the table through ``sqlite3``), 2 damage; the
    last value is the page index where it stopped (the first offending cell's page).
    """
    empty = np.empty(0, dtype=_I64)
    base = np.arange(npages, dtype=_I64) * page_size
    ncell = (buf[base + 3].astype(_I64) << 8) | buf[base + 4]
    bad_page = (buf[base] != 0x0D) | (8 + 2 * ncell > page_size)
    stop = int(np.argmax(bad_page)) if bad_page.any() else npages
    counts = ncell[:stop]
    total = int(counts.sum())
    page = np.repeat(np.arange(stop, dtype=_I64), counts)
    first = np.cumsum(counts) - counts
    h = base[page]
    cp = h + 8 + 2 * (np.arange(total, dtype=_I64) - first[page])
    ptr = h + ((buf[cp].astype(_I64) << 8) | buf[cp + 1])
    end = h + page_size
    status = np.zeros(total, dtype=np.int8)
    # The checks in the order a cell-by-cell reader meets them; the first failure counts.
    fail = (ptr < h + 8) | (ptr >= end)
    status[fail] = 2
    plen, p = varints(buf, np.where(fail, h + 8, ptr))
    _, p = varints(buf, p)
    limit = usable - 35  # the largest payload stored without overflow pages
    todo = status == 0
    status[todo & (plen > limit)] = 1
    todo = status == 0
    status[todo & ((plen < 0) | (p + plen > end))] = 2
    hsize, q = varints(buf, p)
    todo = status == 0
    status[todo & ((hsize > plen) | (hsize < 5))] = 1
    types = []
    for _ in range(4):
        t, q = varints(buf, q)
        types.append(t)
    t0, t1, t2, t3 = types

    def integer(t: IntArray) -> IntArray:
        return ((t >= 0) & (t <= 6)) | (t == 8) | (t == 9)

    # NULL (type 0) is allowed for the id (an INTEGER PRIMARY KEY is stored so), not for
    # topic_id and timestamp.
    shape_ok = (
        (q == p + hsize) & integer(t0) & integer(t1) & integer(t2) & (t1 != 0) & (t2 != 0)
        & (t3 >= 12) & (t3 % 2 == 0)
    )
    todo = status == 0
    status[todo & ~shape_ok] = 1
    todo = status == 0
    t0c, t1c, t2c = (np.where(todo, t, 1) for t in (t0, t1, t2))
    pos_tid = p + hsize + _INTSIZE[t0c]
    pos_ts = pos_tid + _INTSIZE[t1c]
    pos_blob = pos_ts + _INTSIZE[t2c]
    blen = (t3 - 12) // 2
    status[todo & (pos_blob + blen > p + plen)] = 2
    bad = np.flatnonzero(status)
    if bad.size:
        k = int(bad[0])
        return empty, empty, empty, empty, int(status[k]), int(page[k])
    tid = _intcol(buf, pos_tid, t1)
    keep = np.flatnonzero((tid >= 0) & (tid < want.size))
    keep = keep[want[tid[keep]]]
    ts = _intcol(buf, pos_ts[keep], t2[keep])
    if stop < npages:
        return empty, empty, empty, empty, 2, stop
    return tid[keep], ts, pos_blob[keep], blen[keep], 0, npages


_MSG_ENTRY = np.dtype([("log", "<u8"), ("off", "<u8")])


def mcap_index(raw: bytes, offsets: dict[int, int], base: int, want: set[int]) -> Any:
    """Message index records of one chunk: (channel, log time, record offset) of every
    message of the channels in `want`, in record order.

    Parameters
    ----------
    raw : bytes
        The file bytes from `base` on, covering every message index record of the chunk.
    offsets : dict of int to int
        Channel id -> file offset of its message index record (the chunk index's map).
    base : int
        File offset of ``raw[0]``.
    want : set of int
        Channel ids to collect.

    Returns
    -------
    tuple of three int64 arrays, or None
        Channel, log time [ns] and record offset (into the decompressed chunk) of each
        message; None when a record is not a message index of its channel (the caller
        walks the chunk instead).
    """
    chans, logs, offs = [], [], []
    for cid, at in offsets.items():
        if cid not in want:
            continue
        p = at - base
        if p < 0 or p + 15 > len(raw) or raw[p] != 0x07:
            return None
        length, chan, nbytes = struct.unpack_from("<QHI", raw, p + 1)
        if chan != cid or nbytes % 16 or nbytes + 6 != length or p + 15 + nbytes > len(raw):
            return None
        e = np.frombuffer(raw, dtype=_MSG_ENTRY, count=nbytes // 16, offset=p + 15)
        chans.append(np.full(e.size, cid, dtype=_I64))
        logs.append(e["log"].astype(_I64))
        offs.append(e["off"].astype(_I64))
    if not chans:
        return (np.empty(0, dtype=_I64),) * 3
    chan, log, off = (np.concatenate(a) for a in (chans, logs, offs))
    order = np.argsort(off, kind="stable")
    return chan[order], log[order], off[order]


def mcap_records(buf: np.ndarray, start: int, stop: int, want: Any) -> Any:
    """Message records (channel, log time, data start, data length) of wanted channels.

    Also the offsets of chunk records (opcode 6) met on the way. Status 0 ok, 2 a record
    length running past `stop` (the offset where it happened is returned). A Python loop,
    record by record: only files without message indexes come here.
    """
    raw = buf.data  # a memoryview of the uint8 bytes: struct reads it in place
    chan: list[int] = []
    ts: list[int] = []
    off: list[int] = []
    ln: list[int] = []
    chunks: list[int] = []
    p = start
    unpack = struct.unpack_from
    while p < stop:
        if p + 9 > stop:
            return _walked(chan, ts, off, ln, chunks, 2, p)
        op, size = unpack("<BQ", raw, p)
        if size > stop - p - 9:
            return _walked(chan, ts, off, ln, chunks, 2, p)
        if op == 0x05:
            if size < 22:
                return _walked(chan, ts, off, ln, chunks, 2, p)
            c, _, t = unpack("<HIQ", raw, p + 9)
            if c < want.size and want[c]:
                chan.append(c)
                ts.append(t)
                off.append(p + 31)
                ln.append(size - 22)
        elif op == 0x06:
            chunks.append(p)
        p += 9 + size
    return _walked(chan, ts, off, ln, chunks, 0, p)


def _walked(*parts: Any) -> Any:
    *arrays, status, where = parts
    out = [np.array(a, dtype=np.uint64).astype(_I64) if a else np.empty(0, _I64)
           for a in arrays]
    return (*out, status, where)
