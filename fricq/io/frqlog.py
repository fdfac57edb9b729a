"""Tick logs of the real-time runner (``.frqlog``): the layout, and a reader into a Recording.

The runner (:mod:`fricq.rt`) appends one fixed-size record per controller tick; the file
survives a crash up to its last written block. Layout, all little-endian::

    {"frqlog": 1, "record_size": 128, "columns": [...], ...}\\n    one JSON header line
    record 0, record 1, ...                                       fixed-size binary records
    b"FRQLEND\\0" padded with zeros to one record                  only on a clean close
    {"frqlog_footer": 1, "stop_reason": ..., ...}\\n               one JSON footer line

The header lists every column with its struct code and unit, so a reader never depends on
this module's :data:`COLUMNS`; it also holds the rig, the controller, the compensator, the
driver's HELLO and the run configuration. A file without the end marker was not closed
(SIGKILL, power loss): its records are read up to the last complete one.

As an ingest format the log maps to the canonical recording with the *driver's sample
time* as ``t`` (not tick x period), the command sent as ``i``, and the state as read;
ticks without a fresh sample (flag ``STALE``) are left out, as their state is a repeat.
"""

from __future__ import annotations

import json
import math
import struct
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fricq.errors import DataWarning, InputError
from fricq.io._assemble import assemble_table
from fricq.io._tables import table_specs
from fricq.io.inventory import Channel, LogInventory
from fricq.io.mapping import Mapping
from fricq.io.recording import Recording

__all__ = [
    "COLUMNS",
    "END_MARKER",
    "FLAGS",
    "FLAG_LATE",
    "FLAG_NONFINITE",
    "FLAG_SATURATED",
    "FLAG_STALE",
    "FLAG_TRIPPED",
    "FLAG_ZEROING",
    "FORMAT_VERSION",
    "RECORD",
    "TickLog",
    "header_columns",
    "inventory",
    "read",
    "read_ticks",
    "sniff",
]

FORMAT_VERSION = 1

#: Record columns: name, struct code, unit, meaning. Times are integer nanoseconds.
COLUMNS: tuple[tuple[str, str, str, str], ...] = (
    ("tick", "I", "", "loop tick index"),
    ("flags", "H", "", "FLAG_* bits"),
    ("status", "H", "", "driver status bits (docs/protocol.md)"),
    ("t_deadline", "q", "ns", "slot deadline, runner clock since the first deadline"),
    ("t_wake", "q", "ns", "wake-up time, same clock"),
    ("t_sample", "q", "ns", "driver sample time since the first sample"),
    ("lateness", "q", "ns", "wake-up minus the nominal deadline (before any skip)"),
    ("compute", "i", "ns", "estimator + controller + compensator + safety, thread CPU time"),
    ("rtt", "i", "ns", "driver round trip; -1 when unknown"),
    ("seq_echo", "I", "", "sequence number of the command the sample answers"),
    ("drv_tick", "I", "", "driver sample counter"),
    ("enc_cart", "i", "count", "cart encoder"),
    ("enc_pend", "i", "count", "rod encoder"),
    ("x", "d", "m", "cart position as read"),
    ("theta", "d", "rad", "rod angle as read, 0 upright"),
    ("xdot", "d", "m/s", "estimated cart velocity"),
    ("thetadot", "d", "rad/s", "estimated rod velocity"),
    ("u_c", "d", "N", "state feedback -K X"),
    ("u_f", "d", "N", "compensator force"),
    ("i_cmd", "d", "A", "current command sent (after limit and safety)"),
    ("i_applied", "f", "A", "current the driver applied; NaN when unknown"),
    ("i_meas", "f", "A", "measured current; NaN when unknown"),
)

#: The binary record (packed, little-endian).
RECORD = struct.Struct("<" + "".join(c[1] for c in COLUMNS))

#: Written after the last record of a cleanly closed log, padded to one record.
END_MARKER = b"FRQLEND\x00"

FLAG_STALE = 1        # no fresh sample this tick: the last one is held
FLAG_LATE = 2         # slots were skipped before this tick (overrun)
FLAG_SATURATED = 4    # the command was clamped to the current limit
FLAG_TRIPPED = 8      # a safety stop forced the command to zero
FLAG_ZEROING = 16     # one of the zero-current ticks that end every run
FLAG_NONFINITE = 32   # the sample held NaN or inf

#: Flag names by bit, for reports.
FLAGS = {"stale": FLAG_STALE, "late": FLAG_LATE, "saturated": FLAG_SATURATED,
         "tripped": FLAG_TRIPPED, "zeroing": FLAG_ZEROING, "nonfinite": FLAG_NONFINITE}

_HEADER_KEY = b'{"frqlog":'
_MAX_HEADER = 1 << 22
_MAX_FOOTER = 1 << 20
_MAX_RECORD = 1 << 16  # bytes per record: far above the 128 of this version
_MAX_DEPTH = 64  # JSON nesting in header and footer (the writer uses 5)
#: Struct codes a column may have (plain numbers: no objects, strings or padding).
_CODES = frozenset("bBhHiIlLqQefd?")
#: Columns the reader itself needs.
_NEEDED = ("t_sample", "flags", "i_cmd")


def header_columns() -> list[dict[str, str]]:
    """The ``columns`` entry of a header: name, struct code, unit, description."""
    return [{"name": n, "type": c, "unit": u, "description": d} for n, c, u, d in COLUMNS]


@dataclass(frozen=True, slots=True, eq=False)
class TickLog:
    """A tick log as written: header, records, footer.

    Attributes
    ----------
    source : str
        The file.
    header : dict
        The JSON header (columns, rig, controller, compensator, driver, config).
    records : ndarray, structured, shape (n,)
        One row per tick, fields as in ``header["columns"]``.
    footer : dict or None
        The JSON footer (stop reason, statistics); None when the log was not closed.
    trailing_bytes : int
        Bytes after the last complete record of an unclosed log (a partial block).
    """

    source: str
    header: dict[str, Any]
    records: np.ndarray
    footer: dict[str, Any] | None
    trailing_bytes: int = 0

    @property
    def complete(self) -> bool:
        """True when the runner closed the log (it has its footer)."""
        return self.footer is not None


def sniff(path: Path) -> bool:
    """True for a ``.frqlog`` file or one starting with the tick-log header."""
    if not path.is_file():
        return False
    if path.suffix.lower() == ".frqlog":
        return True
    with path.open("rb") as fh:
        return fh.read(len(_HEADER_KEY)) == _HEADER_KEY


def _json(data: bytes, what: str, at: int, source: str) -> dict[str, Any]:
    """Parse a JSON object of the header or footer, nesting bounded; errors name the byte."""
    try:
        obj = json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as err:
        msg = f"tick-log {what} at byte {at + err.start} is not UTF-8 text"
        raise InputError(msg, source=source) from err
    except json.JSONDecodeError as err:
        msg = f"tick-log {what} is not valid JSON ({err.msg} at byte {at + err.pos})"
        raise InputError(msg, source=source) from err
    except RecursionError as err:
        msg = f"tick-log {what} at byte {at} is nested too deeply"
        raise InputError(msg, source=source) from err
    if not isinstance(obj, dict):
        msg = f"tick-log {what} at byte {at} is a JSON {type(obj).__name__}, not an object"
        raise InputError(msg, source=source)
    if _depth(obj) > _MAX_DEPTH:
        msg = f"tick-log {what} at byte {at} is nested deeper than {_MAX_DEPTH} levels"
        raise InputError(msg, source=source)
    return obj


def _depth(obj: Any) -> int:
    """Nesting depth of parsed JSON, without recursion."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        item, d = stack.pop()
        deepest = max(deepest, d)
        if deepest > _MAX_DEPTH:
            break
        if isinstance(item, dict):
            stack.extend((v, d + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, d + 1) for v in item)
    return deepest


def _dtype(header: dict[str, Any], source: str) -> np.dtype:
    try:
        columns = header["columns"]
        if not isinstance(columns, list) or not columns:
            msg = "'columns' must be a non-empty list"
            raise TypeError(msg)
        cols = []
        for c in columns:
            code = str(c["type"])
            if code not in _CODES:
                msg = f"column {c['name']!r} has type {code!r}"
                raise ValueError(msg)
            cols.append((str(c["name"]), "<" + code))
        dtype = np.dtype(cols)
        size = header["record_size"]
        if isinstance(size, bool) or not isinstance(size, int):
            msg = f"record_size {size!r} is not an integer"
            raise TypeError(msg)
    except (KeyError, TypeError, ValueError) as err:
        msg = f"tick-log header without a usable column list ({err})"
        raise InputError(msg, source=source) from err
    if not 0 < size <= _MAX_RECORD:
        msg = f"tick-log header: record_size {size} outside 1..{_MAX_RECORD} bytes"
        raise InputError(msg, source=source)
    if dtype.itemsize != size:
        msg = f"tick-log columns make {dtype.itemsize}-byte records, header says {size}"
        raise InputError(msg, source=source)
    names = dtype.names or ()
    missing = [n for n in _NEEDED if n not in names]
    if missing:
        msg = f"tick-log header has no column {missing[0]!r} (columns: {', '.join(names)})"
        raise InputError(msg, source=source)
    return dtype


def _header(fh: Any, source: str) -> tuple[dict[str, Any], int]:
    line = fh.readline(_MAX_HEADER)
    if not line.startswith(_HEADER_KEY) or not line.endswith(b"\n"):
        msg = "not a fricq tick log (no JSON header line starting with {\"frqlog\":)"
        raise InputError(msg, source=source)
    header = _json(line, "header", 0, source)
    if header.get("frqlog") != FORMAT_VERSION:
        msg = f"tick-log version {header.get('frqlog')!r} (this fricq reads {FORMAT_VERSION})"
        raise InputError(msg, source=source)
    return header, len(line)


def _footer(fh: Any, start: int, size: int, rec: int, source: str
            ) -> tuple[dict[str, Any] | None, int]:
    """The footer and the byte length of the record area (before the end marker)."""
    tail_start = max(start, size - _MAX_FOOTER - rec)
    fh.seek(tail_start)
    tail = fh.read()
    pos = tail.rfind(END_MARKER)
    while pos >= 0:
        at = tail_start + pos
        if (at - start) % rec == 0 and tail[pos:pos + rec] == END_MARKER.ljust(rec, b"\0"):
            footer = _json(tail[pos + rec:], "footer", at + rec, source)
            return footer, at - start
        if tail[pos:pos + rec] == END_MARKER.ljust(rec, b"\0"):
            msg = (f"tick-log end marker at byte {at} is not on a record boundary: records"
                   f" before it were cut or duplicated ({(at - start) % rec} bytes over)")
            raise InputError(msg, source=source)
        pos = tail.rfind(END_MARKER, 0, pos)
    return None, size - start


def read_ticks(path: str | Path) -> TickLog:
    """Read a tick log's header, records and footer.

    Parameters
    ----------
    path : str or Path
        A ``.frqlog`` file, closed or not (after a crash: up to the last full record).

    Returns
    -------
    TickLog

    Raises
    ------
    InputError
        If the file is missing, is not a tick log, or its header is unusable.
    """
    p = Path(path)
    source = str(p)
    try:
        fh = p.open("rb")
    except OSError as err:
        msg = f"cannot read ({err.strerror})"
        raise InputError(msg, source=source) from err
    with fh:
        header, start = _header(fh, source)
        dtype = _dtype(header, source)
        size = p.stat().st_size
        footer, area = _footer(fh, start, size, dtype.itemsize, source)
        n = area // dtype.itemsize
        records = np.fromfile(p, dtype=dtype, count=n, offset=start) if n else np.zeros(0, dtype)
    return TickLog(source=source, header=header, records=records, footer=footer,
                   trailing_bytes=0 if footer is not None else area - n * dtype.itemsize)


def _has_rod(header: dict[str, Any]) -> bool:
    """False only when the header's rig says the rod mass is 0 (a plain axis)."""
    rig = header.get("rig")
    inner = rig.get("rig") if isinstance(rig, dict) else None
    m = inner.get("m", 1.0) if isinstance(inner, dict) else 1.0
    if isinstance(m, bool) or not isinstance(m, int | float):
        return True
    return float(m) > 0.0


def _fresh_rows(rec: np.ndarray) -> np.ndarray:
    """Ticks with a new sample: not stale, and a sample time later than all before."""
    keep = (rec["flags"] & FLAG_STALE) == 0
    ts = rec["t_sample"]
    if ts.size:
        running = np.maximum.accumulate(np.where(keep, ts, np.iinfo(np.int64).min))
        keep[1:] &= ts[1:] > running[:-1]
    return keep


def read(path: Path, mapping: Mapping | None) -> Recording:
    """Read a tick log into a canonical recording.

    Parameters
    ----------
    path : Path
        The ``.frqlog`` file.
    mapping : Mapping or None
        None maps ``t`` to the sample time [s], ``i`` to the command sent, and ``x,
        theta, xdot, thetadot`` to the state as read; a mapping may name any record
        column instead (e.g. ``i = "i_applied"``).

    Returns
    -------
    Recording
        SI units; ``meta`` carries the header and footer of the log.

    Raises
    ------
    InputError
        Unreadable log, fewer than two fresh samples, bad time stamps.
    """
    log = read_ticks(path)
    source = log.source
    fresh = _fresh_rows(log.records)
    rec = log.records[fresh]
    behind = int(np.count_nonzero(~fresh & ((log.records["flags"] & FLAG_STALE) == 0)))
    if behind:  # not flagged stale, yet no later sample time: a damaged record area
        first = int(log.records["tick"][np.argmax(~fresh & ((log.records["flags"]
                                                                & FLAG_STALE) == 0))])
        msg = (f"{source}: dropped {behind} of {log.records.size} ticks whose sample time"
               f" is not after the ones before (the first: tick {first})")
        warnings.warn(msg, DataWarning, stacklevel=3)
    has_rod = _has_rod(log.header)
    columns: dict[str, np.ndarray] = {
        name: rec[name].astype(np.float64) for name in rec.dtype.names or ()
        if name not in ("theta", "thetadot") or has_rod}
    columns["t"] = rec["t_sample"] / 1e9  # correctly rounded seconds
    columns["i"] = columns["i_cmd"]
    specs = table_specs(mapping, list(columns), source=source)
    notes = []
    if not log.complete:
        notes.append("the log has no footer (the run did not end cleanly); read up to its "
                     "last complete record")
    meta: dict[str, Any] = {
        "format": "frqlog",
        "origins": {k: f"column {v!r}" for k, v in specs.items()},
        "notes": notes,
        "header": log.header,
        "footer": log.footer,
        "stale_ticks": int(log.records.size - rec.size),
    }
    if isinstance(log.header.get("truth"), dict):
        meta["truth"] = log.header["truth"]
    arrays = {k: columns[spec] for k, spec in specs.items() if k != "t"}
    return assemble_table(columns[specs["t"]], arrays, mapping or Mapping(), source=source,
                          meta=meta, row_name="tick")


def inventory(path: Path) -> LogInventory:
    """List the record columns of a tick log with count, rate and duration."""
    log = read_ticks(path)
    rec = log.records
    duration = rate = math.nan
    if rec.size > 1:
        duration = float(rec["t_sample"][-1] - rec["t_sample"][0]) * 1e-9
        rate = (rec.size - 1) / duration if duration > 0 else math.nan
    units = {str(c["name"]): str(c.get("unit", "")) for c in log.header["columns"]}
    channels = tuple(
        Channel(name, f"{rec.dtype[name]} [{units.get(name) or '-'}]", int(rec.size), rate,
                duration)
        for name in rec.dtype.names or ())
    if log.footer is not None:
        notes = (f"stop reason: {log.footer.get('stop_reason')}",)
    else:
        notes = ("no footer: the run did not end cleanly",)
    return LogInventory(str(path), "frqlog", channels, notes)
