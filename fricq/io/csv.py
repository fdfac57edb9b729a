"""CSV/TSV logs, plain or gzip/bz2/xz-compressed.

The first 64 KiB are probed for a byte-order mark, leading ``#`` comment lines, the
delimiter (tab, ``;``, ``,`` or white space) and a header row (the first non-comment row
with a non-numeric field). Plain files without comments after the preamble are parsed with
``pyarrow.csv`` (multi-threaded, only the mapped columns); everything else with the pandas
C parser (``comment="#"``).
"""

from __future__ import annotations

import bz2
import gzip
import lzma
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd

from fricq.errors import InputError
from fricq.io._assemble import assemble_table
from fricq.io._tables import column_values, table_specs, to_float
from fricq.io.inventory import Channel, LogInventory
from fricq.io.mapping import Mapping
from fricq.io.recording import Recording

__all__ = ["SUFFIXES", "inventory", "read", "sniff"]

#: File name endings read as delimited text (each also with .gz, .bz2, .xz).
SUFFIXES = (".csv", ".tsv", ".txt", ".dat")
_COMPRESSION: dict[str, Callable[..., Any]] = {
    ".gz": gzip.open,
    ".bz2": bz2.open,
    ".xz": lzma.open,
}
_PROBE_BYTES = 1 << 16
_DELIMITERS = ("\t", ";", ",")
_BOM = b"\xef\xbb\xbf"
_SCAN_BYTES = 1 << 20  # buffer of the comment scan
_BLOCK_BYTES = 1 << 20  # pyarrow block: the unit of its parallel parse
_RELEASE_BYTES = 8 << 20  # give freed arrow memory back after this much
#: Longest text line accepted [bytes]: thousands of columns fit; a longer "line" is not
#: a log row, and parsing it costs minutes and gigabytes (issue 18).
MAX_LINE_BYTES = 1 << 20
#: What a broken compressed stream raises, beside OSError and EOFError.
_STREAM_ERRORS = (OSError, EOFError, lzma.LZMAError, zlib.error)


@dataclass(frozen=True, slots=True)
class _Layout:
    """What the probe found at the top of a file."""

    skip: int  # lines before the first data row (comments, blanks, header)
    delimiter: str | None  # None: runs of white space
    names: list[str]
    header: bool
    bom: bool
    numeric: tuple[bool, ...]  # per column: the first data row holds a number there


@dataclass(frozen=True, slots=True)
class _Scan:
    """What one pass over the whole (decompressed) text found."""

    late_comments: bool  # a '#' after the preamble
    lines: int  # physical lines after the preamble (the last one may lack its newline)
    skipped: int  # of those, blank or '#'-comment lines (the parser skips them)
    quotes: bool  # a '"' after the preamble


def _compression(path: Path) -> str | None:
    suffix = path.suffix.lower()
    return suffix if suffix in _COMPRESSION else None


def sniff(path: Path) -> bool:
    """True when the name ends in a delimited-text suffix, maybe compressed."""
    name = path.name.lower()
    for comp in ("", *_COMPRESSION):
        if any(name.endswith(s + comp) for s in SUFFIXES):
            return True
    return False


def _open(path: Path) -> IO[bytes]:
    comp = _compression(path)
    return _COMPRESSION[comp](path, "rb") if comp else path.open("rb")


def _is_number(text: str) -> bool:
    try:
        float(text.strip().strip("\"'"))
    except ValueError:
        return False
    return True


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [f.strip().strip('"') for f in line.split(delimiter)]


def _pick_delimiter(lines: list[str]) -> str | None:
    """The delimiter with one positive count on most probed lines (a ragged row among them
    must not turn a CSV into one white-space column; the parser names that row later)."""
    for d in _DELIMITERS:
        counts = [line.count(d) for line in lines]
        common = max(set(counts), key=counts.count)
        if common > 0 and counts.count(common) * 4 >= len(counts) * 3:
            return d
    return None


def _probe(path: Path, source: str) -> _Layout:
    try:
        with _open(path) as fh:
            head = fh.read(_PROBE_BYTES)
    except _STREAM_ERRORS as err:
        msg = f"cannot read ({_stream_detail(err, path)})"
        raise InputError(msg, source=source) from err
    bom = head.startswith(_BOM)
    text = head[len(_BOM) if bom else 0 :].decode("utf-8", errors="replace")
    lines = text.splitlines()
    if len(head) == _PROBE_BYTES and lines:
        lines = lines[:-1]  # may be cut
    skip = 0
    while skip < len(lines) and (not lines[skip].strip() or lines[skip].lstrip().startswith("#")):
        skip += 1
    content = [ln for ln in lines[skip:] if ln.strip() and not ln.lstrip().startswith("#")]
    if not content:
        msg = "no data rows (only comments or blank lines)"
        raise InputError(msg, source=source)
    delimiter = _pick_delimiter(content[:20])
    first = _split(content[0], delimiter)
    header = not all(_is_number(f) for f in first)
    names = first if header else [str(k) for k in range(len(first))]
    data_row = _split(content[1], delimiter) if header and len(content) > 1 else first
    numeric = tuple(_is_number(f) for f in data_row)
    return _Layout(skip + header, delimiter, _unique(names), header, bom, numeric)


def _unique(names: list[str]) -> list[str]:
    out: list[str] = []
    for k, n in enumerate(names):
        n = n or f"column{k}"
        base, j = n, 1
        while n in out:
            n, j = f"{base}.{j}", j + 1
        out.append(n)
    return out


def _stream_detail(err: BaseException, path: Path) -> str:
    detail = " ".join(str(err).split()) or type(err).__name__
    if isinstance(err, zlib.error | EOFError | lzma.LZMAError) or _compression(path):
        return f"corrupt or truncated {(_compression(path) or '').lstrip('.')} stream: {detail}"
    return detail


def _scan(path: Path, layout: _Layout, source: str) -> _Scan:
    """One pass over the text after the preamble: late comments, quotes, line counts, and
    no line longer than :data:`MAX_LINE_BYTES` (else InputError naming the line).

    Read through one reused buffer, not ``mmap``: mapped file pages count in the resident
    set, so a mapped scan would raise the peak memory by the whole file size. Compressed
    files are decompressed once more for it (the price of refusing a runaway line before
    the parser tries to hold it).
    """
    size = max(_SCAN_BYTES, 2 * MAX_LINE_BYTES)
    buf = bytearray(size)
    late = quotes = False
    lines = skipped = 0
    skip = layout.skip
    carry = 0  # bytes of the current (unfinished) line before this buffer
    offset = 0  # file offset of buf[0]
    try:
        fh = _open(path) if _compression(path) else path.open("rb", buffering=0)
        with fh:
            while (n := _fill(fh, buf)) > 0:
                view = buf if n == size else buf[:n]
                start = 0
                while skip and start < n:  # pass the preamble lines
                    nl = view.find(b"\n", start)
                    if nl < 0:
                        start = n
                        break
                    start, skip = nl + 1, skip - 1
                if not skip:
                    body = view if start == 0 else view[start:]
                    late = late or b"#" in body
                    quotes = quotes or b'"' in body
                    carry = _check_lines(body, carry, offset + start, source)
                offset += n
        if quotes:  # only then can rows merge: count the lines for the row check
            lines, skipped = _count_lines(path, layout)
    except _STREAM_ERRORS as err:
        msg = f"cannot read ({_stream_detail(err, path)})"
        raise InputError(msg, source=source) from err
    return _Scan(late, lines, skipped, quotes)


def _count_lines(path: Path, layout: _Layout) -> tuple[int, int]:
    """Lines after the preamble, and how many of them are blank or ``#`` comments (the
    parser skips those). Vectorised: ``bytes.count`` runs at ~100 MB/s here."""
    lines = skipped = 0
    prev = 10  # byte before the current buffer: a newline at the start of the file
    with _open(path) as fh:
        while chunk := fh.read(_SCAN_BYTES):
            a = np.frombuffer(chunk, dtype=np.uint8)
            nl = a == 10
            starts = np.concatenate(([prev == 10], nl[:-1]))  # the first byte of a line
            at = np.flatnonzero(starts)
            first = a[at]
            second = np.concatenate((a[1:], [10]))[at]
            empty = (first == 10) | (first == 35) | ((first == 13) & (second == 10))
            body = np.arange(at.size) + lines >= layout.skip  # lines after the preamble
            skipped += int(np.count_nonzero(empty & body))
            lines += at.size
            prev = int(a[-1])
    return lines - layout.skip, skipped


def _fill(fh: Any, buf: bytearray) -> int:
    """Fill `buf` as far as the stream allows (compressed streams return short reads)."""
    view = memoryview(buf)
    n = 0
    while n < len(buf) and (k := fh.readinto(view[n:])):
        n += k
    return n


def _check_lines(body: bytes | bytearray, carry: int, at: int, source: str) -> int:
    """Raise if a line in `body` (which starts `carry` bytes into a line) is too long;
    return the length of the unfinished line at its end. Steps by whole windows
    (``rfind``), not line by line."""
    pos = 0
    n = len(body)
    while True:
        nl = body.rfind(b"\n", pos, pos + MAX_LINE_BYTES + 1 - carry)
        if nl < 0:
            if n - pos + carry > MAX_LINE_BYTES:
                line = _line_number(at + pos - carry, source)
                msg = (f"line {line} (from byte {at + pos - carry}) is longer than"
                       f" {MAX_LINE_BYTES >> 20} MiB: not a table row (a missing newline?)")
                raise InputError(msg, source=source)
            return n - pos + carry
        pos, carry = nl + 1, 0
        if pos >= n:
            return 0


def _line_number(offset: int, source: str) -> int:
    """1-based line number at byte `offset` of the (decompressed) text (error path only)."""
    path = Path(source)
    count = 0
    with _open(path) as fh:
        while offset > 0 and (chunk := fh.read(min(_SCAN_BYTES, offset))):
            count += chunk.count(b"\n")
            offset -= len(chunk)
    return count + 1


def _has_late_comments(path: Path, layout: _Layout) -> bool:
    """True when a ``#`` occurs after the preamble (then the C parser is needed)."""
    return _scan(path, layout, str(path)).late_comments


def _arrow_pool() -> Any:
    """mimalloc when pyarrow has it: it hands freed blocks back to the system on request."""
    import pyarrow as pa

    try:
        return pa.mimalloc_memory_pool()
    except NotImplementedError:  # pragma: no cover - builds without mimalloc
        return pa.default_memory_pool()


def _read_arrow(path: Path, layout: _Layout, usecols: list[str]) -> dict[str, Any]:
    """Read `usecols` with the multi-threaded ``pyarrow.csv.read_csv``, then copy out.

    Columns numeric in the first data row are parsed as float64 straight away. The parsed
    table is split into its record batches (one per block) and each batch is copied into
    preallocated numpy arrays and freed, the memory pool giving the freed blocks back as it
    goes: the peak stays near the parsed table plus the part of the result filled so far,
    instead of table plus result (or the whole-table conversion pandas does).
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    kinds = dict(zip(layout.names, layout.numeric, strict=False))
    floats = [c for c in usecols if kinds.get(c, False)]
    pool = _arrow_pool()
    table = pacsv.read_csv(
        path,
        read_options=pacsv.ReadOptions(
            skip_rows=layout.skip, column_names=layout.names, block_size=_BLOCK_BYTES
        ),
        parse_options=pacsv.ParseOptions(delimiter=layout.delimiter),
        convert_options=pacsv.ConvertOptions(
            include_columns=usecols, column_types={c: pa.float64() for c in floats}
        ),
        memory_pool=pool,
    )
    n = table.num_rows
    batches = table.to_batches()
    del table  # the batches now hold the only references to the parsed blocks
    batches.reverse()  # pop() from the end: first block first, each freed after its copy
    out = {c: np.empty(n) for c in floats}
    other: dict[str, list[Any]] = {c: [] for c in usecols if c not in out}
    row = freed = 0
    while batches:
        batch = batches.pop()
        m = batch.num_rows
        for name, arr in out.items():
            arr[row : row + m] = batch.column(name).to_numpy(zero_copy_only=False)
        for name, parts in other.items():
            parts.append(batch.column(name).to_pandas())
        row += m
        freed += batch.nbytes
        del batch
        if freed >= _RELEASE_BYTES:
            pool.release_unused()
            freed = 0
    pool.release_unused()
    result: dict[str, Any] = dict(out)
    for name, parts in other.items():
        result[name] = pd.concat(parts, ignore_index=True) if parts else pd.Series([], dtype=float)
    return result


def _read_pandas(path: Path, layout: _Layout, usecols: list[str] | None) -> pd.DataFrame:
    kwargs: dict[str, Any] = (
        {"sep": r"\s+"} if layout.delimiter is None else {"sep": layout.delimiter}
    )
    return pd.read_csv(
        path,
        header=None,
        names=layout.names,
        skiprows=layout.skip,  # physical lines: comments and blanks count here
        usecols=usecols,
        comment="#",
        encoding="utf-8-sig",
        compression="infer",
        skip_blank_lines=True,
        engine="c",
        **kwargs,
    )


def _arrow_invalid() -> type[Exception]:
    import pyarrow as pa

    return pa.ArrowInvalid  # type: ignore[no-any-return]


def _arrow_available() -> bool:
    try:
        import pyarrow.csv  # noqa: F401
    except ImportError:
        return False
    return True


def _load(path: Path, layout: _Layout, usecols: list[str] | None, source: str) -> dict[str, Any]:
    """Read `usecols` (all when None) into ``{name: values}``.

    Every row must be read: rows merged by an unbalanced quote are an error naming the
    line, not a silently shorter table.
    """
    cols = usecols if usecols is not None else layout.names
    scan = _scan(path, layout, source)
    fast = layout.delimiter is not None and _arrow_available() and not _compression(path)
    try:
        if fast and not scan.late_comments:
            try:
                data = _read_arrow(path, layout, cols)
                _check_rows(path, layout, scan, _rows(data), source)
                return data
            except _arrow_invalid():
                pass  # e.g. text in a numeric column: the C parser coerces and counts it
        # all columns: with `usecols` the C parser drops the extra fields of a ragged row
        # silently; without, it names the line
        df = _read_pandas(path, layout, None)
    except (ValueError, OverflowError, *_STREAM_ERRORS) as err:
        detail = _stream_detail(err, path) if isinstance(err, _STREAM_ERRORS) else " ".join(
            str(err).split())
        msg = f"cannot parse as delimited text ({detail[:300]})"
        raise InputError(msg, source=source) from err
    data = {c: df[c] for c in cols}
    _check_rows(path, layout, scan, len(df), source)
    return data


def _rows(data: dict[str, Any]) -> int:
    return len(next(iter(data.values()))) if data else 0


def _check_rows(path: Path, layout: _Layout, scan: _Scan, rows: int, source: str) -> None:
    """Raise when the parser returned fewer rows than the file has data lines."""
    expected = scan.lines - scan.skipped
    if rows >= expected or not scan.quotes:
        return  # without quotes no line can swallow another (blank-line counts may differ)
    line = _odd_quote_line(path, layout)
    where = f" (an unbalanced quote on line {line})" if line else ""
    msg = (f"{expected - rows} of {expected} data lines were merged into other rows{where};"
           " fix the quoting")
    raise InputError(msg, source=source)


def _odd_quote_line(path: Path, layout: _Layout) -> int | None:
    """1-based number of the first line after the preamble with an odd number of quotes
    (the slow search, run only to name the line of an error)."""
    with _open(path) as fh:
        for k, raw in enumerate(fh, start=1):
            if k > layout.skip and raw.count(b'"') % 2:
                return k
    return None


def _used(specs: dict[str, str], names: list[str]) -> list[str]:
    cols: list[str] = []
    for spec in specs.values():
        for c in [spec] if spec in names else [p.strip() for p in spec.split("+")]:
            if c not in cols:
                cols.append(c)
    return cols


def read(path: Path, mapping: Mapping | None) -> Recording:
    """Read a CSV/TSV log into a canonical recording.

    Parameters
    ----------
    path : Path
        The log (``.csv``, ``.tsv``, ``.txt``, ``.dat``, maybe ``.gz``/``.bz2``/``.xz``).
    mapping : Mapping or None
        Column names and units; None uses columns ``t, i, x[, theta, xdot, thetadot]``.

    Returns
    -------
    Recording
        SI units, time order.

    Raises
    ------
    InputError
        If the file holds no rows, a column is missing or not numeric, or the time stamps
        are not strictly monotonic.
    """
    source = str(path)
    mapping = mapping or Mapping()
    layout = _probe(path, source)
    specs = table_specs(mapping, layout.names, source=source)
    data = _load(path, layout, _used(specs, layout.names), source)
    n = len(next(iter(data.values())))
    if n == 0:
        msg = "no data rows"
        raise InputError(msg, source=source)
    arrays = {
        name: column_values(data.__getitem__, spec, layout.names, signal=name, source=source)
        for name, spec in specs.items()
    }
    meta: dict[str, Any] = {
        "format": "csv",
        "origins": {k: f"column {v!r}" for k, v in specs.items()},
        "notes": [],
    }
    if layout.bom:
        meta["notes"].append("UTF-8 byte-order mark skipped")
    del data  # the arrays are this reader's own: assembled in place
    t = arrays.pop("t")
    return assemble_table(t, arrays, mapping, source=source, meta=meta, owned=True)


def inventory(path: Path) -> LogInventory:
    """List the columns of a CSV log with type, count, and rate of the time column."""
    source = str(path)
    layout = _probe(path, source)
    data = _load(path, layout, None, source)
    try:
        rate, duration = _time_stats(data, layout.names, source)
    except UnicodeDecodeError as err:
        msg = f"a time column holds bytes that are not UTF-8 text ({err.reason})"
        raise InputError(msg, source=source) from err
    channels = []
    for name in layout.names:
        values = data[name]
        kind = str(values.dtype) if hasattr(values, "dtype") else type(values).__name__
        count = int(pd.Series(values).notna().sum())
        channels.append(Channel(name, kind, count, rate, duration))
    notes = ["UTF-8 byte-order mark"] if layout.bom else []
    if not layout.header:
        notes.append("no header row: columns are named by position 0, 1, ...")
    return LogInventory(source, "csv", tuple(channels), tuple(notes))


def _time_stats(data: dict[str, Any], names: list[str], source: str) -> tuple[float, float]:
    """Mean rate [Hz] and duration [s] of the first time-like column, NaN if none."""
    for cand in ("t", "time", "timestamp", "t_s"):
        if cand in names:
            try:
                t = to_float(data[cand], column=cand, time=True, source=source)
            except InputError:
                continue
            if (
                "date" in names
                and cand == "time"
                and not pd.api.types.is_numeric_dtype(data[cand])
            ):
                text = (
                    pd.Series(data["date"]).astype(str) + " " + pd.Series(data[cand]).astype(str)
                )
                t = to_float(text, column="date+time", time=True, source=source)
            t = t[np.isfinite(t)]
            if t.size > 1:
                duration = float(abs(t[-1] - t[0]))
                return (t.size - 1) / duration if duration > 0 else float("nan"), duration
    return float("nan"), float("nan")
