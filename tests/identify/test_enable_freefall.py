"""Friction of the BAM servo from a free fall (torque off), against BAM's published m1."""

from dataclasses import replace
from pathlib import Path

import pytest

from fricq.identify import identify
from fricq.io import load_mapping, read_log
from fricq.rig import load_rig

BAM = Path(__file__).resolve().parents[2] / "fixtures" / "realdata" / "bam"
LIFT_AND_DROP = BAM / "lift_and_drop" / "2026-01-15_10h28m17.json"
#: BAM m1 at commit af22604 (shared/realdata/rhoban-bam-xl330/SOURCE.md)
M1_COULOMB, M1_VISCOUS = 0.0069660, 0.010495  # N m, N m s/rad


def _karnopp(rec, rig):
    # --offset: one symmetric Coulomb level and a constant torque (the free fall settles a
    # little off the encoder's zero, which would otherwise split Fc+ from Fc-)
    rep = identify(rec, rig, methods=("karnopp_ls",), fs_search=False,
                   options={"karnopp_ls": {"offset": True}})
    return rep.methods["karnopp_ls"]


@pytest.fixture(scope="module")
def free_fall():
    rec = read_log(LIFT_AND_DROP, load_mapping(BAM / "map.toml"))
    t_off = float(rec.t[~rec.enable][0])
    return rec.between(t_off, float(rec.t[-1])), load_rig(BAM / "rig.toml")


def test_the_free_fall_gives_bam_m1_friction_within_its_own_intervals(free_fall):
    rec, rig = free_fall
    assert rec.disabled_fraction == 1.0
    fit = _karnopp(rec, rig)
    lo, hi = fit.intervals["Fc_pos"]
    assert lo <= M1_COULOMB <= hi
    assert fit.params["Fc_pos"] > 0
    for side in ("pos", "neg"):
        assert fit.params[f"Fv_{side}"] > 0
        lo, hi = fit.intervals[f"Fv_{side}"]
        assert lo <= M1_VISCOUS <= hi


def test_ignoring_the_flag_turns_the_back_emf_into_negative_viscous_friction(free_fall):
    rec, rig = free_fall
    on, off = _karnopp(rec, rig), _karnopp(replace(rec, enable=None), rig)
    act = rig.actuator
    braking = act.kt ** 2 / act.R  # N m s/rad: the back-EMF of a drive wrongly held on
    for side in ("pos", "neg"):
        assert off.params[f"Fv_{side}"] < 0
        # the back-EMF torque -kt^2 w / R is what the viscous estimate absorbed; not exact,
        # the regression's velocity is filtered, the back-EMF's is the logged speed
        shift = on.params[f"Fv_{side}"] - off.params[f"Fv_{side}"]
        assert shift == pytest.approx(braking, rel=0.1)
