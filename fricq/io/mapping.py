"""The mapping file: which source column, variable or bag field feeds each canonical signal.

A mapping is a small TOML file with three tables (see ``docs/ingest.md``)::

    [signals]        # canonical name = source
    t = "time"                            # a column or .mat variable
    i = "/cart/current:data"              # TOPIC:FIELD for bags/MCAP
    x = "/cart/joint_states:position[0]"  # dotted fields and [index] allowed
    [units]
    x = "mm"
    [options]
    time = "header"
    theta_zero = "upright"

Every key is checked when the file loads; an unknown table, key, signal or unit raises a
:class:`~fricq.errors.RigError` naming the key.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from fricq._files import read_toml_file
from fricq.errors import RigError
from fricq.io.recording import SIGNALS
from fricq.units import UNITS

__all__ = [
    "DEFAULT_GAP_FACTOR",
    "DEFAULT_MAX_NONFINITE_FRACTION",
    "FieldPath",
    "Mapping",
    "format_field_path",
    "load_mapping",
    "parse_field_path",
    "parse_mapping",
    "split_topic_field",
]

#: A gap is an interval longer than this many median sample intervals.
DEFAULT_GAP_FACTOR = 5.0
#: Above this fraction of non-finite rows a log is refused.
DEFAULT_MAX_NONFINITE_FRACTION = 0.05

#: A parsed field path: names (attributes, keys) and integer indices, in order.
FieldPath = tuple[str | int, ...]

_TIME_MODES = ("auto", "header", "log")
_THETA_ZEROS = ("upright", "hanging")
_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
_SEGMENT_RE = re.compile(rf"({_NAME})((?:\[-?\d+\])*)")
_INDEX_RE = re.compile(r"\[(-?\d+)\]")
_PER_SIGNAL = ("scale", "offset", "sign")
_MAX_MAPPING_BYTES = 1 << 20


def parse_field_path(text: str) -> FieldPath:
    """Parse a dotted field path with ``[index]`` parts, e.g. ``pose.position[0].x``.

    Parameters
    ----------
    text : str
        The field part of a ``TOPIC:FIELD`` source (or a .mat variable path).

    Returns
    -------
    tuple of str and int
        Names and indices in access order: ``("pose", "position", 0, "x")``.

    Raises
    ------
    ValueError
        If `text` is not a valid path.
    """
    parts: list[str | int] = []
    for segment in text.split("."):
        m = _SEGMENT_RE.fullmatch(segment)
        if m is None:
            msg = f"bad field path {text!r} (expected name[.name][index], e.g. position[0])"
            raise ValueError(msg)
        parts.append(m.group(1))
        parts.extend(int(k) for k in _INDEX_RE.findall(m.group(2)))
    return tuple(parts)


def format_field_path(path: FieldPath) -> str:
    """Return the text of a parsed field path (the inverse of :func:`parse_field_path`)."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else part
    return out


def split_topic_field(spec: str) -> tuple[str, FieldPath]:
    """Split a ``TOPIC:FIELD`` source into the topic and the parsed field path.

    ROS topic names cannot hold ``:``, so the first colon separates the two.

    Raises
    ------
    ValueError
        If there is no colon, the topic is empty or the field path is invalid.
    """
    topic, sep, fld = spec.partition(":")
    if not sep or not topic or not fld:
        msg = f"expected TOPIC:FIELD, got {spec!r} (e.g. /cart/joint_states:position[0])"
        raise ValueError(msg)
    return topic, parse_field_path(fld)


@dataclass(frozen=True, slots=True)
class Mapping:
    """How a log's columns, variables or topics become the canonical signals.

    Attributes
    ----------
    signals : dict of str to str
        Canonical name (``t``, ``i``, ``x``, ``theta``, ``xdot``, ``thetadot``, ``x_ref``,
        ``enable``: the drive switched on, a boolean or 0 / 1) to source: a
        column or variable name, ``"date+time"`` (columns joined into a date-time), or
        ``TOPIC:FIELD`` for bags and MCAP. Unlisted signals default to their own name in
        tables.
    units : dict of str to str
        Source unit per canonical signal (see :data:`fricq.units.UNITS`); SI by default.
    time : str
        Bag time base: ``"auto"`` (header stamps when every mapped topic has non-zero
        ones, else log time), ``"header"`` or ``"log"``.
    theta_zero : str
        Where the source's theta is zero: ``"upright"`` or ``"hanging"``.
    scale, offset, sign : dict of str to float
        Per-signal ``value = sign * scale * to_si(raw) + offset`` (offset in SI units).
    resolution : dict of str to float
        SI units per encoder count for signals in ``counts`` [m or rad].
    wrap : dict of str to float
        Per-signal ``<signal>_wrap = 65536``: a raw value at or above half of it is an
        unsigned register holding a negative number and reads as ``raw - wrap`` (two's
        complement, before the unit; e.g. a Dynamixel's 16-bit present PWM).
    gap_factor : float
        An interval longer than this many median intervals is a gap.
    max_nonfinite_fraction : float
        Largest fraction of NaN/inf rows that are dropped rather than refused.
    source : str or None
        File the mapping came from, used in messages.
    """

    signals: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    time: str = "auto"
    theta_zero: str = "upright"
    scale: dict[str, float] = field(default_factory=dict)
    offset: dict[str, float] = field(default_factory=dict)
    sign: dict[str, float] = field(default_factory=dict)
    resolution: dict[str, float] = field(default_factory=dict)
    wrap: dict[str, float] = field(default_factory=dict)
    gap_factor: float = DEFAULT_GAP_FACTOR
    max_nonfinite_fraction: float = DEFAULT_MAX_NONFINITE_FRACTION
    source: str | None = None

    def unit(self, signal: str) -> str:
        """Return the source unit of `signal` (its SI unit when unmapped)."""
        return self.units.get(signal) or next(iter(UNITS[signal]))

    def with_options(self, **changes: Any) -> Mapping:
        """Return a copy with some fields changed (validated like a file)."""
        out = replace(self, **changes)
        _check_numbers(out)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Return the mapping as plain dicts, in the file's table layout."""
        options: dict[str, Any] = {"time": self.time, "theta_zero": self.theta_zero}
        for kind in _PER_SIGNAL:
            options.update({f"{k}_{kind}": v for k, v in getattr(self, kind).items()})
        options.update({f"{k}_resolution": v for k, v in self.resolution.items()})
        options.update({f"{k}_wrap": v for k, v in self.wrap.items()})
        options["gap_factor"] = self.gap_factor
        options["max_nonfinite_fraction"] = self.max_nonfinite_fraction
        return {"signals": dict(self.signals), "units": dict(self.units), "options": options}


def load_mapping(path: str | Path) -> Mapping:
    """Read and validate a TOML mapping file.

    Parameters
    ----------
    path : str or Path
        The mapping file.

    Returns
    -------
    Mapping
        The validated mapping.

    Raises
    ------
    RigError
        If the file is missing, is not TOML, or has an unknown table, key, signal or unit.
    """
    p = Path(path)
    data = read_toml_file(p, "mapping", max_bytes=_MAX_MAPPING_BYTES)
    return parse_mapping(data, source=str(p))


def parse_mapping(data: dict[str, Any], *, source: str | None = None) -> Mapping:
    """Validate mapping tables already parsed from TOML (see :func:`load_mapping`)."""
    for table in data:
        if table not in ("signals", "units", "options"):
            msg = f"unknown table [{table}] (known: signals, units, options)"
            raise RigError(msg, key=table, source=source)
    signals = _table(data, "signals", source)
    units = _table(data, "units", source)
    for name, value in signals.items():
        _check_signal(name, "signals", source)
        if not isinstance(value, str) or not value.strip():
            msg_0 = "must be a non-empty string"
            raise RigError(msg_0, key=f"signals.{name}", source=source)
        if ":" in value:
            try:
                split_topic_field(value)
            except ValueError as err:
                raise RigError(str(err), key=f"signals.{name}", source=source) from None
    for name, unit in units.items():
        _check_signal(name, "units", source)
        if not isinstance(unit, str) or unit not in UNITS[name]:
            known = " | ".join(UNITS[name])
            msg = f"unknown unit {unit!r} for {name} (known: {known})"
            raise RigError(msg, key=f"units.{name}", source=source)
    fields = _parse_options(_table(data, "options", source), source)
    mapping = Mapping(signals=dict(signals), units=dict(units), source=source, **fields)
    for name, unit in units.items():
        if UNITS[name][unit] is None and name not in mapping.resolution:
            msg = f"unit 'counts' needs {name}_resolution [SI units per count] in [options]"
            raise RigError(msg, key=f"units.{name}", source=source)
    _check_numbers(mapping)
    for name in mapping.resolution:  # a key that would be ignored is refused
        if name not in units or UNITS[name][units[name]] is not None:
            msg = f"used only with units.{name} = 'counts' (would be ignored)"
            raise RigError(msg, key=f"options.{name}_resolution", source=source)
    return mapping


def _table(data: dict[str, Any], name: str, source: str | None) -> dict[str, Any]:
    table = data.get(name, {})
    if not isinstance(table, dict):
        msg = "must be a table"
        raise RigError(msg, key=name, source=source)
    return table


def _check_signal(name: str, table: str, source: str | None) -> None:
    if name not in SIGNALS:
        msg = f"unknown signal {name!r} (known: {', '.join(SIGNALS)})"
        raise RigError(msg, key=f"{table}.{name}", source=source)


def _parse_options(options: dict[str, Any], source: str | None) -> dict[str, Any]:
    out: dict[str, Any] = {k: {} for k in (*_PER_SIGNAL, "resolution", "wrap")}
    for key, value in options.items():
        where = f"options.{key}"
        if key in ("time", "theta_zero"):
            allowed = _TIME_MODES if key == "time" else _THETA_ZEROS
            if value not in allowed:
                msg = f"must be one of {', '.join(allowed)} (got {value!r})"
                raise RigError(msg, key=where, source=source)
            out[key] = value
            continue
        signal, _, kind = key.rpartition("_")
        if key in ("gap_factor", "max_nonfinite_fraction"):
            out[key] = _number(value, where, source)
        elif (kind in (*_PER_SIGNAL, "resolution", "wrap") and signal in SIGNALS
              and signal != "enable"):  # a switch has no scale, offset or register
            out[kind][signal] = _number(value, where, source)
        else:
            msg = (
                "unknown option (known: time, theta_zero, gap_factor, max_nonfinite_fraction,"
                " <signal>_scale|_offset|_sign|_resolution|_wrap)"
            )
            raise RigError(msg, key=where, source=source)
    return out


def _number(value: Any, key: str, source: str | None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        msg = f"must be a finite number (got {value!r})"
        raise RigError(msg, key=key, source=source)
    return float(value)


def _check_numbers(m: Mapping) -> None:
    for signal, k in m.scale.items():
        if not k > 0:
            msg = "must be > 0 (a factor; flip a signal with <signal>_sign = -1)"
            raise RigError(msg, key=f"options.{signal}_scale", source=m.source)
    if "t" in m.sign:
        msg = "time cannot be negated (newest-first logs are reversed by themselves)"
        raise RigError(msg, key="options.t_sign", source=m.source)
    for signal, s in m.sign.items():
        if s not in (1.0, -1.0):
            msg = "must be 1 or -1"
            raise RigError(msg, key=f"options.{signal}_sign", source=m.source)
    for signal, r in m.resolution.items():
        if not r > 0:
            msg = "must be positive [SI units per count]"
            raise RigError(msg, key=f"options.{signal}_resolution", source=m.source)
    for signal, w in m.wrap.items():
        if not (w >= 2 and float(w).is_integer()):
            msg = "must be an integer >= 2 (the register's range, e.g. 65536)"
            raise RigError(msg, key=f"options.{signal}_wrap", source=m.source)
    if not m.gap_factor > 1:
        msg_0 = "must be > 1"
        raise RigError(msg_0, key="options.gap_factor", source=m.source)
    if not 0 <= m.max_nonfinite_fraction <= 1:
        msg = "must be in [0, 1]"
        raise RigError(msg, key="options.max_nonfinite_fraction", source=m.source)
