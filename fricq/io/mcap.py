"""Plain (non-ROS 2 profile) MCAP files: JSON, CDR or ROS 1 messages, via the ``mcap`` package.

ROS 2 MCAP files (profile ``ros2``) are bags and go through :mod:`fricq.io.rosbag`. Here a
source ``TOPIC:FIELD`` names a channel topic and a path into the message
(``joints.position[0]``). Header time is ``header.stamp.{sec, nanosec|nsec}`` when the
messages carry it, else the MCAP log time.

CDR and ROS 1 channels (schemas ``ros2msg``/``ros2idl``/``ros1msg``) are decoded like bags:
in bulk when their layout is fixed (:mod:`fricq.io._bulk`), else message by message. A file
written by ``fricq simulate -o run.mcap`` (:func:`fricq.io._bulk_write.write_mcap`) carries a
``fricq`` metadata record and reads back without a mapping, every column exact.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np

from fricq.errors import InputError
from fricq.io._assemble import assemble_series, assemble_table
from fricq.io._bulk_storage import (
    BulkError,
    Fallback,
    TopicInfo,
    check_mcap,
    mcap_blocks,
    mcap_topics,
)
from fricq.io._bulk_write import fricq_mcap_meta
from fricq.io._topics import (
    TopicBuffer,
    buffers_to_series,
    group_by_topic,
    missing_topics,
    wanted_fields,
)
from fricq.io.inventory import Channel, LogInventory
from fricq.io.mapping import Mapping
from fricq.io.recording import Recording

__all__ = ["inventory", "read", "sniff"]

_MAGIC = b"\x89MCAP0\r\n"
_HINT = "run `fricq inspect LOG` to list channels and print a mapping to start from"


def sniff(path: Path) -> bool:
    """True for a file starting with the MCAP magic that is not a ROS 2 bag."""
    from fricq.io.rosbag import is_ros2_mcap

    if not path.is_file():
        return False
    with path.open("rb") as fh:
        magic = fh.read(len(_MAGIC))
    return (magic == _MAGIC or path.suffix.lower() == ".mcap") and not is_ros2_mcap(path)


def _errors() -> tuple[type[BaseException], ...]:
    """What the mcap reader and its decompressors raise on damaged files (zstd, lz4, ...)."""
    from mcap.exceptions import McapError

    from fricq.io.rosbag import _decode_errors

    return (McapError, struct.error, EOFError, ValueError, OSError, *_decode_errors())


def _messages(path: Path, topics: list[str] | None, source: str) -> Any:
    """Yield ``(channel, message)`` of `topics` (all when None), mapping errors."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as fh:
            reader = make_reader(fh)
            for _, channel, message in reader.iter_messages(topics=topics, log_time_order=True):
                yield channel, message
    except _errors() as err:
        detail = " ".join(str(err).split()) or type(err).__name__
        msg = f"truncated or damaged MCAP ({detail})"
        raise InputError(msg, source=source) from err


def _check_encoding(channel: Any, source: str) -> None:
    if channel.message_encoding != "json":
        msg = (
            f"unsupported serialisation {channel.message_encoding!r} on {channel.topic}"
            " (plain MCAP must be JSON, CDR or ROS 1 with a ros2msg/ros1msg schema)"
        )
        raise InputError(msg, source=source)


def _ros_infos(path: Path, source: str) -> tuple[dict[str, TopicInfo], Any] | None:
    """Channel infos and summary when the summary is readable, else None."""
    try:
        check_mcap(path)
    except BulkError as err:
        msg = f"truncated or damaged MCAP ({err})"
        raise InputError(msg, source=source) from err
    try:
        infos, summary = mcap_topics(path)
    except Fallback:
        return None
    out = {}
    for t, i in infos.items():
        msgtype = i.msgtype
        if i.encoding == "ros1":
            from rosbags.typesys.msg import normalize_msgtype

            msgtype = normalize_msgtype(msgtype)
        out[t] = TopicInfo(i.name, msgtype, i.encoding, i.msgdef, i.defkind)
    return out, summary


def _store(infos: dict[str, TopicInfo], topics: list[str], source: str) -> Any:
    from fricq.io.rosbag import _typestore

    ros = [infos[t] for t in infos if infos[t].encoding in ("cdr", "ros1")]
    try:
        return _typestore(ros, all(infos[t].encoding == "ros1" for t in topics))
    except Exception as err:  # noqa: BLE001 - rosbags' parsers raise several types
        msg = f"message definitions do not parse ({type(err).__name__})"
        raise InputError(msg, source=source) from err


def _ros_buffers(
    path: Path,
    topics: dict[str, list[Any]],
    infos: dict[str, TopicInfo],
    summary: Any,
    source: str,
) -> tuple[dict[str, TopicBuffer], list[str], str]:
    """Fill a buffer per CDR/ROS 1 topic: in bulk where the layout is fixed, else one by one."""
    from fricq.io._bulk import TopicDecoder

    store = _store(infos, list(topics), source)
    decoders = {
        t: TopicDecoder(t, infos[t].msgtype, list(p), infos[t].encoding == "cdr", store)
        for t, p in topics.items()
    }
    try:
        for topic, block in mcap_blocks(path, set(decoders), summary):
            decoders[topic].feed(block)
    except BulkError as err:
        msg = f"truncated or damaged MCAP ({err})"
        raise InputError(msg, source=source) from err
    bufs: dict[str, TopicBuffer] = {}
    notes: list[str] = []
    for t, dec in decoders.items():
        if dec.reason is None and dec.count:
            log, stamp, values = dec.finish()
            b = TopicBuffer(t, dec.msgtype, list(topics[t]))
            b.log_ns, b.header_ns, b.values = log, stamp, values  # type: ignore[assignment]
            b._checked = True
            bufs[t] = b
        elif dec.reason is not None:
            notes.append(f"{t} read message by message: {dec.reason}")
    rest = [t for t in topics if t not in bufs]
    if rest:
        slow = {t: TopicBuffer(t, infos[t].msgtype, list(topics[t])) for t in rest}
        n = 0
        for channel, message in _messages(path, rest, source):
            info = infos[channel.topic]
            try:
                if info.encoding == "cdr":
                    obj = store.deserialize_cdr(message.data, info.msgtype)
                else:
                    obj = store.deserialize_ros1(message.data, info.msgtype)
            except Exception as err:  # noqa: BLE001 - rosbags' deserialisers raise several
                msg = f"message {n + 1} on {channel.topic} does not deserialise ({err})"
                raise InputError(msg, source=source) from err
            slow[channel.topic].add(message.log_time, obj, source)
            n += 1
        bufs |= slow
    decode = "bulk" if not rest else "message" if len(rest) == len(topics) else "mixed"
    return bufs, notes, decode


def _read_recording(
    path: Path, meta_rec: dict[str, str], mapping: Mapping, infos: dict[str, TopicInfo],
    summary: Any, source: str,
) -> Recording:
    """Read an MCAP written by ``write_mcap``: every column from the message fields."""
    topic = meta_rec.get("topic", "")
    names = [c for c in meta_rec.get("columns", "").split(",") if c]
    if topic not in infos or "t" not in names:
        msg = "fricq metadata names a topic or columns the file lacks"
        raise InputError(msg, source=source)
    paths = [(c,) for c in names]
    bufs, notes, decode = _ros_buffers(path, {topic: paths}, infos, summary, source)
    b = bufs[topic]
    if len(b.log_ns) == 0:
        msg = "no data rows"
        raise InputError(msg, source=source)
    arrays = {c: np.frombuffer(v, dtype=np.float64) for c, v in zip(names, b.values,
                                                                     strict=True)}
    meta: dict[str, Any] = {
        "format": "mcap",
        "decode": decode,
        "origins": {c: f"{topic}:{c}" for c in names},
        "notes": notes,
    }
    t = arrays.pop("t")
    return assemble_table(t, arrays, mapping, source=source, meta=meta)


def read(path: Path, mapping: Mapping | None) -> Recording:
    """Read a JSON MCAP log into a canonical recording.

    Parameters
    ----------
    path : Path
        The ``.mcap`` file.
    mapping : Mapping
        ``TOPIC:FIELD`` sources for ``i``, ``x`` (and optionally ``theta``, velocities).

    Returns
    -------
    Recording
        On the time stamps of ``x``.

    Raises
    ------
    InputError
        Truncated file, non-JSON encoding, missing topic or field, no messages.
    """
    source = str(path)
    ros = _ros_infos(path, source)
    if ros is not None and (mapping is None or not mapping.signals):
        rec_meta = fricq_mcap_meta(ros[1], path)
        if rec_meta is not None:
            return _read_recording(path, rec_meta, mapping or Mapping(), *ros, source)
    wanted = wanted_fields(mapping, source=source, hint=_HINT)
    assert mapping is not None
    topics = group_by_topic(wanted)
    if ros is not None and any(
        ros[0][t].encoding in ("cdr", "ros1") for t in topics if t in ros[0]
    ):
        infos, summary = ros
        missing_topics(wanted, list(infos), source)
        bad = [t for t in topics if infos[t].encoding not in ("cdr", "ros1")]
        if bad:
            msg = f"topics mix encodings ({bad[0]} is {infos[bad[0]].encoding!r})"
            raise InputError(msg, source=source)
        rbufs, notes, decode = _ros_buffers(path, topics, infos, summary, source)
        series, meta = buffers_to_series(rbufs, wanted, mapping, source=source)
        meta["notes"] = notes + meta["notes"]
        meta["format"] = "mcap"
        meta["decode"] = decode
        return assemble_series(series, mapping, source=source, meta=meta)
    channels = _summary_topics(path, source)
    if channels is not None:
        missing_topics(wanted, list(channels), source)
    bufs: dict[str, TopicBuffer] = {}
    for channel, message in _messages(path, list(topics), source):
        buf = bufs.get(channel.topic)
        if buf is None:
            _check_encoding(channel, source)
            buf = bufs[channel.topic] = TopicBuffer(
                channel.topic, "json", topics[channel.topic], items=True
            )
        try:
            obj = json.loads(message.data)
        except ValueError as err:
            msg = f"message on {channel.topic} at {message.log_time} ns is not valid JSON"
            raise InputError(msg, source=source) from err
        buf.add(message.log_time, obj, source)
    missing_topics(wanted, list(bufs), source)
    series, meta = buffers_to_series(bufs, wanted, mapping, source=source)
    meta["format"] = "mcap"
    return assemble_series(series, mapping, source=source, meta=meta)


def _summary_topics(path: Path, source: str) -> dict[str, int] | None:
    """Message count per topic from the summary section, None when there is none."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except _errors() as err:
        detail = " ".join(str(err).split()) or type(err).__name__
        msg = f"truncated or damaged MCAP ({detail})"
        raise InputError(msg, source=source) from err
    if summary is None:
        return None
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    return {c.topic: counts.get(cid, 0) for cid, c in summary.channels.items()}


def _json_fields(obj: Any, prefix: str = "") -> list[str]:
    out: list[str] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k != "header":
                out.extend(_json_fields(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(obj, list) and obj and all(isinstance(v, int | float) for v in obj):
        out.append(f"{prefix}[i]")
    elif isinstance(obj, int | float) and prefix:
        out.append(prefix)
    return out


def inventory(path: Path) -> LogInventory:
    """List the channels of a JSON MCAP: encoding, count, rate, duration, numeric fields."""
    source = str(path)
    span: dict[str, list[Any]] = {}
    for channel, message in _messages(path, None, source):
        s = span.get(channel.topic)
        if s is None:
            try:
                fields = _json_fields(json.loads(message.data))
            except ValueError:
                fields = []
            s = span[channel.topic] = [message.log_time, message.log_time, 0, channel, fields]
        s[0], s[1], s[2] = min(s[0], message.log_time), max(s[1], message.log_time), s[2] + 1
    ros = _ros_infos(path, source)
    decode: dict[str, str] = {}
    ros_fields: dict[str, list[str]] = {}
    if ros is not None:
        infos, summary = ros
        cdr = [t for t in span if t in infos and infos[t].encoding in ("cdr", "ros1")]
        if cdr:
            from fricq.io.rosbag import _fields

            store = _store(infos, cdr, source)
            ros_fields = {t: _fields(store, infos[t].msgtype) for t in cdr}
            bufs, notes, _ = _ros_buffers(path, {t: [] for t in cdr}, infos, summary, source)
            slow = {n.split(" read message by message: ")[0]: n.split(": ", 1)[1]
                    for n in notes}
            decode = {t: f"per message: {slow[t]}" if t in slow else "bulk" for t in cdr}
    out = []
    for topic, (first, last, count, channel, fields) in span.items():
        duration = (last - first) * 1e-9 if count > 1 else float("nan")
        rate = (count - 1) / duration if count > 1 and duration > 0 else float("nan")
        kind = f"{channel.message_encoding}"
        if topic in ros_fields:
            kind = f"{ros[0][topic].msgtype} ({kind})" if ros else kind
            fields = ros_fields[topic]
        out.append(Channel(topic, kind, count, rate, duration, tuple(fields),
                           decode.get(topic, "")))
    remarks = () if out else ("the file holds no messages",)
    return LogInventory(source, "mcap", tuple(out), remarks, topics=True)
