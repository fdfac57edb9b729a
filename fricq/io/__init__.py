"""Read the logs rigs already write into one canonical :class:`Recording`.

>>> rec = read_log("run3.csv")                          # columns t, i, x, theta
>>> rec = read_log("run3.bag", "run3-map.toml")          # TOPIC:FIELD mapping
>>> print(inspect_log("run3.bag").suggest_mapping())     # a mapping to start from

Each format is one module with ``sniff(path) -> bool``, ``read(path, mapping) ->
Recording`` and ``inventory(path) -> LogInventory``, registered in :data:`FORMATS`
(detection tries them in that order). See ``docs/ingest.md`` for the mapping contract.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypeVar

from fricq._files import existing_log
from fricq.errors import FricqError, InputError
from fricq.io._bulk_write import write_csv_columns, write_output, write_parquet_file
from fricq.io.inventory import Channel, LogInventory
from fricq.io.mapping import Mapping, load_mapping, parse_mapping
from fricq.io.recording import SIGNALS, Recording, check_recording

__all__ = [
    "FORMATS",
    "SIGNALS",
    "Channel",
    "LogInventory",
    "Mapping",
    "Recording",
    "check_recording",
    "detect_format",
    "inspect_log",
    "load_mapping",
    "parse_mapping",
    "read_log",
    "write_csv",
    "write_parquet",
    "write_recording",
]

if TYPE_CHECKING:
    from fricq.io import csv, frqlog, jsonlog, mat, mcap, parquet, rosbag  # noqa: F401

#: Format name to reader module name, in detection order (bags before plain MCAP, CSV last).
_FORMAT_MODULES: dict[str, str] = {
    "rosbag": "rosbag",
    "mcap": "mcap",
    "mat": "mat",
    "parquet": "parquet",
    "frqlog": "frqlog",
    "json": "jsonlog",
    "csv": "csv",
}
_FORMATS: dict[str, ModuleType] = {}


def _formats() -> dict[str, ModuleType]:
    """Format name to reader module (:data:`FORMATS`), imported on first use.

    The readers pull in pandas, pyarrow, rosbags, mcap, scipy: a command that only writes
    (``fricq simulate``) starts without them.
    """
    if not _FORMATS:
        _FORMATS.update({k: importlib.import_module(f"fricq.io.{m}")
                         for k, m in _FORMAT_MODULES.items()})
    return _FORMATS


def __getattr__(name: str) -> Any:
    # PEP 562: ``FORMATS`` and the reader modules (``fricq.io.csv`` ...) load on first use.
    if name == "FORMATS":
        return _formats()
    if name in _FORMAT_MODULES.values():
        return importlib.import_module(f"fricq.io.{name}")
    msg = f"module 'fricq.io' has no attribute {name!r}"
    raise AttributeError(msg)


_T = TypeVar("_T")

#: Formats whose third-party parsers may fail on corrupt data with their own exception
#: types; those are reported as an unreadable file (a backstop: the readers name most
#: problems themselves, with the chunk or record).
_THIRD_PARTY = ("rosbag", "mcap", "parquet")


def _guarded(fmt: str, source: str, call: Callable[[], _T]) -> _T:
    """Run a reader; for third-party formats turn a parser's own exception into InputError."""
    if fmt not in _THIRD_PARTY:
        return call()
    try:
        return call()
    except (FricqError, KeyboardInterrupt):
        raise
    except MemoryError as err:
        msg = f"cannot read as {fmt}: a size in the file asks for more memory than exists"
        raise InputError(msg, source=source) from err
    except Exception as err:  # noqa: BLE001 - corrupt data in a third-party parser
        detail = " ".join(str(err).split())[:300]
        msg = f"cannot read as {fmt} (corrupt or truncated: {type(err).__name__}: {detail})"
        raise InputError(msg, source=source) from err


def detect_format(path: str | Path) -> str:
    """Return the :data:`FORMATS` key that reads `path`.

    Raises
    ------
    InputError
        If the file is missing or empty, or no format recognises it.
    """
    p = existing_log(path)
    formats = _formats()
    if p.is_dir() and not formats["rosbag"].sniff(p):  # not a CSV, JSON or .mat by its name
        msg = "a folder, not a log file (nor a ROS 2 bag folder: no metadata.yaml or .db3)"
        raise InputError(msg, source=str(p))
    for name, module in formats.items():
        if module.sniff(p):
            return name
    msg = (
        "unknown log format (expected .csv/.tsv[.gz|.bz2|.xz], .mat, .bag, .db3, .mcap,"
        " .parquet, .json or a ROS 2 bag folder)"
    )
    raise InputError(msg, source=str(p))


def _mapping(mapping: Mapping | str | Path | None) -> Mapping | None:
    if mapping is None or isinstance(mapping, Mapping):
        return mapping
    return load_mapping(mapping)


def read_log(
    path: str | Path,
    mapping: Mapping | str | Path | None = None,
    *,
    min_samples: int = 2,
    max_nonfinite_fraction: float | None = None,
) -> Recording:
    """Read any supported log into a canonical recording.

    Parameters
    ----------
    path : str or Path
        Log file or ROS 2 bag folder; never modified.
    mapping : Mapping, str, Path or None
        A mapping or a TOML mapping file. None: tables use columns named
        ``t, i, x[, theta, xdot, thetadot]``; bags and MCAP need a mapping.
    min_samples : int
        Fewest samples the caller's method needs.
    max_nonfinite_fraction : float, optional
        Overrides the mapping's limit on NaN/inf rows (default 0.05).

    Returns
    -------
    Recording
        SI units, strictly increasing ``t`` [s] as the log gives it (start in
        ``meta["t0"]``), theta = 0 upright in (-pi, pi] or None.

    Raises
    ------
    InputError
        For every unusable log (the message names the file and the problem).
    RigError
        For a bad mapping file key or value.
    """
    p = existing_log(path)
    m = _mapping(mapping)
    if max_nonfinite_fraction is not None:
        m = (m or Mapping()).with_options(max_nonfinite_fraction=max_nonfinite_fraction)
    fmt = detect_format(p)
    rec: Recording = _guarded(fmt, str(p), lambda: _formats()[fmt].read(p, m))
    return check_recording(rec, min_samples=min_samples)


def inspect_log(path: str | Path) -> LogInventory:
    """List what a log holds (columns or topics, types, counts, rates, durations).

    Parameters
    ----------
    path : str or Path
        Log file or ROS 2 bag folder.

    Returns
    -------
    LogInventory
        With :meth:`LogInventory.suggest_mapping` for a mapping file to start from.
    """
    p = existing_log(path)
    fmt = detect_format(p)
    inv: LogInventory = _guarded(fmt, str(p), lambda: _formats()[fmt].inventory(p))
    return inv


def write_csv(recording: Recording, path: str | Path) -> None:
    """Write the canonical columns of `recording` as CSV (header ``t,i,x,...``).

    Every float in its shortest form that reads back exactly (columnar; pyarrow when
    installed). The file is written next to `path` and renamed into place (never half a
    file), never over the file the recording came from (:mod:`fricq.outputs`).
    """
    write_csv_columns(recording, path, inputs=_sources(recording))


def write_parquet(recording: Recording, path: str | Path) -> None:
    """Write `recording` as Parquet (the ``parquet`` extra); metadata as JSON. Atomic and
    never over the recording's source, as :func:`write_csv`."""
    write_parquet_file(recording, path, inputs=_sources(recording))


def _sources(recording: Recording) -> tuple[Any, ...]:
    src = Path(recording.source)
    if src.is_dir():
        return tuple(f for f in src.rglob("*") if f.is_file())
    return (src,) if src.is_file() else ()


def write_recording(recording: Recording, path: str | Path) -> str:
    """Write `recording` as CSV, Parquet or MCAP by the suffix of `path`; return the format.

    Atomic, and never over the file the recording came from (:mod:`fricq.outputs`).

    Raises
    ------
    UsageError
        If the suffix is none of ``.csv``, ``.parquet``/``.pq``, ``.mcap``.
    OutputError
        If `path` is an input, or cannot be written.
    """
    return write_output(recording, path, inputs=_sources(recording))
