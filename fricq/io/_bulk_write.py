"""Write a recording fast: columnar CSV, Parquet or MCAP chosen by the file extension.

* CSV: every float in its shortest round-trip form (reading the text back gives the same
  float64, bit for bit). The default engine is the compiled formatter of
  :mod:`fricq.io._fastfloat` (exact shortest digits, pyarrow's spelling), run on blocks of
  rows in worker threads while the main thread writes; :class:`CsvStream` takes the rows
  as they are produced (``fricq simulate`` formats one chunk while it computes the next).
  ``pyarrow`` (its multi-threaded ``pyarrow.csv`` writer) and ``repr`` (Python's ``repr``
  per float) are kept for comparison and as references in the tests.
* Parquet: :func:`fricq.io.parquet.write` (float64 kept exactly).
* MCAP: one CDR message per sample on ``/fricq/recording`` (schema ``fricq_msgs/msg/Sample``,
  one float64 per column, time ``t`` included exactly), in uncompressed chunks built with
  NumPy, a message index per chunk and a summary; a metadata record ``fricq`` names the topic
  and columns so :func:`fricq.io.mcap.read` reads it back without a mapping.

Every writer goes to a temporary file in the target folder and renames it into place, so a
failed write leaves no half file.
"""

from __future__ import annotations

import contextlib
import struct
import threading
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import IO, Any

import numpy as np

from fricq.errors import InputError, UsageError
from fricq.io.recording import Recording
from fricq.outputs import atomic_path

__all__ = [
    "MCAP_TOPIC",
    "CsvStream",
    "open_csv_stream",
    "write_csv_columns",
    "write_mcap",
    "write_output",
]

MCAP_TOPIC = "/fricq/recording"
MCAP_SCHEMA = "fricq_msgs/msg/Sample"
_ROWS = 65536  # rows per formatted block and per MCAP chunk
#: Formatting threads of the compiled CSV engine (it releases the GIL): the machines this
#: runs on have two or more cores.
_CSV_THREADS = 2


@contextlib.contextmanager
def _atomic(path: Path, inputs: Iterable[str | Path] = ()) -> Iterator[IO[bytes]]:
    """A binary file in `path`'s folder that replaces `path` only when the write succeeds,
    never over an input of the command (:func:`fricq.outputs.atomic_path`)."""
    with atomic_path(path, inputs=inputs) as tmp, open(tmp, "wb") as fh:
        yield fh


def _columns(recording: Recording) -> dict[str, np.ndarray]:
    return {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in recording.signals().items()}


def _csv_pyarrow(cols: dict[str, np.ndarray], fh: IO[bytes]) -> bool:
    """Write the rows with pyarrow; False when pyarrow is not installed."""
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv
    except ImportError:
        return False
    table = pa.table(cols)
    fh.write((",".join(cols) + "\n").encode())
    pacsv.write_csv(table, fh, write_options=pacsv.WriteOptions(include_header=False))
    return True


def _csv_repr(cols: dict[str, np.ndarray], fh: IO[bytes]) -> None:
    """Write the rows with ``repr`` of each float, a block of rows at a time."""
    fh.write((",".join(cols) + "\n").encode())
    arrays = list(cols.values())
    n = arrays[0].size if arrays else 0
    for start in range(0, n, _ROWS):
        parts = [list(map(repr, a[start : start + _ROWS].tolist())) for a in arrays]
        text = "\n".join(map(",".join, zip(*parts, strict=True)))
        fh.write(text.encode())
        fh.write(b"\n")


class CsvStream:
    """CSV rows written as they come: blocks formatted and written by worker threads.

    ``write(cols)`` takes equal-length float64 columns (views are fine; they must not change
    until :meth:`close`) and returns at once unless ``2 * threads`` blocks are already in
    flight; :meth:`close` waits for the last block. Each worker formats a block with its own
    reused buffers (:class:`fricq.io._rowfmt.RowFormatter`, compiled, GIL released),
    waits for the block before it to be written, and writes its own: the caller's thread
    (``fricq simulate``'s kernel) neither formats nor writes.

    Parameters
    ----------
    fh : binary file
        Open for writing; the header ``names`` joined by commas is written first.
    names : sequence of str
        Column names.
    threads : int
        Formatting threads.
    """

    def __init__(self, fh: IO[bytes], names: Sequence[str], *, threads: int = _CSV_THREADS
                 ) -> None:
        self._fh = fh
        self._n_cols = len(names)
        self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="fricq-csv")
        self._pending: deque[tuple[Future[None], threading.Event]] = deque()
        self._depth = 2 * threads  # blocks in flight: bounds the memory held
        self._local = threading.local()
        self._last_written = threading.Event()
        self._last_written.set()
        self._failed = False
        fh.write((",".join(names) + "\n").encode())

    def _block(self, cols: list[np.ndarray], before: threading.Event,
               done: threading.Event) -> None:
        try:
            fmt = getattr(self._local, "fmt", None)
            if fmt is None:
                from fricq.io._rowfmt import RowFormatter

                fmt = self._local.fmt = RowFormatter()
            text = fmt(np.stack(cols, axis=1))
            before.wait()
            if not self._failed:
                self._fh.write(text)
        except BaseException:
            self._failed = True
            raise
        finally:
            done.set()

    def write(self, cols: Sequence[np.ndarray]) -> None:
        """Queue the rows of `cols` (one array per column, in header order)."""
        if len(cols) != self._n_cols:
            msg = f"CsvStream: {len(cols)} columns given, the header has {self._n_cols}"
            raise ValueError(msg)
        n = cols[0].size if cols else 0
        for start in range(0, n, _ROWS):
            part = [np.asarray(c[start : start + _ROWS], dtype=np.float64) for c in cols]
            done = threading.Event()
            future = self._pool.submit(self._block, part, self._last_written, done)
            self._pending.append((future, done))
            self._last_written = done
            while len(self._pending) > self._depth:
                self._pending.popleft()[0].result()

    def close(self) -> None:
        """Wait for every queued block to be written and stop the threads."""
        try:
            while self._pending:
                self._pending.popleft()[0].result()
        finally:
            self.abort()

    def abort(self) -> None:
        """Drop what is queued (after a failure) and stop the threads."""
        if self._pending:
            self._failed = True
        for future, done in self._pending:
            future.cancel()
            done.set()  # a block waiting for a cancelled one goes on (and writes nothing)
        self._pending.clear()
        self._pool.shutdown(wait=True)


def _csv_fast(cols: dict[str, np.ndarray], fh: IO[bytes]) -> None:
    stream = CsvStream(fh, list(cols))
    try:
        stream.write(list(cols.values()))
    except BaseException:
        stream.abort()
        raise
    stream.close()


def write_csv_columns(recording: Recording, path: str | Path, *, engine: str = "auto",
                      inputs: Iterable[str | Path] = ()) -> None:
    """Write the canonical columns of `recording` as CSV, every float exact and shortest.

    Parameters
    ----------
    recording : Recording
        Signals in SI units (t [s], i, x [m], theta [rad], ...).
    path : str or Path
        Target file; replaced only when the write succeeds.
    engine : {"auto", "fast", "pyarrow", "repr"}
        ``auto`` and ``fast``: the compiled formatter in threads; ``pyarrow``: the
        ``pyarrow.csv`` writer (the ``parquet`` extra); ``repr``: Python ``repr``. All
        write the same digits (the shortest that read back exactly; ``repr`` spells
        exponents and integers its own way).
    inputs : paths
        Files the command read, never to be written over.
    """
    p = Path(path)
    if engine not in ("auto", "fast", "pyarrow", "repr"):
        msg = f"unknown CSV engine {engine!r} (known: auto, fast, pyarrow, repr)"
        raise UsageError(msg, source=str(p))
    cols = _columns(recording)
    with _atomic(p, inputs) as fh:
        if engine in ("auto", "fast"):
            _csv_fast(cols, fh)
        elif engine == "repr":
            _csv_repr(cols, fh)
        elif not _csv_pyarrow(cols, fh):
            msg = "engine 'pyarrow' needs pyarrow: pip install 'fricq[parquet]'"
            raise InputError(msg, source=str(p))


@contextlib.contextmanager
def open_csv_stream(path: str | Path, names: Sequence[str], *,
                    inputs: Iterable[str | Path] = ()) -> Iterator[CsvStream]:
    """A :class:`CsvStream` into `path`, renamed into place when the block exits cleanly."""
    with _atomic(Path(path), inputs) as fh:
        stream = CsvStream(fh, names)
        try:
            yield stream
        except BaseException:
            stream.abort()
            raise
        stream.close()


# ---------------------------------------------------------------- MCAP


def _rec(op: int, body: bytes) -> bytes:
    return bytes([op]) + struct.pack("<Q", len(body)) + body


def _s(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _map(items: dict[str, str]) -> bytes:
    body = b"".join(_s(k) + _s(v) for k, v in items.items())
    return struct.pack("<I", len(body)) + body


def _message_dtype(n_cols: int) -> np.dtype:
    """One MCAP message record with its CDR payload (header + n float64), packed."""
    return np.dtype(
        [
            ("op", "u1"), ("len", "<u8"), ("chan", "<u2"), ("seq", "<u4"), ("log", "<u8"),
            ("pub", "<u8"), ("cdr", "<u4"), ("v", "<f8", (n_cols,)),
        ]
    )


def write_mcap(recording: Recording, path: str | Path, *,
               inputs: Iterable[str | Path] = ()) -> None:
    """Write `recording` as an MCAP file that :func:`fricq.io.mcap.read` reads back exactly.

    One CDR message per sample on :data:`MCAP_TOPIC` (schema ``fricq_msgs/msg/Sample``: one
    float64 per column in column order), log time = ``t`` in ns (clipped at 0), chunks of
    65536 messages with their message indexes, and a summary (schema, channel, statistics,
    chunk indexes, metadata index).
    """
    p = Path(path)
    cols = _columns(recording)
    names = list(cols)
    n = cols["t"].size
    dt = _message_dtype(len(names))
    defn = "\n".join(f"float64 {k}" for k in names)
    with np.errstate(invalid="ignore", over="ignore"):
        log = np.clip(np.nan_to_num(np.round(cols["t"] * 1e9)), 0, 2**63 - 1).astype(np.uint64)
    header = _rec(0x01, _s("") + _s("fricq"))
    schema = _rec(0x03, struct.pack("<H", 1) + _s(MCAP_SCHEMA) + _s("ros2msg")
                  + struct.pack("<I", len(defn.encode())) + defn.encode())
    channel = _rec(0x04, struct.pack("<HH", 1, 1) + _s(MCAP_TOPIC) + _s("cdr") + _map({}))
    meta_items = {"kind": "recording", "topic": MCAP_TOPIC, "columns": ",".join(names),
                  "source": str(recording.source or "")}
    metadata = _rec(0x0C, _s("fricq") + _map(meta_items))
    chunk_indexes: list[bytes] = []
    with _atomic(p, inputs) as fh:
        fh.write(b"\x89MCAP0\r\n" + header + schema + channel)
        pos = fh.tell()
        meta_at = pos
        fh.write(metadata)
        pos = fh.tell()
        for start in range(0, n, _ROWS):
            stop = min(n, start + _ROWS)
            k = stop - start
            recs = np.zeros(k, dtype=dt)
            recs["op"] = 0x05
            recs["len"] = dt.itemsize - 9
            recs["chan"] = 1
            recs["seq"] = np.arange(start, stop, dtype=np.uint32)
            recs["log"] = log[start:stop]
            recs["pub"] = log[start:stop]
            recs["cdr"] = 0x00000100  # bytes 00 01 00 00: CDR, little endian
            recs["v"] = np.column_stack([cols[c][start:stop] for c in names])
            records = recs.tobytes()
            t0, t1 = int(log[start:stop].min()), int(log[start:stop].max())
            chunk_body = (struct.pack("<QQQI", t0, t1, len(records), 0) + _s("")
                          + struct.pack("<Q", len(records)) + records)
            chunk = _rec(0x06, chunk_body)
            fh.write(chunk)
            idx = np.empty(k, dtype=[("t", "<u8"), ("o", "<u8")])
            idx["t"] = log[start:stop]
            idx["o"] = np.arange(k, dtype=np.uint64) * dt.itemsize
            idx_rec = _rec(0x07, struct.pack("<HI", 1, idx.nbytes) + idx.tobytes())
            idx_at = pos + len(chunk)
            fh.write(idx_rec)
            chunk_indexes.append(_rec(0x08, struct.pack("<QQQQ", t0, t1, pos, len(chunk))
                                      + struct.pack("<I", 10) + struct.pack("<HQ", 1, idx_at)
                                      + struct.pack("<Q", len(idx_rec)) + _s("")
                                      + struct.pack("<QQ", len(records), len(records))))
            pos = idx_at + len(idx_rec)
        fh.write(_rec(0x0F, struct.pack("<I", 0)))  # data end, no CRC
        summary_at = fh.tell()
        t_min = int(log.min()) if n else 0
        t_max = int(log.max()) if n else 0
        stats = _rec(0x0B, struct.pack("<QHIIIIQQ", n, 1, 1, 0, 1, len(chunk_indexes), t_min,
                                       t_max) + struct.pack("<I", 10) + struct.pack("<HQ", 1, n))
        meta_index = _rec(0x0D, struct.pack("<QQ", meta_at, len(metadata)) + _s("fricq"))
        fh.write(schema + channel + stats + b"".join(chunk_indexes) + meta_index)
        fh.write(_rec(0x02, struct.pack("<QQI", summary_at, 0, 0)) + b"\x89MCAP0\r\n")


# ---------------------------------------------------------------- by extension


def write_parquet_file(recording: Recording, path: str | Path, *,
                       inputs: Iterable[str | Path] = ()) -> None:
    """Write `recording` as Parquet (:func:`fricq.io.parquet.write`), atomically and never
    over one of `inputs`: the one Parquet writer (``write_output``, ``fricq.io``).

    Raises
    ------
    InputError
        Without pyarrow (the ``parquet`` extra).
    """
    from fricq.io import parquet

    p = Path(path)
    parquet._pyarrow(str(p))
    with _atomic(p, inputs) as fh:
        parquet.write(recording, fh)  # type: ignore[arg-type]


def write_output(recording: Recording, path: str | Path, *,
                 inputs: Iterable[str | Path] = ()) -> str:
    """Write `recording` as CSV, Parquet or MCAP by the suffix of `path`; return the format.

    Raises
    ------
    UsageError
        If the suffix is none of ``.csv``, ``.parquet``/``.pq``, ``.mcap`` (a bad
        command-line value, exit 3).
    InputError
        If Parquet is asked for without pyarrow.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        write_csv_columns(recording, p, inputs=inputs)
        return "csv"
    if suffix in (".parquet", ".pq"):
        write_parquet_file(recording, p, inputs=inputs)
        return "parquet"
    if suffix == ".mcap":
        write_mcap(recording, p, inputs=inputs)
        return "mcap"
    msg = "output must end in .csv, .parquet or .mcap"
    raise UsageError(msg, source=str(p))


def fricq_mcap_meta(summary: Any, path: Path) -> dict[str, str] | None:
    """The ``fricq`` metadata of an MCAP file written by :func:`write_mcap`, or None."""
    if summary is None or not summary.metadata_indexes:
        return None
    idx = next((m for m in summary.metadata_indexes if m.name == "fricq"), None)
    if idx is None or idx.length > 1 << 20:
        return None
    with path.open("rb") as fh:
        fh.seek(idx.offset)
        raw = fh.read(idx.length)
    try:
        if raw[0] != 0x0C:
            return None
        p = 9
        (n,) = struct.unpack_from("<I", raw, p)
        p += 4 + n
        (size,) = struct.unpack_from("<I", raw, p)
        p += 4
        end = p + size
        out: dict[str, str] = {}
        while p < end:
            (k,) = struct.unpack_from("<I", raw, p)
            key = raw[p + 4 : p + 4 + k].decode()
            p += 4 + k
            (v,) = struct.unpack_from("<I", raw, p)
            out[key] = raw[p + 4 : p + 4 + v].decode()
            p += 4 + v
    except (struct.error, UnicodeDecodeError, IndexError):
        return None
    return out if out.get("kind") == "recording" else None
