"""Rig kinds (issue 14) and the rig-value checks of issue 18."""

import math
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.errors import RigError
from fricq.rig import (
    CONTROLLER_KINDS,
    RIG_KINDS,
    Rig,
    dump_rig,
    load_rig,
    rig_from_dict,
)

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures"


def test_older_rig_files_keep_their_meaning():
    assert Rig().kind == "cart/current/state_feedback"
    emps = load_rig(FIX / "emps" / "rig.toml")  # m = 0, no kind: a plain axis, as before
    assert emps.kind == "axis/current/state_feedback"
    assert emps.mechanics.M == 95.1


@pytest.mark.parametrize(("name", "kind"), [
    ("emps", "axis/current/pid"), ("dfki", "rotary/current/none"),
    ("bam", "rotary/voltage/pid"),
])
def test_real_rig_fixtures_load_and_dump_back(tmp_path, name, kind):
    rig = load_rig(FIX / "realdata" / name / "rig.toml")
    assert rig.kind == kind
    again = tmp_path / "rig.toml"
    again.write_text(dump_rig(rig))
    assert load_rig(again).to_dict() == rig.to_dict()


def test_drive_force_of_a_voltage_motor_has_its_back_emf():
    rig = rig_from_dict({"rig": {"kind": "rotary", "J": 0.01},
                         "actuator": {"kind": "voltage", "input": "duty", "kt": 0.5,
                                      "R": 2.0, "supply": 10.0},
                         "controller": {"kind": "none"}})
    # kt (duty supply - kt w) / R = 0.5 (0.4 * 10 - 0.5 * 2) / 2
    assert rig.drive_force(0.4, 2.0) == pytest.approx(0.75)
    # the stall torque of the same duty, and zero at the no-load speed V / kt
    assert rig.drive_force(0.4, 0.0) == pytest.approx(1.0)
    assert rig.drive_force(0.4, 8.0) == pytest.approx(0.0)


def test_gravity_of_a_rotary_joint_pulls_towards_hanging():
    rig = rig_from_dict({"rig": {"kind": "rotary", "J": 0.01, "mgl": 2.0, "beta": 1.0},
                         "controller": {"kind": "none"}})
    assert rig.applied_force(0.0, math.pi / 2, 0.0) == pytest.approx(-2.0)
    assert rig.applied_force(0.5, -math.pi / 2, 0.0) == pytest.approx(2.5)


@pytest.mark.parametrize(("data", "key"), [
    ({"rig": {"kind": "rotary", "J": 0.1}, "controller": {"kind": "state_feedback"}},
     "controller.kind"),
    ({"rig": {"kind": "rotary"}, "controller": {"kind": "none"}}, "rig.J"),
    ({"rig": {"kind": "rotary", "J": 0.1, "M": 2.0}, "controller": {"kind": "none"}},
     "rig.M"),
    ({"rig": {"kind": "axis", "m": 0.2}}, "rig.m"),
    ({"rig": {"kind": "cart", "m": 0.0}}, "rig.m"),
    ({"rig": {"kind": "axis", "mgl": 1.0}}, "rig.mgl"),
    ({"rig": {"kind": "hexapod"}}, "rig.kind"),
    ({"actuator": {"kind": "voltage", "kt": 0.3, "R": 4.0}}, "actuator.kind"),
    ({"rig": {"kind": "axis"}, "actuator": {"kind": "voltage", "R": 4.0},
      "controller": {"kind": "none"}}, "actuator.kt"),
    ({"rig": {"kind": "axis"}, "actuator": {"kind": "voltage", "kt": 0.3, "R": 4.0,
                                            "input": "duty"},
      "controller": {"kind": "none"}}, "actuator.supply"),
    ({"actuator": {"kind": "current", "kt": 0.3}}, "actuator.kt"),
    ({"rig": {"kind": "axis"}, "controller": {"kind": "pid"}}, "controller.kp"),
    ({"controller": {"kind": "pid", "kp": 1.0}}, "controller.kind"),
    ({"controller": {"kind": "lqg"}}, "controller.kind"),
    ({"rig": {"L": 0.0}}, "rig.L"),
    ({"rig": {"beta": 0.0}}, "rig.beta"),
    ({"rig": {"beta": -32.0}}, "rig.beta"),
    ({"controller": {"sample_time": 1e-9}}, "controller.sample_time"),
    ({"controller": {"sample_time": 1e9}}, "controller.sample_time"),
])
def test_impossible_rigs_are_refused_naming_the_key_once(data, key):
    with pytest.raises(RigError) as info:
        rig_from_dict(data, source="bad.toml")
    text = str(info.value)
    assert info.value.key == key
    assert text.startswith(f"bad.toml: {key}: ")
    assert text.count(key) == 1, text  # issue 18: "rig.Mass: rig.Mass: unknown key"
    assert "\n" not in text


def test_unknown_key_is_named_once():
    with pytest.raises(RigError) as info:
        rig_from_dict({"rig": {"Mass": 3.0}}, source="r.toml")
    assert str(info.value).count("rig.Mass") == 1


@pytest.mark.parametrize("content", [
    "[rig]\nM = 3.0 # masse à vide\n".encode("latin-1"),
    bytes(range(256)) * 4,
])
def test_non_utf8_rig_files_give_one_line_naming_the_file(tmp_path, content):
    path = tmp_path / "rig.toml"
    path.write_bytes(content)
    with pytest.raises(RigError) as info:
        load_rig(path)
    assert str(info.value).startswith(f"{path}: not UTF-8 text (byte 0x")
    assert path.read_bytes() == content


def test_a_folder_is_not_a_rig_file(tmp_path):
    with pytest.raises(RigError, match="not a regular file"):
        load_rig(tmp_path)


_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**30, 10**30),
    st.booleans(), st.text(max_size=8), st.sampled_from(RIG_KINDS + CONTROLLER_KINDS),
    st.lists(st.floats(-1e3, 1e3), max_size=5),
)
_KEYS = st.sampled_from(["kind", "M", "m", "L", "J", "beta", "mgl", "g", "kt", "R",
                         "supply", "input", "kp", "kd", "ki", "K", "sample_time",
                         "current_limit", "model", "Fc_pos", "Fs_pos", "x_resolution"])
_TABLES = st.sampled_from(["rig", "actuator", "controller", "friction", "sensors"])


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(_TABLES, st.dictionaries(_KEYS, _VALUES, max_size=5), max_size=4))
def test_rig_parser_accepts_or_refuses_in_one_line(data):
    """Any table content: a valid rig that dumps and loads back, or a RigError naming a
    key once; never another exception."""
    try:
        rig = rig_from_dict(data, source="fuzz.toml")
    except RigError as err:
        text = str(err)
        assert "\n" not in text and text.startswith("fuzz.toml: ")
        if err.key:
            assert text.count(f"{err.key}: ") == 1
        return
    assert rig_from_dict(tomllib.loads(dump_rig(rig))).to_dict() == rig.to_dict()
    assert 1e-6 <= rig.controller.sample_time <= 60.0
    assert rig.mechanics.beta > 0
    if rig.mechanics.has_rod:
        assert rig.mechanics.L > 0 and rig.mechanics.M > 0


def test_an_axis_stated_by_m_0_states_its_force_constant_as_a_stated_kind_does(tmp_path):
    # README's own spelling of a plain axis (m = 0) took the seed cart's 32.396 N/A
    from fricq.errors import RigError

    path = tmp_path / "axis.toml"
    path.write_text("[rig]\nm = 0\nM = 95.1\n")
    with pytest.raises(RigError, match="rig.beta"):
        load_rig(path)
    path.write_text("[rig]\nm = 0\nM = 95.1\nbeta = 35.15\n")
    assert load_rig(path).kind == "axis/current/state_feedback"
