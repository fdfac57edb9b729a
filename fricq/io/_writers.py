"""Write a recording as the logs a ROS rig would record (tests, benchmarks, examples).

Positions go out as ``sensor_msgs/JointState`` on ``/cart/joint_states`` (``position[0]`` =
x [m], ``position[1]`` = theta [rad], header stamp = log time = t), the command as
``std_msgs/Float64`` on ``/cart/current`` at every ``i_every``-th sample (a slower topic, as
drives often publish). :data:`BAG_MAPPING` reads them back.

Serialising millions of messages one by one through the typestore is slow, so each topic
serialises one template message and patches the numbers in place (the byte offsets are
found from sentinel values; the layout of these fixed-size messages never changes).
"""

from __future__ import annotations

import json
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from fricq.io.recording import Recording

__all__ = ["BAG_MAPPING", "JOINT_TOPIC", "CURRENT_TOPIC", "write_bag", "write_json_mcap"]

JOINT_TOPIC = "/cart/joint_states"
CURRENT_TOPIC = "/cart/current"
#: Mapping tables that read what :func:`write_bag` and :func:`write_json_mcap` write.
BAG_MAPPING: dict[str, dict[str, str]] = {
    "signals": {
        "i": f"{CURRENT_TOPIC}:data",
        "x": f"{JOINT_TOPIC}:position[0]",
        "theta": f"{JOINT_TOPIC}:position[1]",
    }
}
_SENTINELS = (1.0123456789e-300, 2.0123456789e-300, 3.0123456789e-300)


class _Template:
    """A serialised message whose float64 fields and stamp are patched in place."""

    def __init__(self, raw: bytes, n_values: int, little: bool, stamp: bool) -> None:
        self.buf = bytearray(raw)
        end = "<" if little else ">"
        self.fmt_d, self.fmt_i = end + "d", end + "I"
        self.offsets = [self._find(struct.pack(self.fmt_d, s)) for s in _SENTINELS[:n_values]]
        self.stamp = (
            self._find(struct.pack(self.fmt_i, 1234567) + struct.pack(self.fmt_i, 7654321))
            if stamp
            else -1
        )

    def _find(self, pattern: bytes) -> int:
        k = self.buf.find(pattern)
        if k < 0 or self.buf.find(pattern, k + 1) >= 0:  # pragma: no cover - layout guard
            msg = "template sentinel not found exactly once"
            raise RuntimeError(msg)
        return k

    def fill(self, ns: int, values: tuple[float, ...]) -> bytes:
        for off, v in zip(self.offsets, values, strict=True):
            struct.pack_into(self.fmt_d, self.buf, off, v)
        if self.stamp >= 0:
            struct.pack_into(self.fmt_i, self.buf, self.stamp, ns // 1_000_000_000)
            struct.pack_into(self.fmt_i, self.buf, self.stamp + 4, ns % 1_000_000_000)
        return bytes(self.buf)


def _templates(store: Any, ros1: bool, with_rod: bool) -> tuple[_Template, _Template]:
    names = store.types
    Header, Time = names["std_msgs/msg/Header"], names["builtin_interfaces/msg/Time"]
    JointState, Float64 = names["sensor_msgs/msg/JointState"], names["std_msgs/msg/Float64"]
    n = 2 if with_rod else 1
    stamp = Time(sec=1234567, nanosec=7654321)
    header = Header(seq=0, stamp=stamp, frame_id="") if ros1 else Header(stamp=stamp, frame_id="")
    js = JointState(
        header=header,
        name=["cart", "rod"][:n],
        position=np.array(_SENTINELS[:n]),
        velocity=np.array([], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
    )
    f64 = Float64(data=_SENTINELS[0])
    ser: Callable[[Any, str], bytes] = store.serialize_ros1 if ros1 else store.serialize_cdr
    raw_js = bytes(ser(js, "sensor_msgs/msg/JointState"))
    raw_f = bytes(ser(f64, "std_msgs/msg/Float64"))
    little = ros1 or raw_js[1] == 1  # CDR encapsulation byte 1: 1 = little endian
    return _Template(raw_js, n, little, True), _Template(raw_f, 1, little, False)


def _ns(t: np.ndarray) -> np.ndarray:
    return np.round(t * 1e9).astype(np.int64)


def _messages(rec: Recording, i_every: int) -> Iterator[tuple[bool, int, tuple[float, ...]]]:
    """Yield ``(is_joint, log_ns, values)`` in time order."""
    ns = _ns(rec.t).tolist()
    x = rec.x.tolist()
    theta = rec.theta.tolist() if rec.theta is not None else None
    i = rec.i.tolist()
    for k, stamp in enumerate(ns):
        yield True, stamp, ((x[k], theta[k]) if theta is not None else (x[k],))
        if k % i_every == 0:
            yield False, stamp, (i[k],)


def write_bag(rec: Recording, path: str | Path, *, kind: str, i_every: int = 2) -> Path:
    """Write `rec` as a ROS bag.

    Parameters
    ----------
    rec : Recording
        Signals to write (t [s], i, x, optional theta).
    path : str or Path
        Target ``.bag`` file (``kind="ros1"``) or ROS 2 bag folder (``"db3"``, ``"mcap"``);
        must not exist.
    kind : str
        ``"ros1"``, ``"db3"`` or ``"mcap"``.
    i_every : int
        The current topic carries every ``i_every``-th sample.

    Returns
    -------
    Path
        What was written.
    """
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    tj, tf = _templates(store, ros1, rec.theta is not None)
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        writer: Any = Writer1(path)
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        cj = writer.add_connection(JOINT_TOPIC, "sensor_msgs/msg/JointState", typestore=store)
        cf = writer.add_connection(CURRENT_TOPIC, "std_msgs/msg/Float64", typestore=store)
        for joint, ns, values in _messages(rec, i_every):
            if joint:
                writer.write(cj, ns, tj.fill(ns, values))
            else:
                writer.write(cf, ns, tf.fill(ns, values))
    return path


def write_json_mcap(rec: Recording, path: str | Path, *, i_every: int = 2) -> Path:
    """Write `rec` as a plain MCAP with JSON messages (same topics as :func:`write_bag`)."""
    from mcap.writer import Writer

    path = Path(path)
    schema_js = {
        "type": "object",
        "properties": {"header": {"type": "object"}, "position": {"type": "array"}},
    }
    schema_f = {"type": "object", "properties": {"data": {"type": "number"}}}
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="fricq")
        sj = w.register_schema("JointState", "jsonschema", json.dumps(schema_js).encode())
        sf = w.register_schema("Float64", "jsonschema", json.dumps(schema_f).encode())
        cj = w.register_channel(JOINT_TOPIC, "json", sj)
        cf = w.register_channel(CURRENT_TOPIC, "json", sf)
        for joint, ns, values in _messages(rec, i_every):
            if joint:
                stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
                body: dict[str, object] = {"header": {"stamp": stamp, "frame_id": ""},
                                           "position": list(values)}
                w.add_message(cj, log_time=ns, data=json.dumps(body).encode(), publish_time=ns)
            else:
                body = {"data": values[0]}
                w.add_message(cf, log_time=ns, data=json.dumps(body).encode(), publish_time=ns)
        w.finish()
    return path
