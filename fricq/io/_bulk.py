"""Bulk decoding of fixed-layout ROS messages: every wanted field gathered with NumPy.

The per-message path deserialises each message into Python objects (some 10 µs a message).
Most topics a rig records have a constant serialised layout (Float64, JointState with a
fixed joint count, Vector3, Imu, ...): the same length and the same string and sequence sizes
in every message, so every field sits at the same byte offset. Here the storage readers
(:mod:`fricq.io._bulk_storage`) hand over raw payloads in blocks (one buffer plus the start,
length and log time of each payload); :class:`TopicDecoder` lays out the first payload once
(:func:`fricq.io._cdr_layout.find_layout`), checks that first message against the rosbags
deserialiser, checks every other message's length, encapsulation header and length prefixes
in one vectorised comparison, and gathers the wanted fields and the header stamp with small
NumPy gathers. A topic whose layout varies is handed back to the per-message path with
the reason (``fricq inspect`` prints it).

Memory: the gathered values go straight into one output array per field (:class:`_Column`),
sized from the storage's message count when it has one (ROS 1 chunk infos, MCAP
statistics) or an estimate (SQLite: the first batch of pages extrapolated), grown in place
(``realloc``, which moves pages rather than copying them) when the count was short, and cut
to length at the end. No list of per-block pieces is concatenated at the end, so the
decoded data exist once, never twice.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fricq.io._bulk_kernels import unaligned
from fricq.io._cdr_layout import Layout, LayoutError, find_layout
from fricq.io.mapping import FieldPath, format_field_path

__all__ = ["Block", "TopicDecoder", "gather"]

IntArray = np.ndarray
ByteArray = np.ndarray


@dataclass(slots=True)
class Block:
    """Raw payloads of one topic in one buffer.

    Attributes
    ----------
    buf : ndarray of uint8
        A decompressed chunk, a memory-mapped file, ...
    offs, lens : ndarray of int64
        Start [bytes into `buf`] and length [bytes] of each payload.
    log_ns : ndarray of int64
        Log (receive) time of each payload [ns].
    """

    buf: ByteArray
    offs: IntArray
    lens: IntArray
    log_ns: IntArray
    expect: int = 0  # messages of this topic in the file, estimated (0: not known)


#: Largest message count taken from the storage for sizing the output columns.
_MAX_HINT = 1 << 26


@dataclass(slots=True)
class _Column:
    """A growable output array: values appended block by block, no copy at the end.

    Growing uses ``ndarray.resize`` (``realloc``: large arrays are remapped, not copied, so
    the old and the new array never coexist); pages reserved beyond the values are never
    touched, so they take no memory, and :meth:`done` gives them back. ``refcheck=False``
    because NumPy's reference count check also counts the references a profiler or
    tracer (coverage) holds; the rule that makes it safe: no view of `a` outlives the
    statement that wrote through it (:meth:`take`'s views are written and dropped).
    """

    a: np.ndarray
    n: int = 0

    @classmethod
    def new(cls, dtype: Any, capacity: int) -> _Column:
        return cls(np.empty(max(capacity, 16), dtype=dtype))

    def take(self, m: int) -> np.ndarray:
        """The next `m` slots to write into (a view; drop it before the next call)."""
        need = self.n + m
        if need > self.a.size:
            # 1.25x: resize zero-fills the new part, so a big step would cost memory.
            self.a.resize(max(need, self.a.size + self.a.size // 4), refcheck=False)
        view = self.a[self.n : need]
        self.n = need
        return view

    def done(self) -> np.ndarray:
        """The values, the unused tail given back."""
        if self.a.size != self.n:
            self.a.resize(self.n, refcheck=False)
        return self.a


def gather(buf: ByteArray, offs: IntArray, off: int, dtype: Any) -> np.ndarray:
    """Read one `dtype` value at ``offs + off`` of `buf` for every payload (a copy).

    One fancy index into a byte-strided view of `buf` (:func:`unaligned`), so each value
    is read whole wherever it sits; bounds were checked by the storage reader.
    """
    return unaligned(buf, dtype)[offs + off]


def _pieces(pos: list[int]) -> list[tuple[int, int, int]]:
    """Cover byte positions with reads of 8, 4, 2 or 1 bytes lying inside them.

    Returns ``(index into pos, position, size)`` per read; reads may overlap (a run of 5
    bytes is two 4-byte reads), never reach a byte outside `pos`.
    """
    out = []
    k = 0
    while k < len(pos):
        j = k
        while j + 1 < len(pos) and pos[j + 1] == pos[j] + 1:
            j += 1
        n = j - k + 1
        size = 8 if n >= 8 else 4 if n >= 4 else 2 if n >= 2 else 1
        starts = list(range(0, n - size + 1, size))
        if starts[-1] + size < n:
            starts.append(n - size)
        out += [(k + s, pos[k] + s, size) for s in starts]
        k = j + 1
    return out


def _as_float(v: Any) -> float:
    return float(v)


@dataclass(slots=True)
class TopicDecoder:
    """Gather the wanted fields of one topic from raw blocks, or say why it cannot.

    Attributes
    ----------
    topic, msgtype : str
        Topic and ``pkg/msg/Type``.
    paths : list of FieldPath
        Wanted numeric fields.
    cdr : bool
        CDR (ROS 2) payloads, else ROS 1.
    typestore : rosbags Typestore
        Knows `msgtype`; also deserialises the first payload for the cross-check.
    reason : str or None
        Why this topic needs the per-message path (None while the bulk path holds).
    layout : Layout or None
        Found on the first payload.
    count : int
        Payloads gathered so far.
    """

    topic: str
    msgtype: str
    paths: list[FieldPath]
    cdr: bool
    typestore: Any
    reason: str | None = None
    layout: Layout | None = None
    count: int = 0
    _log: _Column | None = None
    _stamp: _Column | None = None
    _values: list[_Column] = field(default_factory=list)
    _rec: np.dtype | None = None
    _lo: int = 0
    _refs: list[tuple[str, Any]] = field(default_factory=list)

    def _fail(self, reason: str) -> None:
        self.reason = reason
        self._log, self._stamp, self._values = None, None, []

    def _deserialize(self, raw: bytes) -> Any:
        store = self.typestore
        if self.cdr:
            return store.deserialize_cdr(raw, self.msgtype)
        return store.deserialize_ros1(raw, self.msgtype)

    def _start(self, raw: bytes) -> None:
        """Lay out the first payload and check the offsets against the deserialiser."""
        from fricq.io._topics import make_getter

        try:
            layout = find_layout(self.typestore, self.msgtype, raw, self.paths, cdr=self.cdr)
        except LayoutError as err:
            self._fail(f"no fixed layout ({err})")
            return
        except (KeyError, IndexError, TypeError) as err:
            self._fail(f"no fixed layout ({type(err).__name__}: {err})")
            return
        try:
            msg = self._deserialize(raw)
        except Exception as err:  # noqa: BLE001 - the per-message path reports it properly
            self._fail(f"first message does not deserialise ({type(err).__name__})")
            return
        one = np.frombuffer(raw, dtype=np.uint8)
        at = np.zeros(1, dtype=np.int64)
        for path, (off, dtype) in layout.fields.items():
            got = gather(one, at, off, dtype).astype(np.float64)[0]
            try:
                want = _as_float(make_getter(path, items=False)(msg))
            except (AttributeError, KeyError, IndexError, TypeError, ValueError):
                self._fail(f"field {format_field_path(path)} not readable")
                return
            if np.float64(want).tobytes() != np.float64(got).tobytes():
                self._fail(f"offset of {format_field_path(path)} disagrees with rosbags")
                return
        if layout.stamp is not None:
            ns = self._stamps(one, at, layout)[0]
            s = msg.header.stamp
            if int(ns) != s.sec * 1_000_000_000 + s.nanosec:
                self._fail("offset of header.stamp disagrees with rosbags")
                return
        self.layout = layout

    @staticmethod
    def _stamps(buf: ByteArray, offs: IntArray, layout: Layout) -> IntArray:
        assert layout.stamp is not None
        (o_s, d_s), (o_n, d_n) = layout.stamp
        sec = gather(buf, offs, o_s, d_s).astype(np.int64)
        sec *= 1_000_000_000
        sec += gather(buf, offs, o_n, d_n).astype(np.int64)
        return sec

    def _plan(self) -> None:
        """One record type over the bytes every payload is read at: the reads that check the
        layout (encapsulation header, length prefixes, compared to the first payload's
        values) and the wanted fields and stamp, at their offsets from the first of them.

        Reading that record at every payload is one gather a message, whatever the number
        of fields and prefixes.
        """
        layout = self.layout
        assert layout is not None
        end = "<" if (not self.cdr or layout.head[1:2] == b"\x01") else ">"
        ref = bytearray(layout.head)
        pos = list(range(len(layout.head)))
        for off, value in layout.prefixes:
            pos.extend(range(off, off + 4))
            ref += np.array(value, end + "u4").tobytes()
        ref_b = np.frombuffer(bytes(ref), dtype=np.uint8)
        names, formats, offsets = [], [], []
        self._refs = []
        for k, p, size in _pieces(pos):
            dt = np.dtype(f"<u{size}")
            names.append(f"c{k}")
            formats.append(dt)
            offsets.append(p)
            self._refs.append((f"c{k}", ref_b[k : k + size].view(dt)[0]))
        items = list(layout.fields.values()) + list(layout.stamp or ())
        for k, (off, dtype) in enumerate(items):
            names.append(f"v{k}")
            formats.append(np.dtype(dtype))
            offsets.append(off)
        if not offsets:  # nothing to check or read (no fields wanted, no prefixes)
            self._rec = None
            return
        self._lo = lo = min(offsets)
        hi = max(o + np.dtype(f).itemsize for o, f in zip(offsets, formats, strict=True))
        self._rec = np.dtype({
            "names": names, "formats": formats, "offsets": [o - lo for o in offsets],
            "itemsize": hi - lo,
        })

    def _allocate(self, block: Block) -> None:
        """Output columns for about as many messages as the storage says the topic has."""
        cap = block.expect if block.expect >= block.offs.size else 4 * block.offs.size
        # A count read from a damaged file can be absurd: reserve at most 2**26 messages
        # (512 MiB of address space a column, never touched unless filled) and grow beyond.
        cap = min(cap, max(_MAX_HINT, block.offs.size))
        self._log = _Column.new(np.int64, cap)
        self._values = [_Column.new(np.float64, cap) for _ in self.paths]
        if self.layout is not None and self.layout.stamp is not None:
            self._stamp = _Column.new(np.int64, cap)

    def feed(self, block: Block) -> None:
        """Gather the wanted fields of every payload of `block`."""
        if self.reason is not None or block.offs.size == 0:
            return
        if self.layout is None:
            o, n = int(block.offs[0]), int(block.lens[0])
            self._start(bytes(block.buf[o : o + n]))
            if self.layout is None:
                return
            self._plan()
            self._allocate(block)
        layout = self.layout
        assert layout is not None and self._log is not None
        bad = np.flatnonzero(block.lens != layout.size)
        if bad.size:
            k = int(bad[0])
            self._fail(
                f"payload size varies (message {self.count + k + 1}: {int(block.lens[k])}"
                f" bytes, first: {layout.size})"
            )
            return
        n = block.offs.size
        self._log.take(n)[:] = block.log_ns
        if self._rec is None:
            self.count += n
            return
        # Gathered as opaque records (a plain copy of each span; a structured dtype's
        # gather copies field by field, five times slower), then seen field by field.
        view = unaligned(block.buf, f"V{self._rec.itemsize}")
        # Sub-blocks bound the gathered records to about 4 MiB.
        step = max(256, (4 << 20) // self._rec.itemsize)
        n_val = len(self.paths)
        for a in range(0, n, step):
            rec = view[block.offs[a : a + step] + self._lo].view(self._rec)
            m = rec.size
            wrong = np.zeros(m, dtype=np.bool_)
            for name, want in self._refs:
                wrong |= rec[name] != want
            if wrong.any():
                k = self.count + a + int(np.argmax(wrong))
                self._fail(f"CDR header or string/sequence sizes vary (message {k + 1})")
                return
            for k, col in enumerate(self._values):
                # The cast of astype(float64), as float(value) does per message.
                np.copyto(col.take(m), rec[f"v{k}"], casting="unsafe")
            if self._stamp is not None:
                out = self._stamp.take(m)
                np.copyto(out, rec[f"v{n_val}"], casting="unsafe")
                out *= 1_000_000_000
                out += rec[f"v{n_val + 1}"]
                del out  # no view of a column may live on when it grows
        self.count += n

    def finish(self) -> tuple[IntArray, IntArray | None, list[np.ndarray]]:
        """Return log times [ns], header stamps [ns] or None, and one float64 array a path.

        Messages come out in log-time order, ties in storage order (a stable sort), as the
        rosbags readers yield them.
        """
        assert self.reason is None
        log = self._log.done() if self._log else np.empty(0, np.int64)
        stamp = self._stamp.done() if self._stamp else None
        values = [c.done() for c in self._values]
        self._log, self._stamp, self._values = None, None, []
        if log.size > 1 and np.any(log[1:] < log[:-1]):
            order = np.argsort(log, kind="stable")
            log = log[order]
            stamp = stamp[order] if stamp is not None else None
            values = [v[order] for v in values]
        return log, stamp, values


