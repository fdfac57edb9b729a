"""Property tests of the ``.frqlog`` and mapping parsers: any input gives a result or a
named fricq error (InputError/RigError) -- never another exception, never a hang."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fricq.errors import FricqError, InputError, RigError
from fricq.io import parse_mapping, read_log
from fricq.io.frqlog import COLUMNS, END_MARKER, RECORD, header_columns, read_ticks
from fricq.io.mapping import load_mapping

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

json_leaf = st.one_of(st.none(), st.booleans(), st.integers(-(10**400), 10**400),
                      st.floats(allow_nan=False), st.text(max_size=8))
json_value = st.recursive(json_leaf, lambda c: st.one_of(
    st.lists(c, max_size=4), st.dictionaries(st.text(max_size=6), c, max_size=4)),
    max_leaves=20)


def _row(k: int) -> tuple:
    t = k * 500_000
    return (k, 0, 1, t, t, t, 0, 0, -1, k, k, k, -k, 1e-4 * k, 0.01, 0.0, 0.0, 0.0, 0.0,
            0.1 * math.sin(k), 0.0, 0.0)


def _log(header: dict, n: int = 40, footer: bytes | None = b'{"stop_reason": "done"}\n'
         ) -> bytes:
    head = json.dumps(header).encode() + b"\n"
    body = b"".join(RECORD.pack(*_row(k)) for k in range(n))
    tail = END_MARKER.ljust(RECORD.size, b"\0") + footer if footer is not None else b""
    return head + body + tail


GOOD_HEADER = {"frqlog": 1, "record_size": RECORD.size, "columns": header_columns()}


def _read(path: Path) -> None:
    try:
        read_log(path)
    except FricqError as err:
        assert "\n" not in str(err) and path.name in str(err)


def test_the_reference_log_reads(tmp_path):
    p = tmp_path / "ok.frqlog"
    p.write_bytes(_log(GOOD_HEADER))
    rec = read_log(p)
    assert rec.n_samples == 40
    np.testing.assert_allclose(rec.t, np.arange(40) * 5e-4)


@SETTINGS
@given(key=st.sampled_from(["frqlog", "record_size", "columns", "rig", "truth", "config"]),
       value=json_value)
def test_any_header_value_is_read_or_named(tmp_path, key, value):
    p = tmp_path / "h.frqlog"
    p.write_bytes(_log({**GOOD_HEADER, key: value}))
    _read(p)


@SETTINGS
@given(column=st.integers(0, len(COLUMNS) - 1),
       field=st.sampled_from(["name", "type", "unit"]), value=json_value)
def test_any_column_entry_is_read_or_named(tmp_path, column, field, value):
    cols = header_columns()
    cols[column] = {**cols[column], field: value}
    p = tmp_path / "c.frqlog"
    p.write_bytes(_log({**GOOD_HEADER, "columns": cols}))
    _read(p)


@SETTINGS
@given(footer=st.one_of(json_value.map(lambda v: json.dumps(v).encode()),
                        st.binary(max_size=300)),
       extra=st.binary(max_size=64))
def test_any_footer_or_trailing_bytes_are_read_or_named(tmp_path, footer, extra):
    p = tmp_path / "f.frqlog"
    p.write_bytes(_log(GOOD_HEADER, footer=footer) + extra)
    _read(p)


@SETTINGS
@given(depth=st.integers(60, 200_000))
def test_deep_nesting_is_an_error_not_a_recursion(tmp_path, depth):
    text = json.dumps({**GOOD_HEADER, "config": "@"}).replace(
        '"@"', "[" * depth + "]" * depth)
    p = tmp_path / "d.frqlog"
    p.write_bytes(text.encode() + b"\n" + b"".join(RECORD.pack(*_row(k)) for k in range(5)))
    if depth > 64:
        with pytest.raises(InputError, match="nested"):
            read_ticks(p)
    else:
        read_ticks(p)


@SETTINGS
@given(cut=st.integers(0, 3000), flips=st.lists(st.tuples(st.integers(0, 10**6),
                                                          st.integers(1, 255)), max_size=8))
def test_truncated_or_flipped_logs_are_read_or_named(tmp_path, cut, flips):
    data = bytearray(_log(GOOD_HEADER))
    for at, x in flips:
        data[at % len(data)] ^= x
    p = tmp_path / "t.frqlog"
    p.write_bytes(bytes(data[: len(data) - cut]))
    _read(p)


def test_a_huge_command_value_is_read_as_a_number(tmp_path):
    data = bytearray(_log(GOOD_HEADER))
    start = data.index(b"\n") + 1
    off = start + 3 * RECORD.size + struct.calcsize("<IHHqqqqiiIIii" + "d" * 6)
    data[off:off + 8] = struct.pack("<d", 1e308)
    p = tmp_path / "big.frqlog"
    p.write_bytes(bytes(data))
    rec = read_log(p)
    assert rec.i.max() == 1e308


# -- the mapping parser -------------------------------------------------------------

tables = st.dictionaries(
    st.sampled_from(["signals", "units", "options", "extra"]),
    st.one_of(json_value, st.dictionaries(
        st.sampled_from(["t", "i", "x", "theta", "xdot", "thetadot", "time", "theta_zero",
                         "t_scale", "t_offset", "t_sign", "i_scale", "x_sign",
                         "x_resolution", "gap_factor", "max_nonfinite_fraction", "zz"]),
        json_value, max_size=5)),
    max_size=3)


@settings(max_examples=100, deadline=None)
@given(data=tables)
def test_any_mapping_table_is_accepted_or_refused_with_the_key(data):
    try:
        m = parse_mapping(data, source="m.toml")
    except RigError as err:
        assert "\n" not in str(err) and str(err).startswith("m.toml: ")
        return
    # accepted: every number is finite, every scale positive, and t is never negated
    assert all(k > 0 and math.isfinite(k) for k in m.scale.values())
    assert "t" not in m.sign and set(m.sign.values()) <= {1.0, -1.0}


@SETTINGS
@given(raw=st.binary(max_size=200))
def test_any_mapping_file_bytes_are_read_or_named(tmp_path, raw):
    p = tmp_path / "map.toml"
    p.write_bytes(raw)
    try:
        load_mapping(p)
    except RigError as err:
        assert "\n" not in str(err) and "map.toml" in str(err)


def _table(tmp_path: Path) -> Path:
    p = tmp_path / "log.csv"
    t = np.arange(200) * 0.001
    rows = (f"{float(a)!r},{float(np.sin(a))!r},{float(a) * 2!r}" for a in t)
    p.write_text("t,i,x\n" + "\n".join(rows) + "\n")
    return p


def test_t_scale_and_t_offset_take_effect(tmp_path):
    p = _table(tmp_path)
    rec = read_log(p, parse_mapping({"options": {"t_scale": 1e-3, "t_offset": 5.0}}))
    np.testing.assert_allclose(rec.t, np.arange(200) * 1e-6 + 5.0)


@pytest.mark.parametrize("key", ["t_scale", "i_scale", "x_scale"])
@pytest.mark.parametrize("value", [0, -1.0])
def test_a_zero_or_negative_scale_is_refused_with_its_key(key, value):
    with pytest.raises(RigError, match=f"options.{key}: must be > 0"):
        parse_mapping({"options": {key: value}})


def test_time_cannot_be_negated():
    with pytest.raises(RigError, match="options.t_sign"):
        parse_mapping({"options": {"t_sign": -1}})
