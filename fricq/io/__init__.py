"""Read the logs rigs already write into one canonical :class:`Recording`.

>>> rec = read_log("run3.csv")                          # columns t, i, x, theta
>>> rec = read_log("run3.bag", "run3-map.toml")          # TOPIC:FIELD mapping
>>> print(inspect_log("run3.bag").suggest_mapping())     # a mapping to start from

Each format is one module with ``sniff(path) -> bool``, ``read(path, mapping) ->
Recording`` and ``inventory(path) -> LogInventory``, registered in :data:`FORMATS`
(detection tries them in that order). See ``docs/ingest.md`` for the mapping contract.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

from fricq.errors import InputError
from fricq.io import csv, frqlog, jsonlog, mat, mcap, parquet, rosbag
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

#: Format name to reader module, in detection order (bags before plain MCAP, CSV last).
FORMATS: dict[str, ModuleType] = {
    "rosbag": rosbag,
    "mcap": mcap,
    "mat": mat,
    "parquet": parquet,
    "frqlog": frqlog,
    "json": jsonlog,
    "csv": csv,
}


def _existing(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        msg = "file not found"
        raise InputError(msg, source=str(p))
    if p.is_file() and p.stat().st_size == 0:
        msg = "file is empty (0 bytes)"
        raise InputError(msg, source=str(p))
    return p


def detect_format(path: str | Path) -> str:
    """Return the :data:`FORMATS` key that reads `path`.

    Raises
    ------
    InputError
        If the file is missing or empty, or no format recognises it.
    """
    p = _existing(path)
    for name, module in FORMATS.items():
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
    p = _existing(path)
    m = _mapping(mapping)
    if max_nonfinite_fraction is not None:
        m = (m or Mapping()).with_options(max_nonfinite_fraction=max_nonfinite_fraction)
    rec = FORMATS[detect_format(p)].read(p, m)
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
    p = _existing(path)
    return FORMATS[detect_format(p)].inventory(p)  # type: ignore[no-any-return]


def write_csv(recording: Recording, path: str | Path) -> None:
    """Write the canonical columns of `recording` as CSV (header ``t,i,x,...``).

    Floats are written with enough digits to read back exactly.
    """
    frame = recording.to_frame()
    frame.to_csv(Path(path), index=False, float_format=None)


def write_parquet(recording: Recording, path: str | Path) -> None:
    """Write `recording` as Parquet (the ``parquet`` extra); metadata as JSON."""
    parquet.write(recording, Path(path))


def write_recording(recording: Recording, path: str | Path) -> str:
    """Write `recording` as CSV or Parquet by the suffix of `path`; return the format.

    Raises
    ------
    InputError
        If the suffix is neither ``.csv`` nor ``.parquet``.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        write_csv(recording, p)
        return "csv"
    if suffix in (".parquet", ".pq"):
        write_parquet(recording, p)
        return "parquet"
    msg = "output must end in .csv or .parquet"
    raise InputError(msg, source=str(p))
