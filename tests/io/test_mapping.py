"""The mapping file: parsing, validation with RigError naming the key, field paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fricq.errors import RigError
from fricq.io import load_mapping, parse_mapping
from fricq.io.mapping import format_field_path, parse_field_path, split_topic_field

GOOD = """
[signals]
t = "time"
i = "/cart/current:data"
x = "/cart/joint_states:position[0]"
theta = "/cart/joint_states:position[1]"
[units]
x = "mm"
theta = "counts"
[options]
time = "header"
theta_zero = "hanging"
theta_resolution = 0.001
x_sign = -1
i_scale = 2.5
x_offset = 0.01
"""


def test_load_mapping_reads_every_table(tmp_path: Path) -> None:
    p = tmp_path / "m.toml"
    p.write_text(GOOD)
    m = load_mapping(p)
    assert m.signals["x"] == "/cart/joint_states:position[0]"
    assert m.units == {"x": "mm", "theta": "counts"}
    assert (m.time, m.theta_zero) == ("header", "hanging")
    assert m.resolution == {"theta": 0.001}
    assert m.sign == {"x": -1.0} and m.scale == {"i": 2.5} and m.offset == {"x": 0.01}
    assert m.unit("i") == "A"  # unmapped units default to SI


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"signal": {}}, "signal"),
        ({"signals": {"y": "col"}}, "signals.y"),
        ({"signals": {"x": ""}}, "signals.x"),
        ({"signals": {"x": "/topic:pos[0"}}, "signals.x"),
        ({"units": {"x": "furlong"}}, "units.x"),
        ({"units": {"i": "kA"}}, "units.i"),
        ({"units": {"x": "counts"}}, "units.x"),
        ({"options": {"time": "wall"}}, "options.time"),
        ({"options": {"theta_zero": "down"}}, "options.theta_zero"),
        ({"options": {"colour": 1}}, "options.colour"),
        ({"options": {"x_sign": 2}}, "options.x_sign"),
        ({"options": {"x_resolution": -1.0}}, "options.x_resolution"),
        ({"options": {"i_scale": "big"}}, "options.i_scale"),
        ({"options": {"max_nonfinite_fraction": 2}}, "options.max_nonfinite_fraction"),
        # keys that would be accepted and ignored (issue 18)
        ({"options": {"i_scale": 0}}, "options.i_scale"),
        ({"options": {"t_scale": 0.0}}, "options.t_scale"),
        ({"options": {"x_scale": -2.0}}, "options.x_scale"),
        ({"options": {"t_sign": -1}}, "options.t_sign"),
        ({"options": {"x_resolution": 1e-6}}, "options.x_resolution"),
        ({"units": {"x": "mm"}, "options": {"x_resolution": 1e-6}}, "options.x_resolution"),
    ],
)
def test_parse_mapping_rejects_bad_keys_naming_the_key(data: dict, key: str) -> None:
    with pytest.raises(RigError) as info:
        parse_mapping(data, source="m.toml")
    assert info.value.key == key
    assert "\n" not in str(info.value) and str(info.value).startswith("m.toml: " + key)


def test_an_unknown_unit_message_lists_the_known_units() -> None:
    with pytest.raises(RigError, match=r"unknown unit 'inch' for x \(known: m \| mm"):
        parse_mapping({"units": {"x": "inch"}})


def test_load_mapping_reports_invalid_toml_and_missing_files(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text("[signals\n")
    with pytest.raises(RigError, match="not valid TOML"):
        load_mapping(p)
    with pytest.raises(RigError, match=r"cannot read mapping file \(No such file"):
        load_mapping(tmp_path / "none.toml")


def test_field_paths_parse_names_and_indices() -> None:
    assert parse_field_path("position[0]") == ("position", 0)
    assert parse_field_path("pose.pose.position.x") == ("pose", "pose", "position", "x")
    assert parse_field_path("a[1][2].b") == ("a", 1, 2, "b")
    assert split_topic_field("/cart/js:position[-1]") == ("/cart/js", ("position", -1))
    for bad in ("", "a..b", "a[", "a[x]", "1a", "a.[0]"):
        with pytest.raises(ValueError, match="bad field path"):
            parse_field_path(bad)


names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True)
segments = st.tuples(names, st.lists(st.integers(-5, 50), max_size=3))


@given(st.lists(segments, min_size=1, max_size=4))
def test_field_paths_survive_a_format_parse_round_trip(segs: list) -> None:
    path = tuple(p for name, idx in segs for p in (name, *idx))
    assert parse_field_path(format_field_path(path)) == path


@given(st.text(max_size=20))
def test_the_field_path_parser_accepts_or_raises_value_error_only(text: str) -> None:
    try:
        path = parse_field_path(text)
    except ValueError:
        return
    assert parse_field_path(format_field_path(path)) == path


def test_t_scale_and_t_offset_change_the_time_stamps_of_a_table(tmp_path: Path) -> None:
    from fricq.io import read_log

    p = tmp_path / "ms.csv"
    p.write_text("t,i,x\n" + "\n".join(f"{k},0.1,{k * 1e-3}" for k in range(100)) + "\n")
    plain = read_log(p)
    scaled = read_log(p, parse_mapping({"options": {"t_scale": 1e-3, "t_offset": 2.0}}))
    np.testing.assert_allclose(scaled.t, plain.t * 1e-3 + 2.0)
    np.testing.assert_array_equal(scaled.x, plain.x)


def test_a_mapping_that_is_a_pipe_or_nested_deeply_is_one_named_error(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "map.toml"
    os.mkfifo(fifo)
    with pytest.raises(RigError, match="map.toml: not a regular file"):
        load_mapping(fifo)  # would wait for a writer forever
    deep = tmp_path / "deep.toml"
    deep.write_text("[options]\nx = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(RigError, match="deep.toml: not valid TOML"):
        load_mapping(deep)
