"""The bulk storage readers yield exactly the payloads the reference readers yield.

SQLite: the NumPy leaf-page parser against the ``sqlite3`` module's rows, on random tables
(blob sizes across the varint widths and up to overflow pages, negative and 64-bit
timestamps, rowids past three varint bytes). MCAP: the message-index path and the record
walk against the ``mcap`` library's reader, on random files with and without message
indexes, chunk indexes and compression.
"""

from __future__ import annotations

import sqlite3
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fricq.io._bulk_kernels import varints
from fricq.io._bulk_storage import (
    Fallback,
    _db3_rows,
    db3_blocks,
    mcap_blocks,
    mcap_topics,
)

_TOPICS = {1: "/a", 2: "/b", 3: "/c"}


def _payloads(blocks) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    for topic, b in blocks:
        for o, n, t in zip(b.offs.tolist(), b.lens.tolist(), b.log_ns.tolist(), strict=True):
            out[topic].append((t, bytes(b.buf[o : o + n])))
    return dict(out)


def _write_db3(path: Path, rows: list[tuple[int, int, bytes]], page_size: int) -> None:
    con = sqlite3.connect(path)
    con.execute(f"PRAGMA page_size={page_size}")
    con.execute(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
        " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL)"
    )
    con.execute(
        "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
        " timestamp INTEGER NOT NULL, data BLOB NOT NULL)"
    )
    con.executemany(
        "INSERT INTO topics VALUES (?, ?, 'std_msgs/msg/Float64', 'cdr', '')",
        list(_TOPICS.items()),
    )
    con.executemany("INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)", rows)
    con.commit()
    con.close()


def _reference_db3(path: Path, topics: set[str]) -> dict[str, list[tuple[int, bytes]]]:
    con = sqlite3.connect(path)
    ids = {i: n for i, n in _TOPICS.items() if n in topics}
    try:
        return _payloads(_db3_rows(con, ids))
    finally:
        con.close()


#: Payloads longer than a page (overflow chains) from a few random bytes repeated: the
#: page layout is what is tested, and 8 kB of raw entropy per row made hypothesis refuse
#: the inputs as too large (FailedHealthCheck data_too_large).
_LONG_PAYLOADS = st.builds(lambda n, b: (b * (n // len(b) + 1))[:n],
                           st.integers(8000, 8200), st.binary(min_size=1, max_size=32))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.lists(
        st.tuples(
            st.sampled_from(list(_TOPICS)),
            st.integers(-(2**63), 2**63 - 1),
            st.one_of(st.binary(max_size=70), _LONG_PAYLOADS),
        ),
        max_size=60,
    ),
    page_size=st.sampled_from([512, 1024, 4096]),
    topics=st.sets(st.sampled_from(list(_TOPICS.values())), min_size=1),
)
def test_sqlite_pages_give_the_rows_of_the_sqlite3_module(rows, page_size, topics) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bag.db3"
        _write_db3(path, rows, page_size)
        want = _reference_db3(path, topics)
        try:
            got = _payloads(db3_blocks(path, topics))
        except Fallback:
            # Only cells with overflow pages may send the file to the sqlite3 module.
            assert any(len(d) > page_size - 35 for _, _, d in rows)
            return
    assert got == want


def test_sqlite_pages_with_long_rowids_and_many_pages(tmp_path: Path) -> None:
    """Rowids past 2**21 (4-byte varints), blobs of 1- and 2-byte lengths, many batches."""
    rng = np.random.default_rng(1)
    n = 30_000
    rows = [
        (int(rng.integers(1, 4)), int(t), rng.bytes(int(rng.integers(0, 300))))
        for t in rng.integers(-(2**62), 2**62, n)
    ]
    path = tmp_path / "bag.db3"
    _write_db3(path, [], 1024)
    con = sqlite3.connect(path)
    # Start the rowids high so the varints are 4 and 5 bytes long.
    con.executemany(
        "INSERT INTO messages(id, topic_id, timestamp, data) VALUES (?, ?, ?, ?)",
        [(2**21 + 7 * k, *r) for k, r in enumerate(rows)],
    )
    con.commit()
    con.close()
    topics = set(_TOPICS.values())
    assert _payloads(db3_blocks(path, topics)) == _reference_db3(path, topics)


@given(st.lists(st.integers(0, 2**64 - 1), min_size=1, max_size=20))
def test_varints_decode_sqlite_encoding(values) -> None:
    def encode(v: int) -> bytes:
        if v >= 1 << 56:  # nine bytes: eight of 7 bits, the last of 8
            out = [v & 0xFF]
            v >>= 8
            for _ in range(8):
                out.append((v & 0x7F) | 0x80)
                v >>= 7
            return bytes(reversed(out))
        out = [v & 0x7F]
        v >>= 7
        while v:
            out.append((v & 0x7F) | 0x80)
            v >>= 7
        return bytes(reversed(out))

    raw = b"".join(encode(v) for v in values)
    starts = np.cumsum([0] + [len(encode(v)) for v in values])
    got, nxt = varints(np.frombuffer(raw + bytes(16), dtype=np.uint8), starts[:-1])
    want = np.array(values, dtype=np.uint64).astype(np.int64)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(nxt, starts[1:])


# ---------------------------------------------------------------- MCAP


def _write_mcap(path: Path, msgs: list[tuple[int, int, bytes]], index: str, comp: str,
                chunk: int) -> None:
    from mcap.writer import CompressionType, IndexType, Writer

    kinds = {"all": IndexType.ALL, "chunk": IndexType.CHUNK, "none": IndexType.NONE}
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=chunk, compression=CompressionType[comp],
                   index_types=kinds[index])
        w.start(profile="", library="fricq-test")
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data")
        chans = {k: w.register_channel(t, "cdr", sid) for k, t in _TOPICS.items()}
        for seq, (k, t, data) in enumerate(msgs):
            w.add_message(chans[k], log_time=t, data=data, publish_time=t, sequence=seq)
        w.finish()


def _reference_mcap(path: Path, topics: set[str]) -> dict[str, list[tuple[int, bytes]]]:
    from mcap.reader import make_reader

    out: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    with path.open("rb") as fh:
        for _, ch, m in make_reader(fh).iter_messages(log_time_order=False):
            if ch.topic in topics:
                out[ch.topic].append((m.log_time, bytes(m.data)))
    return dict(out)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    msgs=st.lists(
        st.tuples(st.sampled_from(list(_TOPICS)), st.integers(0, 2**63 - 1),
                  st.binary(max_size=40)),
        max_size=80,
    ),
    index=st.sampled_from(["all", "chunk", "none"]),
    comp=st.sampled_from(["NONE", "ZSTD", "LZ4"]),
    chunk=st.sampled_from([64, 512, 1 << 20]),
    topics=st.sets(st.sampled_from(list(_TOPICS.values())), min_size=1),
)
def test_mcap_chunks_give_the_messages_of_the_mcap_reader(msgs, index, comp, chunk,
                                                          topics) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.mcap"
        _write_mcap(path, msgs, index, comp, chunk)
        want = _reference_mcap(path, topics)
        _, summary = mcap_topics(path)
        got = _payloads(mcap_blocks(path, topics, summary))
    # Per topic: the messages in file order (the decoder sorts by log time afterwards).
    assert got == want


def test_mcap_index_that_disagrees_with_the_chunk_is_not_trusted(tmp_path: Path) -> None:
    """A message index pointing at the wrong record: the chunk is walked instead."""
    path = tmp_path / "f.mcap"
    msgs = [(1 + k % 3, 1000 + k, bytes([k]) * (k % 7)) for k in range(50)]
    _write_mcap(path, msgs, "all", "NONE", 1 << 20)
    want = _reference_mcap(path, set(_TOPICS.values()))
    _, summary = mcap_topics(path)
    ci = summary.chunk_indexes[0]
    raw = bytearray(path.read_bytes())
    at = ci.message_index_offsets[1]
    # First entry of channel 1's index: (log time, offset) after 15 header bytes.
    raw[at + 15 + 8 : at + 15 + 16] = (3).to_bytes(8, "little")
    path.write_bytes(bytes(raw))
    got = _payloads(mcap_blocks(path, set(_TOPICS.values()), summary))
    assert got == want


@pytest.mark.parametrize("index", ["all", "chunk"])
def test_mcap_chunks_without_wanted_channels_are_skipped_or_walked(tmp_path: Path,
                                                                   index: str) -> None:
    path = tmp_path / "f.mcap"
    msgs = [(1, k, b"a" * 9) for k in range(200)] + [(2, 500 + k, b"b") for k in range(5)]
    _write_mcap(path, msgs, index, "ZSTD", 256)
    _, summary = mcap_topics(path)
    got = _payloads(mcap_blocks(path, {"/b"}, summary))
    assert got == _reference_mcap(path, {"/b"})
