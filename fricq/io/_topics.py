"""Shared by the bag and MCAP readers: pick fields out of messages, choose the time base.

A reader resolves the ``TOPIC:FIELD`` sources of a mapping with :func:`wanted_fields`, feeds
every message of the wanted topics to a :class:`TopicBuffer` and hands the buffers to
:func:`buffers_to_series`, which chooses header or log time and returns one
:class:`~fricq.io._merge.Series` per canonical signal.
"""

from __future__ import annotations

import operator
import warnings
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import DataWarning, InputError, RigError
from fricq.io._merge import Series
from fricq.io.mapping import FieldPath, Mapping, format_field_path, split_topic_field

__all__ = [
    "TopicBuffer",
    "buffers_to_series",
    "group_by_topic",
    "make_getter",
    "missing_topics",
    "wanted_fields",
]

#: Signals a bag mapping must name; the others are optional.
_REQUIRED = ("i", "x")
_NUMBER = (int, float, np.number, bool, np.bool_)

Getter = Callable[[Any], Any]


def wanted_fields(
    mapping: Mapping | None, *, source: str, hint: str
) -> dict[str, tuple[str, FieldPath]]:
    """Resolve the mapping's sources into ``{signal: (topic, field path)}``.

    Raises
    ------
    InputError
        If there is no mapping (a bag has no default column names); `hint` says how to get
        one.
    RigError
        If a source is not ``TOPIC:FIELD``, ``t`` is mapped, or ``i``/``x`` is missing.
    """
    if mapping is None or not mapping.signals:
        msg = f"a mapping is needed to read this log (--map FILE); {hint}"
        raise InputError(msg, source=source)
    out: dict[str, tuple[str, FieldPath]] = {}
    for name, spec in mapping.signals.items():
        if name == "t":
            msg = "time comes from the message stamps here; set [options] time instead"
            raise RigError(msg, key="signals.t", source=mapping.source)
        try:
            out[name] = split_topic_field(spec)
        except ValueError as err:
            raise RigError(str(err), key=f"signals.{name}", source=mapping.source) from None
    for name in _REQUIRED:
        if name not in out:
            msg = "missing: give TOPIC:FIELD for it (see fricq inspect LOG)"
            raise RigError(msg, key=f"signals.{name}", source=mapping.source)
    return out


def make_getter(path: FieldPath, *, items: bool) -> Getter:
    """Return a function reading `path` out of a message.

    Parameters
    ----------
    path : tuple of str and int
        Parsed field path.
    items : bool
        True for dict-like messages (JSON): names are keys; False for objects (ROS):
        names are attributes.
    """
    steps: list[Getter] = []
    names: list[str] = []
    for part in path:
        if isinstance(part, str) and not items:
            names.append(part)
            continue
        if names:
            steps.append(operator.attrgetter(".".join(names)))
            names = []
        steps.append(operator.itemgetter(part))
    if names:
        steps.append(operator.attrgetter(".".join(names)))
    if len(steps) == 1:
        return steps[0]

    def get(msg: Any) -> Any:
        for step in steps:
            msg = step(msg)
        return msg

    return get


def _children(obj: Any) -> str:
    if isinstance(obj, dict):
        return ", ".join(map(str, obj)) or "none"
    fields = getattr(obj, "__dataclass_fields__", None)
    if fields is not None:
        return ", ".join(k for k in fields if not k.startswith("__")) or "none"
    if hasattr(obj, "__len__"):
        return f"a sequence of {len(obj)}"
    return type(obj).__name__


def _explain(msg: Any, path: FieldPath, topic: str, *, items: bool) -> str:
    """Say which part of `path` does not exist in `msg`, listing what does."""
    obj = msg
    for k, part in enumerate(path):
        try:
            obj = obj[part] if (items or isinstance(part, int)) else getattr(obj, part)
        except (AttributeError, KeyError, IndexError, TypeError):
            where = format_field_path(path[:k]) or "message"
            return (
                f"field {format_field_path(path)!r} missing on {topic}: {where} has no"
                f" {part!r} (has: {_children(obj)})"
            )
    return f"field {format_field_path(path)!r} on {topic} is not a number (it is {_children(obj)})"


def _ok(get: Getter, msg: Any) -> bool:
    """True when `get` reads a number out of `msg`."""
    try:
        return isinstance(get(msg), _NUMBER)
    except (AttributeError, KeyError, IndexError, TypeError):
        return False


def _stamp_getter(msg: Any, *, items: bool) -> Getter | None:
    """Return a reader of ``header.stamp`` [ns] for messages like `msg`, or None."""
    try:
        if items:
            nsec = "nanosec" if "nanosec" in msg["header"]["stamp"] else "nsec"
            int(msg["header"]["stamp"]["sec"]) + int(msg["header"]["stamp"][nsec])

            def get_json(m: Any) -> int:
                s = m["header"]["stamp"]
                return int(s["sec"]) * 1_000_000_000 + int(s[nsec])

            return get_json
        int(msg.header.stamp.sec) + int(msg.header.stamp.nanosec)
    except (AttributeError, KeyError, IndexError, TypeError, ValueError):
        return None

    def get_ros(m: Any) -> int:
        s = m.header.stamp
        return s.sec * 1_000_000_000 + s.nanosec  # type: ignore[no-any-return]

    return get_ros


@dataclass(slots=True)
class TopicBuffer:
    """Log time, header stamps and wanted fields of every message of one topic.

    Attributes
    ----------
    topic, msgtype : str
        Topic name and message type.
    paths : list of FieldPath
        The wanted fields.
    items : bool
        Messages are dicts (JSON) rather than objects (ROS).
    log_ns : array of int64
        Log (receive) time of each message [ns].
    header_ns : array of int64 or None
        ``header.stamp`` of each message [ns]; None when the type has no header.
    values : list of array of float64
        One per path.
    """

    topic: str
    msgtype: str
    paths: list[FieldPath]
    items: bool = False
    log_ns: array[int] = field(default_factory=lambda: array("q"))
    header_ns: array[int] | None = None
    values: list[array[float]] = field(default_factory=list)
    _getters: list[Getter] = field(default_factory=list)
    _stamp: Getter | None = None
    _checked: bool = False

    def __post_init__(self) -> None:
        self._getters = [make_getter(p, items=self.items) for p in self.paths]
        self.values = [array("d") for _ in self.paths]

    def _first(self, msg: Any, source: str) -> None:
        """Check the wanted fields on the first message; find its header stamp."""
        for path, get in zip(self.paths, self._getters, strict=True):
            if not _ok(get, msg):
                raise InputError(_explain(msg, path, self.topic, items=self.items), source=source)
        self._stamp = _stamp_getter(msg, items=self.items)
        if self._stamp is not None:
            self.header_ns = array("q")
        self._checked = True

    def add(self, log_ns: int, msg: Any, source: str) -> None:
        """Append one message received at `log_ns` [ns]."""
        if not self._checked:
            self._first(msg, source)
        self.log_ns.append(log_ns)
        if self._stamp is not None:
            try:
                self.header_ns.append(self._stamp(msg))  # type: ignore[union-attr]
            except (AttributeError, KeyError, IndexError, TypeError, ValueError,
                    OverflowError) as err:
                msg_0 = (
                    f"message {len(self.log_ns)} on {self.topic}: header stamp missing or"
                    " not a time (the first message has one)"
                )
                raise InputError(msg_0, source=source) from err
        try:
            for get, out in zip(self._getters, self.values, strict=True):
                out.append(get(msg))
        except (AttributeError, KeyError, IndexError, TypeError) as err:
            path = next(
                p for p, g in zip(self.paths, self._getters, strict=True) if not _ok(g, msg)
            )
            detail = _explain(msg, path, self.topic, items=self.items)
            msg_0 = f"message {len(self.log_ns)}: {detail}"
            raise InputError(msg_0, source=source) from err


def _seconds(ns: array[int]) -> FloatArray:
    t = np.frombuffer(ns, dtype=np.int64).astype(np.float64)
    t *= 1e-9
    return t


def _choose_time(bufs: dict[str, TopicBuffer], mode: str, source: str) -> tuple[str, list[str]]:
    """Return ``"header"`` or ``"log"`` for all topics, with notes."""
    if mode == "log":
        return "log", []
    lacking = [b.topic for b in bufs.values() if b.header_ns is None]
    zero = [
        b.topic
        for b in bufs.values()
        if b.header_ns is not None and not np.any(np.frombuffer(b.header_ns, dtype=np.int64))
    ]
    if mode == "header":
        if lacking or zero:
            topic = (lacking or zero)[0]
            problem = "has no header" if lacking else "has header stamps that are all zero"
            msg = f"options.time = 'header' but {topic} {problem}; use time = 'log'"
            raise InputError(msg, source=source)
        return "header", []
    if zero:
        msg = f"{source}: header stamps of {', '.join(zero)} are all zero; using log time"
        warnings.warn(msg, DataWarning, stacklevel=3)
        return "log", [f"header stamps all zero on {', '.join(zero)}; log time used"]
    if lacking:
        return "log", [f"no header on {', '.join(lacking)}; log time used for all topics"]
    return "header", []


def buffers_to_series(
    bufs: dict[str, TopicBuffer],
    wanted: dict[str, tuple[str, FieldPath]],
    mapping: Mapping,
    *,
    source: str,
) -> tuple[dict[str, Series], dict[str, Any]]:
    """Turn filled buffers into one raw series per canonical signal.

    Returns
    -------
    series : dict of str to Series
        Time [s] from the chosen base; values as read (mapping units).
    meta : dict
        ``time_base``, ``notes`` and ``origins`` (signal to ``TOPIC:FIELD``).
    """
    for b in bufs.values():
        if len(b.log_ns) == 0:
            msg = f"topic {b.topic} holds no messages"
            raise InputError(msg, source=source)
    base, notes = _choose_time(bufs, mapping.time, source)
    times = {}
    for topic, b in bufs.items():
        use_header = base == "header" and b.header_ns is not None and len(b.header_ns) > 0
        times[topic] = _seconds(b.header_ns if use_header else b.log_ns)  # type: ignore[arg-type]
        b.header_ns = b.log_ns = None  # type: ignore[assignment]  # free 8 bytes a message
    series: dict[str, Series] = {}
    for name, (topic, path) in wanted.items():
        b = bufs[topic]
        v = np.frombuffer(b.values[b.paths.index(path)], dtype=np.float64)
        series[name] = Series(times[topic], v, f"{topic}:{format_field_path(path)}")
    meta = {
        "time_base": base,
        "notes": notes,
        "origins": {k: s.origin for k, s in series.items()},
    }
    return series, meta


def group_by_topic(wanted: dict[str, tuple[str, FieldPath]]) -> dict[str, list[FieldPath]]:
    """Return the distinct field paths wanted on each topic."""
    out: dict[str, list[FieldPath]] = {}
    for topic, path in wanted.values():
        paths = out.setdefault(topic, [])
        if path not in paths:
            paths.append(path)
    return out


def missing_topics(wanted: dict[str, tuple[str, FieldPath]], have: list[str], source: str) -> None:
    """Raise InputError naming the first wanted topic not in `have`."""
    for name, (topic, _) in wanted.items():
        if topic not in have:
            found = ", ".join(sorted(have)) or "none"
            msg = f"topic {topic!r} (for {name}) not in the log (topics: {found})"
            raise InputError(msg, source=source)
