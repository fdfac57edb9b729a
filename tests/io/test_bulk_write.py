"""Fast writers (issue 16 item 2) and plain MCAP with CDR/ROS 1 channels (issue 17).

Written files are read back by ``read_log`` (what ``fricq identify`` calls) and compared bit
for bit; the MCAP is also read by the independent ``mcap`` package.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.errors import UsageError
from fricq.io import Recording, parse_mapping, read_log
from fricq.io._bulk_write import write_csv_columns, write_mcap, write_output

HARD = np.array([0.1, 1 / 3, 1e-300, 5e-324, 1.7976931348623157e308, -2.5e-7, 123456789.125,
                 2.0**-1074 * 3, 0.30000000000000004, 1e22, -1e-5, 7.0])


def _rec(n: int = 4000) -> Recording:
    rng = np.random.default_rng(3)
    t = 1_700_000_000.0 + np.arange(n) * 5e-4
    i = rng.standard_normal(n) * 10.0 ** rng.integers(-9, 9, n)
    i[: HARD.size] = HARD
    return Recording(t=t, i=i, x=0.01 * np.sin(np.arange(n) * 1e-3),
                     theta=rng.standard_normal(n) * 1e-3, xdot=rng.standard_normal(n),
                     thetadot=rng.standard_normal(n) * 1e-7)


def _same(a: Recording, b: Recording) -> None:
    assert a.signals().keys() == b.signals().keys()
    for k, v in a.signals().items():
        assert v.tobytes() == np.asarray(getattr(b, k), np.float64).tobytes(), k


def _engines() -> list[str]:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return ["auto", "repr"]
    return ["auto", "repr", "pyarrow"]


@pytest.mark.parametrize("engine", _engines())
def test_columnar_csv_reads_back_bit_identical(tmp_path: Path, engine: str) -> None:
    rec = _rec()
    p = tmp_path / "run.csv"
    write_csv_columns(rec, p, engine=engine)
    assert p.read_text().splitlines()[0] == "t,i,x,theta,xdot,thetadot"
    _same(rec, read_log(p))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=2, max_size=50))
def test_any_finite_float_survives_the_csv_round_trip(tmp_path_factory, values) -> None:
    n = len(values)
    rec = Recording(t=np.arange(n, dtype=np.float64), i=np.array(values), x=np.zeros(n) + 0.5)
    for engine in _engines():
        p = tmp_path_factory.mktemp("csv") / "v.csv"
        write_csv_columns(rec, p, engine=engine)
        back = read_log(p)
        # +0.0 and -0.0 are equal; every other value must come back bit for bit
        np.testing.assert_array_equal(back.i, rec.i)
        nz = rec.i != 0
        assert back.i[nz].tobytes() == rec.i[nz].tobytes()


def test_default_csv_is_pyarrows_text_and_streams_the_same(tmp_path: Path) -> None:
    pytest.importorskip("pyarrow")
    from fricq.io._bulk_write import open_csv_stream

    rec = _rec(150_000)  # several 65536-row blocks
    write_csv_columns(rec, tmp_path / "fast.csv")
    write_csv_columns(rec, tmp_path / "pa.csv", engine="pyarrow")
    assert (tmp_path / "fast.csv").read_bytes() == (tmp_path / "pa.csv").read_bytes()
    names = list(rec.signals())
    with open_csv_stream(tmp_path / "stream.csv", names) as stream:
        for start in range(0, rec.n_samples, 40_000):  # chunks that straddle the blocks
            stream.write([v[start : start + 40_000] for v in rec.signals().values()])
    assert (tmp_path / "stream.csv").read_bytes() == (tmp_path / "fast.csv").read_bytes()


def test_a_failed_stream_leaves_nothing(tmp_path: Path) -> None:
    from fricq.io._bulk_write import open_csv_stream

    target = tmp_path / "keep.csv"
    target.write_text("old")
    with pytest.raises(ValueError, match="columns"), \
            open_csv_stream(target, ["t", "i"]) as stream:
        stream.write([np.arange(3.0), np.zeros(3)])
        stream.write([np.arange(3.0)])  # one column short
    assert target.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["keep.csv"]


def test_simulate_to_file_streams_what_the_writers_write(tmp_path: Path) -> None:
    from fricq.physics.simulate import simulate_to_file
    from fricq.rig import Rig

    rig = Rig()
    for step in (1, 3):
        res, rec = simulate_to_file(rig, tmp_path / f"s{step}.csv", duration=40.0,
                                    log_step=step)
        full = res.to_recording()
        assert rec.n_samples == len(range(0, full.n_samples, step))
        assert rec.t.tobytes() == full.t[::step].tobytes()
        write_csv_columns(rec, tmp_path / f"w{step}.csv", engine="repr")
        _same(read_log(tmp_path / f"s{step}.csv"), read_log(tmp_path / f"w{step}.csv"))
        _same(rec, read_log(tmp_path / f"s{step}.csv"))
    _, rec_m = simulate_to_file(rig, tmp_path / "s.mcap", duration=5.0)
    _same(rec_m, read_log(tmp_path / "s.mcap"))


def test_mcap_reads_back_bit_identical_without_a_mapping(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    rec = _rec(70_000)  # more than one 65536-message chunk
    p = tmp_path / "run.mcap"
    write_mcap(rec, p)
    back = read_log(p)
    _same(rec, back)
    assert back.meta["decode"] == "bulk"
    with p.open("rb") as fh:  # an independent reader agrees on the structure
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary.statistics.message_count == rec.n_samples
        assert len(summary.chunk_indexes) == 2
        _, channel, message = next(iter(reader.iter_messages()))
    assert channel.topic == "/fricq/recording" and channel.message_encoding == "cdr"
    first = np.frombuffer(message.data[4:], dtype="<f8")
    np.testing.assert_array_equal(first, [v[0] for v in rec.signals().values()])


def test_parquet_by_extension_reads_back_bit_identical(tmp_path: Path) -> None:
    pytest.importorskip("pyarrow")
    rec = _rec()
    assert write_output(rec, tmp_path / "run.parquet") == "parquet"
    _same(rec, read_log(tmp_path / "run.parquet"))


def test_unknown_extension_and_failed_writes_leave_nothing(tmp_path: Path) -> None:
    rec = _rec(100)
    with pytest.raises(UsageError, match="must end in .csv, .parquet or .mcap"):
        write_output(rec, tmp_path / "run.txt")
    target = tmp_path / "keep.csv"
    target.write_text("old")
    bad = Recording(t=np.arange(3.0), i=np.zeros(3), x=np.zeros(3))
    object.__setattr__(bad, "x", "not an array")  # makes the writer fail mid-way
    with pytest.raises(Exception):  # noqa: B017, PT011 - any failure; the point is what is left
        write_csv_columns(bad, target, engine="repr")
    assert target.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["keep.csv"]


def test_simulate_writes_each_format_that_reads_back_the_same(tmp_path: Path, capsys) -> None:
    from fricq.cli import main

    outs = {}
    for ext in ("csv", "mcap"):
        out = tmp_path / f"sim.{ext}"
        code = main(["simulate", "--duration", "2", "-o", str(out), "--quiet"])
        assert code == 0, capsys.readouterr().err
        outs[ext] = read_log(out)
        assert json.loads(out.with_suffix(".json").read_text())
    _same(outs["csv"], outs["mcap"])


# ------------------------------------------------------- plain MCAP with CDR / ROS 1 channels


@pytest.mark.parametrize("encoding", ["cdr", "ros1"])
def test_plain_mcap_with_ros_encodings_reads_like_the_data(tmp_path: Path, encoding) -> None:
    from mcap.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    ros1 = encoding == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    Vector3 = store.types["geometry_msgs/msg/Vector3"]
    Float64 = store.types["std_msgs/msg/Float64"]
    n = 300
    t_ns = 1_000_000_000 + np.arange(n, dtype=np.int64) * 1_000_000
    x = np.sin(np.arange(n) * 0.01)
    cur = np.cos(np.arange(n) * 0.02)
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    p = tmp_path / "plain.mcap"
    with p.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        kind = "ros1msg" if ros1 else "ros2msg"
        sv = w.register_schema("geometry_msgs/Vector3" if ros1 else "geometry_msgs/msg/Vector3",
                               kind, b"float64 x\nfloat64 y\nfloat64 z")
        sf = w.register_schema("std_msgs/Float64" if ros1 else "std_msgs/msg/Float64", kind,
                               b"float64 data")
        cv = w.register_channel("/pos", encoding, sv)
        cf = w.register_channel("/cur", encoding, sf)
        for k in range(n):
            ns = int(t_ns[k])
            w.add_message(cv, log_time=ns, publish_time=ns, data=bytes(ser(
                Vector3(x=float(x[k]), y=0.0, z=0.0), "geometry_msgs/msg/Vector3")))
            w.add_message(cf, log_time=ns, publish_time=ns, data=bytes(ser(
                Float64(data=float(cur[k])), "std_msgs/msg/Float64")))
        w.finish()
    m = parse_mapping({"signals": {"i": "/cur:data", "x": "/pos:x"}})
    rec = read_log(p, m)
    assert rec.meta["decode"] == "bulk"
    assert rec.x.tobytes() == x.tobytes() and rec.i.tobytes() == cur.tobytes()
    np.testing.assert_allclose(rec.t - rec.t[0], (t_ns - t_ns[0]) * 1e-9, atol=1e-12)
