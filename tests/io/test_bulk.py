"""Bulk decoding gives the per-message path's arrays to the last bit (issue 17).

Every real bag fixture (fixtures/io and, when present, shared/realdata) is read both ways for
every numeric field its inventory lists; a hypothesis test builds random flat message types,
serialises random values with rosbags (CDR both endians, ROS 1) and compares again.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fricq.io import inspect_log, rosbag
from fricq.io._bulk import Block, TopicDecoder
from fricq.io._cdr_layout import LayoutError, find_layout
from fricq.io.mapping import split_topic_field

from .conftest import FIXTURES, REALDATA


def _bags() -> list[Path]:
    roots = [FIXTURES / "rosbag1", FIXTURES / "rosbag2"]
    roots += [REALDATA / "rosbag1-fixtures", REALDATA / "rosbag2-fixtures"]
    out: list[Path] = []
    for root in roots:
        if not root.exists():
            continue
        out += [p for p in sorted(root.rglob("*.bag")) if p.stat().st_size > 0]
        out += [m.parent for m in sorted(root.rglob("metadata.yaml"))]
    return out


BAGS = _bags()


def _wanted(path: Path) -> dict[str, list]:
    try:
        inv = inspect_log(path)
    except Exception:  # noqa: BLE001 - bags the reader refuses are covered elsewhere
        return {}
    out: dict[str, list] = {}
    for c in inv.channels:
        for f in c.fields:
            _, fp = split_topic_field(f"{c.name}:{f.replace('[i]', '[0]')}")
            out.setdefault(c.name, []).append(fp)
    return out


def _per_message(path: Path, topics: dict[str, list]) -> dict[str, rosbag.TopicBuffer]:
    """What the per-message path reads (the folder, or its storage files when it falls short)."""
    with rosbag._readonly_copy(path) as local:
        with rosbag._open([local], str(path)) as reader:
            promised = rosbag._promised(reader, set(topics))
        bufs = _fill_each(local, [local], topics)
        files = rosbag._storage_files(local)
        if sum(len(b.log_ns) for b in bufs.values()) < promised and files:
            bufs = _fill_each(local, files, topics)
    return bufs


def _fill_each(path: Path, paths: list[Path], topics: dict[str, list]) -> dict:
    with rosbag._open(paths, str(path)) as reader:
        bufs = rosbag._buffers(reader, topics)
        conns = [c for c in reader.connections if c.topic in bufs]
        for conn, log_ns, raw in reader.messages(connections=conns):
            if conn.topic not in bufs:
                continue
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                bufs[conn.topic].add(log_ns, msg, str(path))
            except Exception:  # noqa: BLE001 - the per-message path fails here: not comparable
                bufs.pop(conn.topic)
    return bufs


@pytest.mark.skipif(not BAGS, reason="no bag fixtures (fixtures/io, shared/realdata) present")
@pytest.mark.parametrize("path", BAGS, ids=lambda p: p.name)
def test_bulk_matches_the_per_message_path_on_every_real_bag(path: Path) -> None:
    topics = _wanted(path)
    if not topics:
        pytest.skip(f"{path.name}: no numeric fields")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            with rosbag._readonly_copy(path) as local:
                bulk, reasons, _ = rosbag.bulk_decode(local, topics, str(path))
        except rosbag.Fallback:
            pytest.skip(f"{path.name}: storage the bulk reader hands on")
        slow = _per_message(path, topics)
    assert set(bulk) | set(reasons) == set(topics)
    for topic, b in bulk.items():
        if topic not in slow:
            continue  # the per-message path could not read a wanted field either
        s = slow[topic]
        np.testing.assert_array_equal(b.log_ns, np.frombuffer(s.log_ns, dtype=np.int64))
        assert (b.header_ns is None) == (s.header_ns is None)
        if b.header_ns is not None:
            np.testing.assert_array_equal(b.header_ns, np.frombuffer(s.header_ns, np.int64))
        for vb, vs in zip(b.values, s.values, strict=True):
            assert np.asarray(vb).tobytes() == np.frombuffer(vs, np.float64).tobytes()


def test_most_fixture_topics_take_the_bulk_path() -> None:
    """Real bags are mostly fixed-layout: the fast path must actually be taken."""
    path = FIXTURES / "rosbag1" / "example.bag"
    if not path.exists():
        pytest.skip("fixtures/io/rosbag1/example.bag absent")
    topics = _wanted(path)
    with rosbag._readonly_copy(path) as local:
        bulk, reasons, _ = rosbag.bulk_decode(local, topics, str(path))
    assert "/turtle1/pose" in bulk and "/turtle1/cmd_vel" in bulk, reasons


# --------------------------------------------------------------- random flat message types

_PRIMS = ["bool", "uint8", "int8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
          "float32", "float64"]
_DT = {"bool": "?", "uint8": "u1", "int8": "i1", "int16": "i2", "uint16": "u2", "int32": "i4",
       "uint32": "u4", "int64": "i8", "uint64": "u8", "float32": "f4", "float64": "f8"}


@st.composite
def _flat_type(draw: st.DrawFn) -> list[tuple[str, str, int]]:
    """Fields (name, primitive, kind): kind 0 scalar, n > 0 fixed array, -1 sequence, -2 str."""
    n = draw(st.integers(1, 6))
    fields = []
    for k in range(n):
        prim = draw(st.sampled_from([*_PRIMS, "string"]))
        kind = -2 if prim == "string" else draw(st.sampled_from([0, 0, 3, -1]))
        fields.append((f"f{k}", prim, kind))
    return fields


def _msgdef(fields: list[tuple[str, str, int]], header: bool) -> str:
    lines = ["std_msgs/Header header"] if header else []
    for name, prim, kind in fields:
        suffix = "" if kind in (0, -2) else "[]" if kind == -1 else f"[{kind}]"
        lines.append(f"{prim}{suffix} {name}")
    return "\n".join(lines)


def _values(draw: st.DrawFn, prim: str, n: int) -> np.ndarray:
    dt = np.dtype(_DT[prim])
    if prim == "bool":
        return np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=dt)
    if dt.kind == "f":
        vals = draw(st.lists(st.floats(width=dt.itemsize * 8, allow_nan=False), min_size=n,
                             max_size=n))
        return np.array(vals, dtype=dt)
    info = np.iinfo(dt)
    return np.array(draw(st.lists(st.integers(int(info.min), int(info.max)), min_size=n,
                                  max_size=n)), dtype=dt)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), fields=_flat_type(), header=st.booleans(),
       enc=st.sampled_from(["cdr_le", "cdr_be", "ros1"]))
def test_random_flat_types_decode_like_rosbags(data, fields, header, enc) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ros1 = enc == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    name = "fricq_test/msg/Flat"
    store.register(get_types_from_msg(_msgdef(fields, header), name))
    cls = store.types[name]
    n_msgs = data.draw(st.integers(1, 5))
    seq_len = {f: data.draw(st.integers(0, 3)) for f, _, kind in fields if kind == -1}
    words = {f: data.draw(st.text("abc", max_size=4)) for f, _, kind in fields if kind == -2}
    raws, msgs = [], []
    for _ in range(n_msgs):
        kw = {}
        for f, prim, kind in fields:
            if kind == -2:
                kw[f] = words[f]
            elif kind == 0:
                v = _values(data.draw, prim, 1)[0]
                kw[f] = bool(v) if prim == "bool" else v.item()
            else:
                kw[f] = _values(data.draw, prim, seq_len[f] if kind == -1 else kind)
        if header:
            hcls = store.types["std_msgs/msg/Header"]
            tcls = store.types["builtin_interfaces/msg/Time"]
            stamp = tcls(sec=data.draw(st.integers(0, 2**31 - 1)),
                         nanosec=data.draw(st.integers(0, 999_999_999)))
            kw["header"] = (hcls(seq=0, stamp=stamp, frame_id="f") if ros1
                            else hcls(stamp=stamp, frame_id="f"))
        msg = cls(**kw)
        if ros1:
            raw = bytes(store.serialize_ros1(msg, name))
        else:
            raw = bytes(store.serialize_cdr(msg, name, little_endian=enc == "cdr_le"))
        raws.append(raw)
        msgs.append(msg)
    paths = []
    for f, _, kind in fields:
        if kind == 0:
            paths.append((f,))
        elif kind > 0 or (kind == -1 and seq_len[f] > 0):
            paths.append((f, kind - 1 if kind > 0 else seq_len[f] - 1))
    try:
        find_layout(store, name, raws[0], paths, cdr=not ros1)
    except LayoutError as err:  # pragma: no cover - every flat type must lay out
        pytest.fail(f"flat type did not lay out: {err}")
    buf = np.frombuffer(b"".join(raws), dtype=np.uint8)
    lens = np.array([len(r) for r in raws], dtype=np.int64)
    offs = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
    dec = TopicDecoder("/flat", name, paths, not ros1, store)
    dec.feed(Block(buf, offs, lens, np.arange(n_msgs, dtype=np.int64)))
    assert dec.reason is None, dec.reason
    _, stamp, values = dec.finish()
    from fricq.io._topics import make_getter

    for path, got in zip(paths, values, strict=True):
        want = np.array([float(make_getter(path, items=False)(m)) for m in msgs])
        assert got.tobytes() == want.tobytes()
    if header:
        want_ns = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs]
        np.testing.assert_array_equal(stamp, want_ns)
    else:
        assert stamp is None


# --------------------------------------------------------------- blocks and output columns


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cuts=st.lists(st.integers(1, 400), min_size=1, max_size=30),
    expect=st.sampled_from([0, 1, 50, 10_000]),
    shuffle=st.booleans(),
)
def test_blocks_of_any_size_and_count_hint_give_the_same_arrays(cuts, expect, shuffle) -> None:
    """Output columns grow (or shrink) to exactly the messages fed, whatever the storage
    said to expect; out-of-order log times come back sorted, ties in storage order."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    js = store.types["sensor_msgs/msg/JointState"]
    hdr, tm = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    n = sum(cuts)
    rng = np.random.default_rng(n)
    pos = rng.standard_normal((n, 2))
    sec = rng.integers(0, 2**31, n)
    raws = [
        bytes(store.serialize_cdr(
            js(header=hdr(stamp=tm(sec=int(sec[k]), nanosec=k), frame_id="base"),
               name=["x", "theta"], position=pos[k], velocity=np.zeros(2),
               effort=np.zeros(2)),
            "sensor_msgs/msg/JointState",
        ))
        for k in range(n)
    ]
    log = rng.integers(0, 50, n) if shuffle else np.arange(n)
    dec = TopicDecoder("/js", "sensor_msgs/msg/JointState", [("position", 0), ("position", 1)],
                       True, store)
    k = 0
    for m in cuts:
        # Each block its own buffer, with a gap before the first payload.
        part = raws[k : k + m]
        lens = np.array([len(r) for r in part], dtype=np.int64)
        offs = 7 + np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
        buf = np.frombuffer(bytes(7) + b"".join(part), dtype=np.uint8)
        dec.feed(Block(buf, offs, lens, log[k : k + m].astype(np.int64), expect))
        k += m
    assert dec.reason is None, dec.reason
    got_log, got_stamp, (x, theta) = dec.finish()
    order = np.argsort(log, kind="stable")
    np.testing.assert_array_equal(got_log, log[order])
    np.testing.assert_array_equal(got_stamp, (sec * 1_000_000_000 + np.arange(n))[order])
    assert x.tobytes() == pos[order, 0].tobytes()
    assert theta.tobytes() == pos[order, 1].tobytes()
    assert x.size == n and x.base is None
