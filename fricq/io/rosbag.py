"""ROS 1 ``.bag`` and ROS 2 bags (``.db3``/``.mcap`` storage, folder or file) via ``rosbags``.

Reader quirks handled here (see ``shared/realdata/rosbag2-fixtures/SOURCE.md``):

* bags without embedded type definitions are read with the standard types of ROS 2 Humble
  (ROS 1 Noetic for ``.bag``);
* a ROS 2 folder whose ``metadata.yaml`` promises more messages than a folder read yields is
  read again from its storage files (rosbags 0.11.9 fails to match some connections);
* SQLite files in WAL mode are copied to a temporary folder first, so no ``-shm``/``-wal``
  side file can ever appear next to the input.
"""

from __future__ import annotations

import functools
import shutil
import struct
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fricq.errors import InputError
from fricq.io._assemble import assemble_series
from fricq.io._bulk import TopicDecoder
from fricq.io._bulk_storage import (
    BulkError,
    Fallback,
    TopicInfo,
    check_mcap,
    db3_blocks,
    db3_topics,
    mcap_blocks,
    mcap_topics,
    ros1_blocks,
    ros1_topics,
)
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

__all__ = ["inventory", "is_ros2_mcap", "read", "sniff"]

#: Decode fixed-layout topics in bulk (False: every message through rosbags, for comparison).
BULK_DECODE = True
_HINT = "run `fricq inspect LOG` to list topics and print a mapping to start from"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def is_ros2_mcap(path: Path) -> bool:
    """True when `path` is an MCAP file whose header says profile ``ros2``."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as fh:
            if fh.read(8) != _MCAP_MAGIC:
                return False
            fh.seek(0)
            return bool(make_reader(fh).get_header().profile == "ros2")
    except Exception:  # noqa: BLE001 - any failure means "not a readable ROS 2 MCAP"
        return False


def sniff(path: Path) -> bool:
    """True for a ROS 2 bag folder, a ``.bag``, a ``.db3`` or a ROS 2-profile ``.mcap``."""
    if path.is_dir():
        return (path / "metadata.yaml").is_file() or any(path.glob("*.db3"))
    suffix = path.suffix.lower()
    if suffix in (".bag", ".db3"):
        return True
    return suffix == ".mcap" and is_ros2_mcap(path)


@functools.cache
def _default_typestore(ros1: bool) -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)


def _check_folder(path: Path, source: str) -> None:
    """A bag folder's ``metadata.yaml`` must be a file when it exists."""
    meta = path / "metadata.yaml"
    if path.is_dir() and meta.exists() and not meta.is_file():
        msg = "metadata.yaml in the bag folder is not a regular file"
        raise InputError(msg, source=source)


def _check_mcap_files(path: Path, source: str) -> None:
    """Check the record structure of MCAP storage against the file size (before rosbags)."""
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    for f in files:
        try:
            check_mcap(f)
        except BulkError as err:
            where = f"{f.name}: " if f != path else ""
            msg = f"truncated or damaged bag ({where}{err})"
            raise InputError(msg, source=source) from err
        except OSError as err:
            msg = f"cannot read {f.name} ({err.strerror or err})"
            raise InputError(msg, source=source) from err


def _is_wal(db3: Path) -> bool:
    with db3.open("rb") as fh:
        head = fh.read(20)
    # Bytes 18/19 of the SQLite header are the write/read versions: 2 means WAL.
    return head.startswith(_SQLITE_MAGIC) and head[18:20] == b"\x02\x02"


@contextmanager
def _readonly_copy(path: Path) -> Iterator[Path]:
    """Yield `path`, or a temporary copy of it when it holds WAL-mode SQLite files.

    A path with ``#``, ``?`` or ``%`` in it is reached through a symbolic link in a temporary
    folder instead: rosbags builds an SQLite URI from the path, where those characters
    would be read as URI syntax (issue 18).
    """
    _check_folder(path, str(path))
    dbs = sorted(path.glob("*.db3")) if path.is_dir() else [path]
    dbs = [p for p in dbs if p.suffix == ".db3"]
    if not any(_is_wal(p) or p.with_name(p.name + "-wal").exists() for p in dbs):
        if set(str(path.resolve())) & set("#?%"):
            with tempfile.TemporaryDirectory(prefix="fricq-bag-") as tmp:
                link = Path(tmp) / ("bag" + path.suffix)
                link.symlink_to(path.resolve(), target_is_directory=path.is_dir())
                yield link
            return
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="fricq-bag-") as tmp:
        dst = Path(tmp) / path.name
        if path.is_dir():
            shutil.copytree(path, dst)
        else:
            shutil.copy2(path, dst)
            for side in ("-wal", "-shm"):
                if (p := path.with_name(path.name + side)).exists():
                    shutil.copy2(p, dst.with_name(dst.name + side))
        yield dst


@functools.cache
def _decode_errors() -> tuple[type[BaseException], ...]:
    """What rosbags and its decompressors raise on damaged data (issue 18).

    ``MemoryError`` is among them as a last guard: rosbags trusts some length fields; fricq
    checks MCAP structure against the file size first (:func:`_check_mcap`).
    """
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys import TypesysError

    errs: list[type[BaseException]] = [
        AnyReaderError, Reader1Error, Reader2Error, SerdeError, TypesysError, AssertionError,
        ValueError, IndexError, KeyError, struct.error, EOFError, RuntimeError, OSError,
        MemoryError, OverflowError,
    ]
    for mod, name in (("backports.zstd", "ZstdError"), ("compression.zstd", "ZstdError"),
                      ("zstandard", "ZstdError")):
        try:
            errs.append(getattr(__import__(mod, fromlist=[name]), name))
        except (ImportError, AttributeError):
            pass
    return tuple(errs)


def _clean(err: BaseException) -> str:
    """One-line reason from a rosbags error, with a hint for the known cases."""
    text = " ".join(str(err).split())
    if isinstance(err, MemoryError):
        return "a length or count field is implausible (damaged file)"
    if isinstance(err, IsADirectoryError):
        return f"{Path(err.filename or '?').name} is a directory, not a file"
    if isinstance(err, OSError) and not text:
        text = err.strerror or type(err).__name__
    text = text or type(err).__name__
    if len(text) > 200:  # type definitions and the like: the start says enough
        text = text[:200] + "..."
    if "seems to be empty" in text:
        return "file is empty (0 bytes)"
    if "Serialization format" in text and "not supported" in text:
        fmt = text.split("{", 1)[-1].split("}", 1)[0] if "{" in text else "?"
        return f"unsupported serialisation format {fmt} (fricq reads cdr and ros1 messages)"
    if "index looks damaged" in text or "magic is invalid" in text or "Header could not" in text:
        return f"truncated or damaged bag ({text})"
    if "no type definitions" in text:
        return "bag holds no message type definitions"
    return text


@contextmanager
def _open(paths: list[Path], source: str) -> Iterator[Any]:
    from rosbags.highlevel import AnyReader, AnyReaderError

    ros1 = all(p.suffix == ".bag" for p in paths)
    for p in paths:
        if p.suffix == ".mcap" or p.is_dir():
            _check_mcap_files(p, source)
    try:
        reader = AnyReader(paths, default_typestore=_default_typestore(ros1))
        reader.open()
    except AnyReaderError as err:
        raise InputError(_clean(err), source=source) from err
    except _decode_errors() as err:
        msg = f"cannot open the bag ({_clean(err)})"
        raise InputError(msg, source=source) from err
    try:
        yield reader
    finally:
        reader.close()


def _storage_files(path: Path) -> list[Path]:
    return sorted(path.glob("*.db3")) + sorted(path.glob("*.mcap")) if path.is_dir() else []


def _promised(reader: Any, topics: set[str]) -> int:
    return sum(c.msgcount for c in reader.connections if c.topic in topics)


def _fill(reader: Any, bufs: dict[str, TopicBuffer], source: str) -> int:
    """Deserialise every message of the wanted topics into `bufs`; return the count."""
    from rosbags.highlevel import AnyReaderError

    conns = [c for c in reader.connections if c.topic in bufs]
    deserialize = reader.deserialize
    n = 0
    try:
        for conn, log_ns, raw in reader.messages(connections=conns):
            bufs[conn.topic].add(log_ns, deserialize(raw, conn.msgtype), source)
            n += 1
    except InputError:
        raise
    except KeyError as err:
        msg = (
            f"message type {err.args[0]!r} is neither defined in the bag nor a standard"
            " ROS type; record the bag with its definitions"
        )
        raise InputError(msg, source=source) from err
    except (AnyReaderError, *_decode_errors()) as err:  # type: ignore[misc]
        msg_0 = f"cannot read messages (after message {n}: {_clean(err)})"
        raise InputError(msg_0, source=source) from err
    return n


def _buffers(reader: Any, topics: dict[str, list[Any]]) -> dict[str, TopicBuffer]:
    types = {c.topic: c.msgtype for c in reader.connections}
    return {t: TopicBuffer(t, types[t], paths) for t, paths in topics.items()}


def _typestore(infos: list[TopicInfo], ros1: bool) -> Any:
    """A typestore as rosbags' AnyReader builds it: the bag's definitions, else the defaults."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    typs: dict[str, Any] = {}
    defined = [i for i in infos if i.defkind]
    if not defined:
        return _default_typestore(ros1)
    for info in defined:
        if info.defkind == "msg":
            typs.update(get_types_from_msg(info.msgdef, info.msgtype))
        else:
            sep = "=" * 80 + "\n"
            if info.msgdef.startswith(f"{sep}IDL: "):
                for part in info.msgdef.split(sep)[1:]:
                    typs.update(get_types_from_idl(part.split("\n", 1)[1]))
            else:
                typs.update(get_types_from_idl(info.msgdef))
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    return store


def _bulk_sources(local: Path) -> tuple[str, list[Path]]:
    """Storage kind (``ros1``, ``db3``, ``mcap``) and files of a bag, for the bulk reader."""
    if local.suffix == ".bag":
        return "ros1", [local]
    files = _storage_files(local) if local.is_dir() else [local]
    kinds = {p.suffix for p in files}
    if kinds == {".db3"}:
        return "db3", files
    if kinds == {".mcap"}:
        return "mcap", files
    why = "no single storage kind in the folder"
    raise Fallback(why)


def _storage_topics(kind: str, files: list[Path]) -> tuple[dict[str, TopicInfo], list[Any]]:
    infos: dict[str, TopicInfo] = {}
    extra: list[Any] = []
    for f in files:
        if kind == "ros1":
            from rosbags.typesys.msg import normalize_msgtype

            got = {
                t: TopicInfo(i.name, normalize_msgtype(i.msgtype), i.encoding, i.msgdef, i.defkind)
                for t, i in ros1_topics(f).items()
            }
        elif kind == "db3":
            got = db3_topics(f)
        else:
            got, summary = mcap_topics(f)
            extra.append(summary)
        for name, info in got.items():
            infos.setdefault(name, info)
    return infos, extra


def _blocks(kind: str, files: list[Path], topics: set[str], extra: list[Any]) -> Iterator[Any]:
    for k, f in enumerate(files):
        if kind == "ros1":
            yield from ros1_blocks(f, topics)
        elif kind == "db3":
            yield from db3_blocks(f, topics)
        else:
            yield from mcap_blocks(f, topics, extra[k])


def bulk_decode(
    local: Path, topics: dict[str, list[Any]], source: str
) -> tuple[dict[str, TopicBuffer], dict[str, str], list[str]]:
    """Decode the fixed-layout topics of a bag in bulk.

    Parameters
    ----------
    local : Path
        The bag (or its read-only copy).
    topics : dict of str to list of FieldPath
        Wanted fields per topic.
    source : str
        The user's path, for messages.

    Returns
    -------
    buffers : dict of str to TopicBuffer
        Filled buffers of the topics decoded in bulk.
    reasons : dict of str to str
        Why each other wanted topic needs the per-message path.
    names : list of str
        Every topic the storage declares.

    Raises
    ------
    Fallback
        The storage is not one the bulk reader handles; every topic goes per message.
    InputError
        The file is damaged (the message says where).
    """
    kind, files = _bulk_sources(local)
    try:
        infos, extra = _storage_topics(kind, files)
        present = [t for t in topics if t in infos]
        bad = [t for t in present if infos[t].encoding not in ("cdr", "ros1")]
        try:
            store = _typestore(list(infos.values()), kind == "ros1")
        except Exception as err:  # noqa: BLE001 - the per-message path reports it in one line
            why = f"message definitions do not parse ({type(err).__name__})"
            raise Fallback(why) from err
        decoders = {
            t: TopicDecoder(t, infos[t].msgtype, list(topics[t]), infos[t].encoding == "cdr",
                            store)
            for t in present if t not in bad
        }
        for topic, block in _blocks(kind, files, set(decoders), extra):
            decoders[topic].feed(block)
    except BulkError as err:
        msg = f"truncated or damaged bag ({err})"
        raise InputError(msg, source=source) from err
    except OSError as err:
        msg = f"cannot read ({err.strerror or err})"
        raise InputError(msg, source=source) from err
    reasons = {t: f"serialisation {infos[t].encoding!r}" for t in bad}
    out: dict[str, TopicBuffer] = {}
    for topic, dec in decoders.items():
        if dec.reason is not None:
            reasons[topic] = dec.reason
            continue
        if dec.count == 0:
            reasons[topic] = "no messages"
            continue
        log, stamp, values = dec.finish()
        buf = TopicBuffer(topic, dec.msgtype, list(topics[topic]))
        buf.log_ns, buf.header_ns, buf.values = log, stamp, values  # type: ignore[assignment]
        buf._checked = True
        out[topic] = buf
    return out, reasons, list(infos)


def read(path: Path, mapping: Mapping | None) -> Recording:
    """Read a ROS 1 or ROS 2 bag into a canonical recording.

    Parameters
    ----------
    path : Path
        A ``.bag`` file, a ROS 2 bag folder, or one ``.db3``/``.mcap`` storage file.
    mapping : Mapping
        ``TOPIC:FIELD`` sources for ``i``, ``x`` (and optionally ``theta``, velocities).

    Returns
    -------
    Recording
        On the time stamps of ``x``; ``meta["time_base"]`` says header or log time.

    Raises
    ------
    InputError
        Empty, truncated or unsupported bag; missing topic or field; zero messages;
        non-monotonic stamps; header stamps all zero with ``time = "header"``.
    """
    source = str(path)
    wanted = wanted_fields(mapping, source=source, hint=_HINT)
    assert mapping is not None
    topics = group_by_topic(wanted)
    notes: list[str] = []
    with _readonly_copy(path) as local:
        try:
            if not BULK_DECODE:
                why = "bulk decoding switched off"
                raise Fallback(why)
            bulk, reasons, names = bulk_decode(local, topics, source)
        except Fallback as why:
            bulk, reasons, names = {}, {t: str(why) for t in topics}, []
        if bulk and len(bulk) == len(topics):
            missing_topics(wanted, names, source)
            return _finish(path, bulk, wanted, mapping, notes, source, decode="bulk")
        rest = {t: p for t, p in topics.items() if t not in bulk}
        with _open([local], source) as reader:
            if reader.message_count == 0:
                msg = "the bag holds 0 messages"
                raise InputError(msg, source=source)
            missing_topics(wanted, [c.topic for c in reader.connections], source)
            bufs = _buffers(reader, rest)
            got = _fill(reader, bufs, source)
            promised = _promised(reader, set(rest))
        files = _storage_files(local)
        if got < promised and files:
            with _open(files, source) as reader:
                bufs = _buffers(reader, rest)
                got = _fill(reader, bufs, source)
            notes.append(
                f"folder read gave fewer messages than metadata.yaml promises ({promised});"
                f" read {got} from the storage file(s) instead"
            )
    if got == 0 and not bulk:
        msg = f"no messages on {', '.join(topics)} (the bag holds none)"
        raise InputError(msg, source=source)
    for topic, reason in reasons.items():
        if topic in rest:
            notes.append(f"{topic} read message by message: {reason}")
    bufs = {t: bulk.get(t) or bufs[t] for t in topics}
    decode = "mixed" if bulk else "message"
    return _finish(path, bufs, wanted, mapping, notes, source, decode=decode)


def _finish(
    path: Path,
    bufs: dict[str, TopicBuffer],
    wanted: dict[str, Any],
    mapping: Mapping,
    notes: list[str],
    source: str,
    *,
    decode: str,
) -> Recording:
    series, meta = buffers_to_series(bufs, wanted, mapping, source=source)
    meta["notes"] = notes + meta["notes"]
    meta["format"] = "rosbag"
    meta["ros_version"] = 1 if path.suffix == ".bag" else 2
    meta["decode"] = decode
    return assemble_series(series, mapping, source=source, meta=meta)


def _fields(typestore: Any, msgtype: str, prefix: str = "", depth: int = 0) -> list[str]:
    """Numeric leaf fields of `msgtype` as mapping paths (``position[i]``, ``pose.x``)."""
    from rosbags.typesys.base import Nodetype

    numeric = (
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "octet",
    )
    try:
        _, fields = typestore.fielddefs[msgtype]
    except KeyError:
        return []
    out: list[str] = []
    for name, (kind, desc) in fields:
        if name == "header" or depth > 4:
            continue
        if kind == Nodetype.BASE and desc[0] in numeric:
            out.append(prefix + name)
        elif kind == Nodetype.NAME:
            out.extend(_fields(typestore, desc, f"{prefix}{name}.", depth + 1))
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            sub_kind, sub = desc[0]
            if sub_kind == Nodetype.BASE and sub[0] in numeric:
                out.append(f"{prefix}{name}[i]")
    return out


def _scan(reader: Any) -> tuple[dict[str, list[int]], int]:
    """First/last log time [ns] and message count per topic, without deserialising."""
    span: dict[str, list[int]] = {}
    n = 0
    for conn, log_ns, _ in reader.messages():
        s = span.setdefault(conn.topic, [log_ns, log_ns, 0])
        s[0], s[1], s[2] = min(s[0], log_ns), max(s[1], log_ns), s[2] + 1
        n += 1
    return span, n


def decode_paths(local: Path, topics: list[str], source: str) -> dict[str, str]:
    """Say for each topic whether :func:`read` decodes it in bulk or message by message.

    Returns ``{topic: "bulk"}`` or ``{topic: "per message: <reason>"}``.
    """
    try:
        bulk, reasons, _ = bulk_decode(local, {t: [] for t in topics}, source)
    except Fallback as why:
        return {t: f"per message: {why}" for t in topics}
    out = {t: "bulk" for t in bulk}
    out |= {t: f"per message: {why}" for t, why in reasons.items()}
    return out


def inventory(path: Path) -> LogInventory:
    """List the topics of a bag: type, message count, rate, duration, numeric fields and
    whether the topic is decoded in bulk or message by message."""
    source = str(path)
    notes: list[str] = []
    with _readonly_copy(path) as local:
        with _open([local], source) as reader:
            try:
                span, n = _scan(reader)
            except _decode_errors() as err:
                msg = f"cannot read messages ({_clean(err)})"
                raise InputError(msg, source=source) from err
            promised = reader.message_count
            topics = {t: (i.msgtype or "?") for t, i in reader.topics.items()}
            fields = {t: _fields(reader.typestore, m) for t, m in topics.items()}
        files = _storage_files(local)
        if n < promised and files:
            with _open(files, source) as reader:
                try:
                    span, n = _scan(reader)
                except _decode_errors() as err:
                    msg = f"cannot read messages ({_clean(err)})"
                    raise InputError(msg, source=source) from err
            notes.append(f"folder read short of metadata ({promised}); storage files read")
        decode = decode_paths(local, [t for t in topics if t in span], source)
    channels = []
    for topic, msgtype in topics.items():
        first, last, count = span.get(topic, [0, 0, 0])
        duration = (last - first) * 1e-9 if count > 1 else float("nan")
        rate = (count - 1) / duration if count > 1 and duration > 0 else float("nan")
        channels.append(
            Channel(topic, msgtype, count, rate, duration, tuple(fields[topic]),
                    decode.get(topic, ""))
        )
    if n == 0:
        notes.append("the bag holds no messages")
    notes.insert(0, "ROS 1 bag" if path.suffix == ".bag" else "ROS 2 bag")
    return LogInventory(source, "rosbag", tuple(channels), tuple(notes), topics=True)
