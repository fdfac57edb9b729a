"""MATLAB files (EMPS v5 record, a v7.3/HDF5 file) and plain JSON MCAP edge cases."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fricq.errors import InputError
from fricq.io import inspect_log, parse_mapping, read_log

from .conftest import digest

EMPS = parse_mapping({"signals": {"t": "t", "i": "vir", "x": "qm"}, "units": {"i": "V"}})


def test_emps_mat_record_reads_as_a_plain_axis(copy_of) -> None:
    p = copy_of("emps/DATA_EMPS.mat")
    before = digest(p)
    rec = read_log(p, EMPS, min_samples=1000)
    assert rec.n_samples == 24841 and rec.theta is None
    assert rec.sample_time == pytest.approx(1e-3, rel=1e-3)
    assert -1e-4 < rec.x.min() and rec.x.max() == pytest.approx(0.2464, abs=1e-3)
    assert -4.4 < rec.i.min() < rec.i.max() < 4.2  # vir, volts
    assert rec.meta["scalars"]["gtau"] == pytest.approx(35.15065188248547)
    names = {c.name for c in inspect_log(p).channels}
    assert {"t", "qm", "qg", "vir", "gtau"} <= names
    assert digest(p) == before


def test_mat_names_a_missing_variable(copy_of) -> None:
    p = copy_of("emps/DATA_EMPS.mat")
    with pytest.raises(
        InputError, match=r"variable 'i' missing \(found: gtau, kp, kv, qg, qm, t, vir\)"
    ):
        read_log(p)


def _write_v73(path: Path, **arrays: np.ndarray) -> None:
    h5py = pytest.importorskip("h5py")
    with h5py.File(path, "w", userblock_size=512) as fh:
        for k, v in arrays.items():
            fh[k] = np.asarray(v).T  # MATLAB stores column-major: HDF5 sees the transpose
    with path.open("r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by fricq tests".ljust(116))


def test_mat_v73_hdf5_files_read_with_matrix_columns(tmp_path: Path) -> None:
    t = np.arange(100) * 0.01
    y = np.column_stack([np.sin(t), np.cos(t)])  # MATLAB 100 x 2
    p = tmp_path / "run73.mat"
    _write_v73(p, t=t[:, None], u=(t * 2)[:, None], y=y)
    rec = read_log(
        p, parse_mapping({"signals": {"t": "t", "i": "u", "x": "y[0]", "theta": "y[1]"}})
    )
    np.testing.assert_allclose(rec.x, np.sin(t))
    np.testing.assert_allclose(rec.theta, np.cos(t))
    np.testing.assert_allclose(rec.i, 2 * t)


def _json_mcap(path: Path, encoding: str = "json", n: int = 10) -> Path:
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        sid = w.register_schema("S", "jsonschema", b"{}")
        cid = w.register_channel("/axis", encoding, sid)
        for k in range(n):
            body = {"cmd": 0.1 * k, "joint": {"pos": [0.01 * k, 0.0]}}
            w.add_message(
                cid, log_time=1000 + k * 1_000_000, data=json.dumps(body).encode(), publish_time=0
            )
        w.finish()
    return path


def test_json_mcap_reads_nested_fields_on_log_time(tmp_path: Path) -> None:
    p = _json_mcap(tmp_path / "a.mcap")
    m = parse_mapping({"signals": {"i": "/axis:cmd", "x": "/axis:joint.pos[0]"}})
    rec = read_log(p, m)
    np.testing.assert_allclose(rec.x, 0.01 * np.arange(10))
    np.testing.assert_allclose(rec.t, 1e-6 + np.arange(10) * 1e-3)
    assert rec.meta["time_base"] == "log"
    (ch,) = inspect_log(p).channels
    assert ch.fields == ("cmd", "joint.pos[i]") and ch.count == 10


def test_mcap_with_an_unsupported_encoding_is_rejected(tmp_path: Path) -> None:
    p = _json_mcap(tmp_path / "cbor.mcap", encoding="cbor")
    m = parse_mapping({"signals": {"i": "/axis:cmd", "x": "/axis:joint.pos[0]"}})
    with pytest.raises(InputError, match="unsupported serialisation 'cbor' on /axis"):
        read_log(p, m)


def test_truncated_mcap_is_rejected(tmp_path: Path) -> None:
    p = _json_mcap(tmp_path / "a.mcap", n=200)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(p.read_bytes()[:-300])
    m = parse_mapping({"signals": {"i": "/axis:cmd", "x": "/axis:joint.pos[0]"}})
    with pytest.raises(InputError, match="cut.mcap: truncated or damaged MCAP"):
        read_log(cut, m)


def test_truncated_ros2_mcap_is_rejected(copy_of) -> None:
    p = copy_of("rosbag2/rosbag2_tests/resources/mcap/cdr_test/cdr_test_0.mcap")
    cut = p.with_name("cut.mcap")
    cut.write_bytes(p.read_bytes()[:5000])
    m = parse_mapping(
        {"signals": {"i": "/test_topic:float64_value", "x": "/test_topic:int32_value"}}
    )
    with pytest.raises(InputError, match="cut.mcap: truncated or damaged"):
        read_log(cut, m)


def test_header_stamps_that_stop_after_100_messages_are_an_input_error(tmp_path: Path) -> None:
    from mcap.writer import Writer

    p = tmp_path / "stamps.mcap"
    with p.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        cid = w.register_channel("/axis", "json", w.register_schema("S", "jsonschema", b"{}"))
        for k in range(150):
            body: dict = {"cmd": 0.1 * k, "pos": 0.01 * k}
            if k < 100:  # the first 100 carry a header stamp, the rest do not
                body["header"] = {"stamp": {"sec": 1, "nanosec": k * 1000}}
            ns = 1000 + k * 1_000_000
            w.add_message(cid, log_time=ns, data=json.dumps(body).encode(), publish_time=ns)
        w.finish()
    m = parse_mapping({"signals": {"i": "/axis:cmd", "x": "/axis:pos"}})
    with pytest.raises(InputError) as err:
        read_log(p, m)
    text = str(err.value)
    assert text.startswith(str(p)) and "\n" not in text
    assert "message 101 on /axis: header stamp missing" in text


def test_a_zstd_corrupt_plain_mcap_chunk_is_an_input_error(tmp_path: Path) -> None:
    from mcap.writer import CompressionType, Writer

    p = tmp_path / "z.mcap"
    with p.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="", library="test")
        cid = w.register_channel("/axis", "json", w.register_schema("S", "jsonschema", b"{}"))
        for k in range(2000):
            body = {"cmd": float(np.sin(k)), "pos": float(np.cos(k * 0.3))}
            w.add_message(cid, log_time=1000 + k * 10**6, data=json.dumps(body).encode(),
                          publish_time=0)
        w.finish()
    raw = bytearray(p.read_bytes())
    at = raw.find(b"zstd") + 40  # inside the first chunk's compressed records
    raw[at : at + 16] = bytes(16)
    p.write_bytes(bytes(raw))
    m = parse_mapping({"signals": {"i": "/axis:cmd", "x": "/axis:pos"}})
    with pytest.raises(InputError, match="truncated or damaged MCAP"):
        read_log(p, m)
