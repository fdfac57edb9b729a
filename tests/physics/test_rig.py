import math

import pytest

from fricq.errors import RigError
from fricq.rig import SEED_K, FrictionParams, Rig, dump_rig, load_rig, rig_from_dict


def test_defaults_are_the_seed_rig():
    rig = Rig()
    assert (rig.mechanics.M, rig.mechanics.m, rig.mechanics.L) == (3.22, 0.23, 0.3302)
    assert (rig.mechanics.J, rig.mechanics.beta) == (0.0079, 32.396)
    assert rig.controller.K == SEED_K
    assert rig.controller.sample_time == 0.5e-3
    f = rig.friction
    assert (f.Fs_neg, f.Fs_pos, f.Fc_neg, f.Fc_pos, f.Fv_neg, f.Fv_pos, f.DV) == (
        10, 6, 9, 5, 25, 30, 0.002)


def test_dumped_rig_loads_back_identical(tmp_path):
    rig = Rig(friction=FrictionParams(model="lugre", Fc_pos=1.5, Fs_pos=2.0))
    path = tmp_path / "rig.toml"
    path.write_text(dump_rig(rig))
    back = load_rig(path)
    assert back.to_dict() == rig.to_dict()


@pytest.mark.parametrize("name", ["bam", "emps", "dfki"])
def test_a_real_rig_dumps_back_identical_and_names_the_keys_it_does_not_use(tmp_path, name):
    # the resolved rig holds every key: a servo's printed the seed cart's gains K bare
    from pathlib import Path

    rig = load_rig(Path(__file__).parents[2] / "fixtures" / "realdata" / name / "rig.toml")
    text = dump_rig(rig)
    (tmp_path / "rig.toml").write_text(text)
    assert load_rig(tmp_path / "rig.toml").to_dict() == rig.to_dict()
    lines = text.splitlines()
    controller = "no controller (the command is replayed)" if name == "dfki" else \
        "a pid controller"
    assert next(ln for ln in lines if ln.startswith("K = ")).endswith(
        f"# unused: {controller}")
    kp = next(ln for ln in lines if ln.startswith("kp = "))
    assert ("unused" in kp) == (name == "dfki")
    assert next(ln for ln in lines if ln.startswith("theta_resolution = ")).endswith(
        "# unused: no rod angle on " + ("a plain axis" if name == "emps" else "a rotary joint"))
    # the rod's keys on rigs without one, and a current drive's gain under a voltage drive
    # (BAM's force is kt (V - kt v) / R); J is the joint's own inertia on a rotary joint
    marked = {ln.split(" = ")[0] for ln in lines if "# unused: " in ln}
    assert {"L", "pivot_viscous", "pivot_coulomb"} <= marked
    assert ("J" in marked) == (name == "emps")
    assert ("beta" in marked) == (name == "bam")


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"rig": {"mass": 3.0}}, "rig.mass"),
        ({"rig": {"M": -1.0}}, "rig.M"),
        ({"rig": {"M": math.nan}}, "rig.M"),
        ({"rig": {"m": math.inf}}, "rig.m"),
        ({"sensors": {"x_resolution": -1e-5}}, "sensors.x_resolution"),
        ({"sensors": {"command_delay": 2.0}}, "sensors.command_delay"),
        ({"sensors": {"command_delay": -1.5}}, "sensors.command_delay"),
        ({"sensors": {"command_delay": "5 ms"}}, "sensors.command_delay"),
        ({"sensors": {"command_delay": math.nan}}, "sensors.command_delay"),
        ({"controller": {"K": [1, 2, 3]}}, "controller.K"),
        ({"controller": {"sample_time": 0.0}}, "controller.sample_time"),
        ({"friction": {"model": "dahl"}}, "friction.model"),
        ({"friction": {"Fs_pos": 4.0, "Fc_pos": 5.0}}, "friction.Fs_pos"),
        ({"friction": {"Fc_neg": "9"}}, "friction.Fc_neg"),
    ],
)
def test_bad_rig_values_are_rejected_naming_the_key(data, key):
    with pytest.raises(RigError, match=key.replace(".", r"\.")) as info:
        rig_from_dict(data, source="bad.toml")
    assert info.value.key == key
    assert "\n" not in str(info.value)


def test_command_delay_takes_either_sign_and_loads_back(tmp_path):
    # the logged command's timing [s]: late (> 0) or early (< 0, a position read late)
    assert Rig().sensors.command_delay == 0.0
    for d in (-0.0159, 0.003, -1.0, 1.0):
        rig = rig_from_dict({"sensors": {"command_delay": d}})
        assert rig.sensors.command_delay == d
        path = tmp_path / "rig.toml"
        path.write_text(dump_rig(rig))
        assert load_rig(path).sensors.command_delay == d


def test_unknown_table_is_rejected():
    with pytest.raises(RigError, match=r"unknown table \[motor\]"):
        rig_from_dict({"motor": {}})


def test_missing_and_malformed_rig_files_give_one_line_errors(tmp_path):
    with pytest.raises(RigError, match="cannot read rig file"):
        load_rig(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig\nM = 1")
    with pytest.raises(RigError, match="not valid TOML"):
        load_rig(bad)


def test_nan_in_toml_file_is_rejected(tmp_path):
    path = tmp_path / "nan.toml"
    path.write_text("[friction]\nFc_pos = nan\n")
    with pytest.raises(RigError, match=r"friction\.Fc_pos: must be finite"):
        load_rig(path)
