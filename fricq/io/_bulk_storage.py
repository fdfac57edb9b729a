"""Raw payloads of ROS 2 SQLite bags, MCAP files and ROS 1 bags, in blocks, without rosbags.

Each reader yields ``(topic, Block)`` in storage order and checks every length and count it
reads against the file size before it allocates anything, so a damaged file ends in a
:class:`BulkError` naming the place (page, chunk, record, byte offset) instead of a
``MemoryError`` or a wrong read. Formats:

* SQLite (``.db3``): the ``messages`` table B-tree is walked page by page (the file format of
  https://www.sqlite.org/fileformat2.html): interior pages in Python, leaf pages in batches
  with vectorised NumPy; cells with overflow pages, WAL-mode files or another table shape
  go through the ``sqlite3`` module instead (slower, same payloads).
* MCAP: chunk by chunk (none, zstd or lz4 compressed), the message records found from the
  message index records after each chunk (walked record by record when there are none).
* ROS 1 (``#ROSBAG V2.0``): connection and chunk-info records from the index section, then
  each chunk decompressed (none, bz2, lz4) and its messages found from the chunk's index
  data records, as rosbags does.
"""

from __future__ import annotations

import bz2
import os
import sqlite3
import struct
import urllib.parse
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fricq.io._bulk import Block, gather
from fricq.io._bulk_kernels import mcap_index, mcap_records, sqlite_leaves, unaligned

__all__ = [
    "BulkError",
    "Fallback",
    "TopicInfo",
    "db3_blocks",
    "db3_topics",
    "mcap_blocks",
    "mcap_topics",
    "ros1_blocks",
    "ros1_topics",
]

_LEAF_BATCH = 512  # leaf pages parsed at once (2 MiB of 4 KiB pages; ~10 MiB of temporaries)
#: Largest chunk fricq decompresses [bytes]; larger claims are damage, not data.
MAX_CHUNK = 1 << 31


class BulkError(ValueError):
    """The file is damaged at a known place; the message says where."""


class Fallback(Exception):  # noqa: N818 - a signal, not an error
    """The bulk reader does not handle this file; use the per-message path (reason inside)."""


@dataclass(frozen=True, slots=True)
class TopicInfo:
    """A topic as a storage file declares it.

    Attributes
    ----------
    name, msgtype : str
        Topic and message type (``pkg/msg/Type``).
    encoding : str
        ``cdr`` or ``ros1``.
    msgdef : str
        Message definition text (``ros2msg``/``ros1msg``), or ``""``.
    defkind : str
        ``msg``, ``idl`` or ``""`` (none).
    """

    name: str
    msgtype: str
    encoding: str
    msgdef: str = ""
    defkind: str = ""


def _u8(raw: bytes | memoryview) -> np.ndarray:
    return np.frombuffer(raw, dtype=np.uint8)


def _split(
    names: dict[int, str], chan: np.ndarray, ts: np.ndarray, off: np.ndarray, ln: np.ndarray,
    buf: np.ndarray, expect: dict[str, int] | None = None,
) -> Iterator[tuple[str, Block]]:
    """One block per channel out of the records of one buffer (storage order kept);
    `expect` is the message count of each topic in the file, where the storage tells it."""
    expect = expect or {}
    if chan.size == 0:
        return
    lo, hi = int(chan.min()), int(chan.max())
    for cid in sorted(names):
        if not lo <= cid <= hi:
            continue
        if lo == hi:
            sel: Any = slice(None)  # one channel in the buffer: no copies
        else:
            sel = np.flatnonzero(chan == cid)
            if sel.size == 0:
                continue
        topic = names[cid]
        yield topic, Block(buf, off[sel], ln[sel], ts[sel], expect.get(topic, 0))


def _per_topic(counts: dict[int, int], names: dict[int, str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for cid, n in counts.items():
        if cid in names:
            out[names[cid]] = out.get(names[cid], 0) + int(n)
    return out


# ---------------------------------------------------------------- SQLite (ROS 2 .db3)


def _sqlite_uri(path: Path, *, immutable: bool) -> str:
    """A ``file:`` URI for `path` with ``#``, ``?`` and ``%`` escaped (opened as a path)."""
    query = "?immutable=1" if immutable else "?mode=ro"
    return "file:" + urllib.parse.quote(str(path.resolve())) + query


def _connect(path: Path, *, immutable: bool = True) -> sqlite3.Connection:
    try:
        return sqlite3.connect(_sqlite_uri(path, immutable=immutable), uri=True)
    except sqlite3.Error as err:
        msg = f"cannot open as SQLite ({err})"
        raise BulkError(msg) from err


def db3_topics(path: Path) -> dict[str, TopicInfo]:
    """Topics of one ``.db3`` file with type, serialisation and definition."""
    con = _connect(path)
    try:
        rows = con.execute("SELECT name, type, serialization_format FROM topics").fetchall()
        defs: dict[str, tuple[str, str]] = {}
        try:
            for typ, enc, text in con.execute(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
            ):
                defs[typ] = (text, "idl" if "idl" in enc else "msg") if text else ("", "")
        except sqlite3.Error:
            pass  # schemas before version 4 have no definitions table
    except sqlite3.Error as err:
        msg = f"not a ROS 2 bag database ({err})"
        raise BulkError(msg) from err
    finally:
        con.close()
    return {
        name: TopicInfo(name, typ, fmt, *defs.get(typ, ("", ""))) for name, typ, fmt in rows
    }


def _btree_leaves(fh: Any, root: int, page_size: int, npages: int) -> np.ndarray:
    """Leaf page numbers of the table rooted at `root`, in rowid order."""
    leaves: list[np.ndarray] = []
    stack = [root]
    seen = 0
    while stack:
        page = stack.pop()
        seen += 1
        if not 1 <= page <= npages or seen > npages:
            msg = f"SQLite b-tree damaged at page {page}"
            raise BulkError(msg)
        raw = os.pread(fh, page_size, (page - 1) * page_size)
        h = 100 if page == 1 else 0
        kind = raw[h]
        if kind == 0x0D:
            leaves.append(np.array([page], dtype=np.int64))
            continue
        if kind != 0x05:
            msg = f"SQLite b-tree damaged at page {page} (page type {kind})"
            raise BulkError(msg)
        (ncell,) = struct.unpack_from(">H", raw, h + 3)
        (right,) = struct.unpack_from(">I", raw, h + 8)
        if h + 12 + 2 * ncell > page_size:
            msg = f"SQLite b-tree damaged at page {page} ({ncell} cells)"
            raise BulkError(msg)
        ptrs = np.frombuffer(raw, dtype=">u2", count=ncell, offset=h + 12).astype(np.int64)
        if ncell and int(ptrs.max()) + 4 > page_size:
            msg = f"SQLite b-tree damaged at page {page} (cell at {int(ptrs.max())})"
            raise BulkError(msg)
        children = np.append(unaligned(_u8(raw), ">u4")[ptrs].astype(np.int64), right)
        # A B-tree is balanced: when the first child is a leaf, all of them are (the leaf
        # parser checks each page type again), so they need not be read here one by one.
        first = int(children[0])
        if 1 <= first <= npages and os.pread(fh, 1, (first - 1) * page_size)[0] == 0x0D:
            if int(children.min()) < 1 or int(children.max()) > npages:
                msg = f"SQLite b-tree damaged at page {page} (child out of range)"
                raise BulkError(msg)
            leaves.append(children)
            seen += children.size
            continue
        stack.extend(reversed(children.tolist()))  # pop() takes them left to right
    return np.concatenate(leaves) if leaves else np.empty(0, dtype=np.int64)


def _db3_shape(con: sqlite3.Connection) -> int | None:
    """Root page of ``messages`` when it has the standard four columns, else None."""
    cols = [(r[1], r[2].upper(), r[5]) for r in con.execute("PRAGMA table_info(messages)")]
    if cols[:4] != [
        ("id", "INTEGER", 1),
        ("topic_id", "INTEGER", 0),
        ("timestamp", "INTEGER", 0),
        ("data", "BLOB", 0),
    ] or len(cols) != 4:
        return None
    row = con.execute(
        "SELECT rootpage FROM sqlite_master WHERE type='table' AND name='messages'"
    ).fetchone()
    return int(row[0]) if row else None


def _is_wal(path: Path) -> bool:
    with path.open("rb") as fh:
        head = fh.read(20)
    return head[18:20] == b"\x02\x02" or path.with_name(path.name + "-wal").exists()


def db3_blocks(path: Path, topics: set[str]) -> Iterator[tuple[str, Block]]:
    """Raw payloads of `topics` in one ``.db3`` file, in rowid order, in blocks."""
    wal = _is_wal(path)
    con = _connect(path, immutable=not wal)
    try:
        ids = {
            int(i): n for i, n in con.execute("SELECT id, name FROM topics") if n in topics
        }
        root = None if wal else _db3_shape(con)
        page_size = int(con.execute("PRAGMA page_size").fetchone()[0])
    except sqlite3.Error as err:
        con.close()
        msg = f"not a ROS 2 bag database ({err})"
        raise BulkError(msg) from err
    if not ids:
        con.close()
        return
    if root is None:
        try:
            yield from _db3_rows(con, ids)
        finally:
            con.close()
        return
    con.close()
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(100)
        reserved = head[20]
        fd = f.fileno()
        leaves = _btree_leaves(fd, root, page_size, size // page_size)
        want = np.zeros(max(ids) + 1, dtype=np.bool_)
        want[list(ids)] = True
        expect: dict[str, int] | None = None
        for k in range(0, len(leaves), _LEAF_BATCH):
            batch = leaves[k : k + _LEAF_BATCH]
            buf = bytearray(len(batch) * page_size + 64)
            view = memoryview(buf)
            # Read runs of consecutive pages with one call each.
            cuts = np.flatnonzero(np.diff(batch) != 1) + 1
            for j, r in zip([0, *cuts.tolist()], [*cuts.tolist(), len(batch)], strict=True):
                want_len = (r - j) * page_size
                got = os.preadv(fd, [view[j * page_size : r * page_size]],
                                (int(batch[j]) - 1) * page_size)
                if got != want_len:
                    msg = f"SQLite file truncated at page {int(batch[j])}"
                    raise BulkError(msg)
            arr = np.frombuffer(buf, dtype=np.uint8)
            tid, ts, off, ln, status, where = sqlite_leaves(
                arr, len(batch), page_size, page_size - reserved, want
            )
            if status == 1:
                why = "SQLite cells with overflow pages or another table shape"
                raise Fallback(why)
            if status == 2:
                msg = f"SQLite page {batch[int(where)]} damaged"
                raise BulkError(msg)
            if expect is None:
                # The table does not say how many rows a topic has: extrapolate the first
                # batch over all leaf pages (5 % over; the decoder grows if it falls short).
                scale = 1.05 * len(leaves) / len(batch)
                n = np.bincount(tid, minlength=want.size)  # tid < want.size: wanted only
                expect = _per_topic({c: int(n[c] * scale) + 16 for c in ids}, ids)
            yield from _split(ids, tid, ts, off, ln, arr, expect)


def _db3_rows(con: sqlite3.Connection, ids: dict[int, str]) -> Iterator[tuple[str, Block]]:
    """The ``sqlite3`` module's rows in blocks (WAL files, overflow cells, other shapes)."""
    marks = ",".join("?" * len(ids))
    cur = con.execute(
        f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({marks})"
        " ORDER BY id",
        tuple(ids),
    )
    while rows := cur.fetchmany(65536):
        tid_t, ts_t, data = zip(*rows, strict=True)
        lens = np.fromiter(map(len, data), dtype=np.int64, count=len(data))
        offs = np.zeros(lens.size, dtype=np.int64)
        np.cumsum(lens[:-1], out=offs[1:])
        yield from _split(
            ids, np.array(tid_t, dtype=np.int64), np.array(ts_t, dtype=np.int64), offs, lens,
            _u8(b"".join(data)),
        )


# ---------------------------------------------------------------- MCAP

_MCAP_MAGIC = b"\x89MCAP0\r\n"


def _summary(path: Path) -> Any:
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        try:
            return make_reader(fh).get_summary()
        except Exception as err:  # noqa: BLE001 - any summary failure: scan the file instead
            why = f"MCAP summary unreadable ({type(err).__name__})"
            raise Fallback(why) from err


def mcap_topics(path: Path) -> tuple[dict[str, TopicInfo], Any]:
    """Topics of an MCAP file (from its summary) and the summary itself.

    Raises
    ------
    Fallback
        No summary (the per-message path scans the file).
    """
    summary = _summary(path)
    if summary is None:
        why = "MCAP without a summary section"
        raise Fallback(why)
    out: dict[str, TopicInfo] = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        name = schema.name if schema else ""
        enc = schema.encoding if schema else ""
        text = schema.data.decode("utf-8", "replace") if schema else ""
        kind = "idl" if enc == "ros2idl" else "msg" if enc in ("ros2msg", "ros1msg") else ""
        if ch.topic not in out:
            out[ch.topic] = TopicInfo(ch.topic, name, ch.message_encoding, text, kind)
    return out, summary


def _zstd(data: bytes, size: int) -> bytes:
    """zstd-decompress with ``zstandard`` (an mcap dependency), else the stdlib module."""
    try:
        import zstandard
    except ImportError:
        try:
            from compression import zstd  # type: ignore[import-not-found]
        except ImportError:
            from backports import zstd  # type: ignore[import-not-found,no-redef]
        return bytes(zstd.decompress(data))
    return bytes(zstandard.ZstdDecompressor().decompress(data, max_output_size=size))


def _decompress(kind: str, data: bytes, size: int, where: str) -> bytes:
    try:
        if kind == "":
            return data
        if kind == "zstd":
            out = _zstd(data, size)
        elif kind == "lz4":
            import lz4.frame

            out = lz4.frame.decompress(data)
        elif kind == "bz2":
            out = bz2.decompress(data)
        else:
            msg = f"{where}: unsupported compression {kind!r}"
            raise BulkError(msg)
    except BulkError:
        raise
    except Exception as err:  # noqa: BLE001 - zstd/lz4/bz2 raise unrelated types
        detail = " ".join(str(err).split()) or type(err).__name__
        msg = f"{where}: cannot decompress {kind} data ({detail})"
        raise BulkError(msg) from err
    if len(out) != size:
        msg = f"{where}: decompressed to {len(out)} bytes, the header says {size}"
        raise BulkError(msg)
    return out


def _check_crc(data: bytes, crc: int, where: str) -> None:
    if crc and zlib.crc32(data) != crc:
        msg = f"{where}: checksum mismatch (damaged data)"
        raise BulkError(msg)


def _read_at(fh: Any, offset: int, n: int, file_size: int, where: str) -> bytes:
    if offset < 0 or n < 0 or offset + n > file_size:
        msg = f"{where}: {n} bytes at byte {offset} run past the end of the file ({file_size})"
        raise BulkError(msg)
    fh.seek(offset)
    return bytes(fh.read(n))


def _mcap_chunk(fh: Any, at: int, file_size: int) -> np.ndarray:
    """Decompressed records of the chunk record at byte `at`, lengths checked first."""
    where = f"chunk at byte {at}"
    head = _read_at(fh, at, 9 + 28 + 4, file_size, where)
    if head[0] != 0x06:
        msg = f"{where}: not a chunk record (opcode {head[0]})"
        raise BulkError(msg)
    (length,) = struct.unpack_from("<Q", head, 1)
    _, _, usize, crc, clen = struct.unpack_from("<QQQII", head, 9)
    if length > file_size - at - 9 or clen > length:
        msg = f"{where}: record length {length} runs past the end of the file"
        raise BulkError(msg)
    comp = _read_at(fh, at + 41, clen, file_size, where).decode("utf-8", "replace")
    (rlen,) = struct.unpack("<Q", _read_at(fh, at + 41 + clen, 8, file_size, where))
    if rlen > length or usize > MAX_CHUNK or (comp == "" and usize != rlen):
        msg = f"{where}: sizes in its header do not fit the file ({usize}, {rlen})"
        raise BulkError(msg)
    data = _read_at(fh, at + 49 + clen, rlen, file_size, where)
    out = _decompress(comp, data, usize, where)
    _check_crc(out, crc, where)
    return _u8(out)


def mcap_blocks(
    path: Path, topics: set[str], summary: Any
) -> Iterator[tuple[str, Block]]:
    """Raw payloads of `topics` in an MCAP file with a summary, chunk by chunk.

    Chunks go in file order. A chunk's message index records (one per channel, right after
    the chunk) give the offset of every message record of the wanted channels, so the
    decompressed chunk is not walked record by record; each indexed record is checked
    (opcode, channel, length, log time) and a chunk whose index disagrees, or that has
    none, is walked instead. Chunks the index shows without a wanted channel are skipped,
    as rosbags does. Without a chunk index the data section is scanned (top-level messages
    and chunks).
    """
    ids = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in topics}
    if not ids:
        return
    want = np.zeros(max(ids) + 1, dtype=np.bool_)
    want[list(ids)] = True
    stats = summary.statistics
    expect = _per_topic(stats.channel_message_counts, ids) if stats is not None else {}
    size = path.stat().st_size
    with path.open("rb") as fh:
        if not summary.chunk_indexes:
            # No chunk index: scan the whole data section (top-level messages and chunks).
            if size > MAX_CHUNK:
                why = "unindexed MCAP larger than 2 GiB"
                raise Fallback(why)
            top = _u8(_read_at(fh, 0, size, size, "file"))
            chan, ts, off, ln, starts_a, status, where = mcap_records(
                top, len(_MCAP_MAGIC), _data_end(top), want
            )
            if status:
                msg = f"record at byte {int(where)} runs past the end of the file"
                raise BulkError(msg)
            yield from _split(ids, chan, ts, off, ln, top, expect)
            del top
            for at in starts_a.tolist():
                yield from _mcap_walk(fh, int(at), size, ids, want, expect)
            return
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            index = ci.message_index_offsets
            if index and not any(cid in index for cid in ids):
                continue
            at = int(ci.chunk_start_offset)
            buf = _mcap_chunk(fh, at, size)
            got = _mcap_indexed(fh, ci, buf, set(ids), size) if index else None
            if got is None:
                yield from _mcap_walk(fh, at, size, ids, want, expect, buf)
                continue
            yield from _split(ids, *got, buf, expect)


def _mcap_walk(
    fh: Any, at: int, size: int, ids: dict[int, str], want: np.ndarray,
    expect: dict[str, int], buf: np.ndarray | None = None,
) -> Iterator[tuple[str, Block]]:
    """The message records of the chunk at byte `at`, found by walking its records."""
    if buf is None:
        buf = _mcap_chunk(fh, at, size)
    chan, ts, off, ln, _, status, where = mcap_records(buf, 0, buf.size, want)
    if status:
        msg = f"chunk at byte {at}: record at byte {int(where)} of the chunk is damaged"
        raise BulkError(msg)
    yield from _split(ids, chan, ts, off, ln, buf, expect)


#: The start of an MCAP message record: opcode, length, channel, sequence, log time.
_MSG_HEAD = np.dtype([("op", "u1"), ("len", "<u8"), ("chan", "<u2"), ("seq", "<u4"),
                      ("log", "<u8")])


def _mcap_indexed(
    fh: Any, ci: Any, buf: np.ndarray, want: set[int], size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """(channel, log time, data start, data length) of the wanted messages of one chunk,
    from its message index records; None when the index does not match the chunk."""
    start = int(ci.chunk_start_offset + ci.chunk_length)
    where = f"message index after the chunk at byte {ci.chunk_start_offset}"
    raw = _read_at(fh, start, int(ci.message_index_length), size, where)
    got = mcap_index(raw, ci.message_index_offsets, start, want)
    if got is None:
        return None
    chan, log, off = got
    if off.size == 0:
        return chan, log, off, off.copy()
    if int(off.min()) < 0 or int(off.max()) + 31 > buf.size:
        return None
    head = unaligned(buf, f"V{_MSG_HEAD.itemsize}")[off].view(_MSG_HEAD)
    length = head["len"].astype(np.int64)
    ok = (
        (head["op"] == 0x05).all()
        and (head["chan"] == chan).all()
        and (length >= 22).all()
        and int((off + 9 + length).max()) <= buf.size
        and (head["log"].astype(np.int64) == log).all()
    )
    if not ok:
        return None
    return chan, log, off + 31, length - 22


def _data_end(top: np.ndarray) -> int:
    """End of the records: the closing magic (the footer is a record like the others)."""
    if top.size >= 2 * len(_MCAP_MAGIC) and bytes(top[-8:]) == _MCAP_MAGIC:
        return int(top.size - len(_MCAP_MAGIC))
    return int(top.size)


# ---------------------------------------------------------------- ROS 1


def _ros1_fields(raw: bytes, where: str) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    p = 0
    while p < len(raw):
        if p + 4 > len(raw):
            msg = f"{where}: header field length cut"
            raise BulkError(msg)
        (n,) = struct.unpack_from("<I", raw, p)
        if n > len(raw) - p - 4:
            msg = f"{where}: header field of {n} bytes runs past the header"
            raise BulkError(msg)
        name, eq, value = raw[p + 4 : p + 4 + n].partition(b"=")
        if not eq:
            msg = f"{where}: header field without '='"
            raise BulkError(msg)
        out[name.decode("latin-1")] = value
        p += 4 + n
    return out


def _ros1_record(fh: Any, at: int, size: int, *, data: bool = True) -> tuple[dict[str, bytes],
                                                                           bytes, int]:
    """Header fields, data (or b"" when not `data`) and end offset of the record at `at`."""
    where = f"record at byte {at}"
    (hl,) = struct.unpack("<I", _read_at(fh, at, 4, size, where))
    head = _ros1_fields(_read_at(fh, at + 4, hl, size, where), where)
    (dl,) = struct.unpack("<I", _read_at(fh, at + 4 + hl, 4, size, where))
    body = _read_at(fh, at + 8 + hl, dl, size, where) if data else b""
    if not data and at + 8 + hl + dl > size:
        msg = f"{where}: data of {dl} bytes runs past the end of the file"
        raise BulkError(msg)
    return head, body, at + 8 + hl + dl


def _op(head: dict[str, bytes], where: str) -> int:
    op = head.get("op", b"")
    if len(op) != 1:
        msg = f"{where}: record without an op code"
        raise BulkError(msg)
    return op[0]


def _u32f(head: dict[str, bytes], key: str, where: str) -> int:
    v = head.get(key, b"")
    if len(v) not in (4, 8):
        msg = f"{where}: header field {key!r} missing or malformed"
        raise BulkError(msg)
    return int.from_bytes(v, "little")


@dataclass(frozen=True, slots=True)
class _Ros1Index:
    conns: dict[int, TopicInfo]
    chunks: list[tuple[int, int]]  # (chunk position, number of connections in it)
    counts: dict[int, int]  # messages per connection, from the chunk info records


def _ros1_index(path: Path) -> _Ros1Index:
    size = path.stat().st_size
    with path.open("rb") as fh:
        if fh.read(13) != b"#ROSBAG V2.0\n":
            why = "not a ROS 1 v2.0 bag"
            raise Fallback(why)
        head, _, _ = _ros1_record(fh, 13, size, data=False)
        where = "bag header at byte 13"
        if _op(head, where) != 0x03:
            msg = f"{where}: not a bag header record"
            raise BulkError(msg)
        index_pos = _u32f(head, "index_pos", where)
        n_conn = _u32f(head, "conn_count", where)
        n_chunk = _u32f(head, "chunk_count", where)
        if index_pos == 0 or index_pos > size or n_conn > size // 8 or n_chunk > size // 8:
            msg = f"{where}: index position or counts do not fit the file (unindexed bag?)"
            raise BulkError(msg)
        conns: dict[int, TopicInfo] = {}
        chunks: list[tuple[int, int]] = []
        counts: dict[int, int] = {}
        at = index_pos
        for _ in range(n_conn + n_chunk):
            where = f"index record at byte {at}"
            head, body, end = _ros1_record(fh, at, size)
            op = _op(head, where)
            if op == 0x07:
                cid = _u32f(head, "conn", where)
                topic = head.get("topic", b"").decode("utf-8", "replace")
                info = _ros1_fields(body, where)
                typ = info.get("type", b"").decode("utf-8", "replace")
                text = info.get("message_definition", b"").decode("utf-8", "replace")
                conns[cid] = TopicInfo(topic, typ, "ros1", text, "msg" if text else "")
            elif op == 0x06:
                pos = _u32f(head, "chunk_pos", where)
                count = _u32f(head, "count", where)
                if pos > size or len(body) != count * 8:
                    msg = f"{where}: chunk position or count does not fit the file"
                    raise BulkError(msg)
                chunks.append((pos, count))
                for cid, n in struct.iter_unpack("<II", body):
                    counts[cid] = counts.get(cid, 0) + n
            at = end
    return _Ros1Index(conns, chunks, counts)


def ros1_topics(path: Path) -> dict[str, TopicInfo]:
    """Topics of a ROS 1 bag (first connection of each topic)."""
    out: dict[str, TopicInfo] = {}
    for info in _ros1_index(path).conns.values():
        out.setdefault(info.name, info)
    return out


def ros1_blocks(path: Path, topics: set[str]) -> Iterator[tuple[str, Block]]:
    """Raw payloads of `topics` of a ROS 1 bag, chunk by chunk, found by the index data.

    Within a chunk, messages of one connection come in index order; the caller's stable
    sort by log time then gives rosbags' order (index data sorted per connection, merged).
    """
    index = _ros1_index(path)
    wanted = {cid: c.name for cid, c in index.conns.items() if c.name in topics}
    if not wanted:
        return
    size = path.stat().st_size
    expect = _per_topic(index.counts, wanted)
    entry = np.dtype([("sec", "<u4"), ("nsec", "<u4"), ("off", "<u4")])

    with path.open("rb") as fh:
        for pos, count in index.chunks:
            where = f"chunk at byte {pos}"
            head, data, end = _ros1_record(fh, pos, size)
            if _op(head, where) != 0x05:
                msg = f"{where}: not a chunk record"
                raise BulkError(msg)
            usize = _u32f(head, "size", where)
            comp = head.get("compression", b"none").decode("latin-1")
            if usize > MAX_CHUNK:
                msg = f"{where}: uncompressed size {usize} is not plausible"
                raise BulkError(msg)
            raw = _u8(_decompress("" if comp == "none" else comp, data, usize, where))
            del data
            at = end
            for _ in range(count):
                where_i = f"index data at byte {at}"
                ihead, body, at = _ros1_record(fh, at, size)
                if _op(ihead, where_i) != 0x04:
                    msg = f"{where_i}: not an index data record"
                    raise BulkError(msg)
                cid = _u32f(ihead, "conn", where_i)
                n = _u32f(ihead, "count", where_i)
                if len(body) != n * 12:
                    msg = f"{where_i}: {len(body)} bytes for {n} entries"
                    raise BulkError(msg)
                if cid not in wanted or n == 0:
                    continue
                e = np.frombuffer(body, dtype=entry)
                rec = e["off"].astype(np.int64)
                if int(rec.max()) + 8 > raw.size:
                    msg = f"{where}: index entry points past the chunk ({int(rec.max())})"
                    raise BulkError(msg)
                hl = gather(raw, rec, 0, "<u4").astype(np.int64)
                if int((rec + hl).max()) + 8 > raw.size:
                    msg = f"{where}: message header runs past the chunk"
                    raise BulkError(msg)
                dl = gather(raw, rec + hl, 4, "<u4").astype(np.int64)
                offs = rec + hl + 8
                if int((offs + dl).max()) > raw.size:
                    msg = f"{where}: message data runs past the chunk"
                    raise BulkError(msg)
                ns = e["sec"].astype(np.int64) * 1_000_000_000 + e["nsec"].astype(np.int64)
                yield wanted[cid], Block(raw, offs, dl, ns, expect.get(wanted[cid], 0))


# ---------------------------------------------------------------- structure checks


def check_mcap(path: Path) -> None:
    """Check every top-level record length of an MCAP file, and its chunk indexes, against
    the file size, before a reader that trusts them allocates (issue 18).

    Raises
    ------
    BulkError
        Naming the record and its byte offset.
    """
    size = path.stat().st_size
    with path.open("rb") as fh:
        if fh.read(8) != _MCAP_MAGIC:
            msg = "not an MCAP file (magic)"
            raise BulkError(msg)
        fd = fh.fileno()
        end = size - 8 if os.pread(fd, 8, size - 8) == _MCAP_MAGIC else size
        p = 8
        while p < end:
            head = os.pread(fd, 9, p)
            if len(head) < 9:
                msg = f"record at byte {p} is cut off by the end of the file"
                raise BulkError(msg)
            op = head[0]
            (length,) = struct.unpack_from("<Q", head, 1)
            if length > end - p - 9:
                msg = (
                    f"record at byte {p} (opcode {op:#04x}) claims {length} bytes;"
                    f" only {end - p - 9} remain"
                )
                raise BulkError(msg)
            if op == 0x08:
                _check_chunk_index(os.pread(fd, length, p + 9), p, size)
            p += 9 + length


def _check_chunk_index(body: bytes, at: int, size: int) -> None:
    where = f"chunk index at byte {at}"
    try:
        _, _, start, length, n_idx = struct.unpack_from("<QQQQI", body, 0)
        q = 36 + n_idx
        _, n_comp = struct.unpack_from("<QI", body, q)
        q += 12 + n_comp
        csize, usize = struct.unpack_from("<QQ", body, q)
    except struct.error as err:
        msg = f"{where}: record too short"
        raise BulkError(msg) from err
    if start + length > size or csize > length or usize > MAX_CHUNK:
        msg = f"{where}: chunk offset or sizes do not fit the file ({start}, {length}, {usize})"
        raise BulkError(msg)
