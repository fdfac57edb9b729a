"""Every number identify and validate state carries the unit of the rig's coordinate.

A rotary joint's friction is a torque [N m], its viscous coefficient N m s/rad and its
speeds rad/s; the numbers are SI either way (issue 14: "units must match the kind"). The
DFKI pendulum fixture (fixtures/realdata/ATTRIBUTION.md) is a real rotary record.
"""

from pathlib import Path

import pytest

from fricq.identify import identify
from fricq.io import read_log
from fricq.report.identify_text import format_identify
from fricq.report.validate_report import format_validation
from fricq.rig import load_rig
from fricq.units import ANGULAR, LINEAR, axis_units
from fricq.validate import validate

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "realdata" / "dfki"


@pytest.fixture(scope="module")
def dfki():
    return (read_log(FIX / "sysid_data_measured.csv", FIX / "map.toml"),
            load_rig(FIX / "rig.toml"))


def test_axis_units_name_a_torque_about_a_joint_and_a_force_along_an_axis():
    assert axis_units("rotary") is ANGULAR and axis_units("cart") is LINEAR
    assert axis_units("axis") is LINEAR
    assert [ANGULAR.of(k) for k in ("Fc_pos", "Fs_neg", "Fv_pos", "DV", "M")] == [
        "N m", "N m", "N m s/rad", "rad/s", "kg m^2"]
    assert [LINEAR.of(k) for k in ("Fc_pos", "Fv_neg", "DV", "M")] == [
        "N", "N s/m", "m/s", "kg"]
    assert LINEAR.of("not_a_parameter") == ""


def test_identify_on_a_rotary_record_states_torques_and_angular_speeds(dfki):
    rec, rig = dfki
    rep = identify(rec, rig, methods=("karnopp_ls",),
                   options={"karnopp_ls": {"n_boot": 0}}, fs_search=False)
    d = rep.to_dict()
    units = {k: p["unit"] for k, p in d["model"]["parameters"].items()}
    assert units == {"Fs_pos": "N m", "Fs_neg": "N m", "Fc_pos": "N m", "Fc_neg": "N m",
                     "Fv_pos": "N m s/rad", "Fv_neg": "N m s/rad", "DV": "rad/s"}
    assert d["methods"]["karnopp_ls"]["units"]["Fv_pos"] == "N m s/rad"
    text = format_identify(d)
    assert "N s/m" not in text and " m/s" not in text
    assert "N m s/rad" in text and "rad/s" in text
    # the analysis-rate rule speaks of the joint's angle, not metres
    rule = rep.methods["karnopp_ls"].diagnostics["rate_rule"]
    assert " rad per sample" in rule and "rad/s" in rule


def test_validate_on_a_rotary_record_shows_milliradians_and_radians(dfki):
    rec, rig = dfki
    res = validate(rec, rig, rig.friction, name="rig")
    text = format_validation([res], axis_units(rig.mechanics.kind))
    assert "ampl x [mrad]" in text and "[mm]" not in text
    assert f"position RMSE {res.rmse_x:.4g} rad," in text
