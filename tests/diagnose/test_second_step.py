"""The steps after the first finding: a term the plant lacks must not follow a correct one.

Truth is the independent plant's (benchmarks/plant2, case S12: mu |F_drive| on top of its
Coulomb levels, a current loop of its chain between the logged command and the force; it
shares no code with fricq). The load friction's one coefficient cannot hold the command's
rectified chatter that the current loop smooths away: the braking quadrant reads lower, and
the rest of that misfit was named a 0.13-0.18 kg payload after it on 10 of 10 60 s seeds
(select.accepted_signals).
"""

import dataclasses

import pytest

import benchmarks.plant2.cases as plant2_cases
from fricq.diagnose.pipeline import _baseline
from fricq.diagnose.select import build_equations, fit_one
from fricq.io import read_log
from fricq.rig import load_rig, stated_keys
from tests.diagnose.plant2_records import DURATION
from tests.diagnose.plant2_records import diagnosis as _diagnosis

#: What a 5 % gain error or a mass is confounded with after a load friction: none of it is
#: in the plant, so none may follow
_NOT_IN_PLANT = {"payload_mass", "force_constant_error", "presliding", "stribeck"}


def test_no_false_term_follows_the_load_friction(tmp_path_factory):
    res, truth = _diagnosis(tmp_path_factory, "heavy-500-obs1", "S12")
    effects = [f.effect for f in res.findings]
    assert effects and effects[0] == "load_dependent_friction", effects
    assert res.findings[0].parameters["mu"] == pytest.approx(truth["parameters"]["mu"], rel=0.3)
    assert not _NOT_IN_PLANT & set(effects[1:]), effects


def _quadrants(tmp_path, combo: str, seed: int = 7) -> tuple[float, float]:
    """The accepted load friction's (driving, braking) coefficients on a 20 s S12 record."""
    csv, _truth, rig_path = plant2_cases.write(tmp_path, combo, "S12", seed=seed,
                                               duration=DURATION)
    base = _baseline(read_log(csv), load_rig(rig_path), None, stated_keys(rig_path))
    fit = fit_one("load_dependent_friction", base.wd, base.eq, select_until=base.t_sel,
                  q=base.q, Fs=base.Fs)
    eq = build_equations(base.wd, base.mech, [fit], select_until=base.t_sel,
                         Fc=base.eq.ctx.Fc)
    c = eq.base_coef("cart")
    assert c.size == base.eq.cart_X.shape[1] + 2  # one column per quadrant
    return float(c[-2]), float(c[-1])


def test_the_quadrants_read_one_mu_when_the_command_is_the_force(tmp_path, monkeypatch):
    # the same rig and chain without its current loop: the logged command is the applied
    # force, and both quadrants read the plant's one mu (0.3)
    combo = plant2_cases.COMBOS["heavy-500-obs1"]
    bare = dataclasses.replace(combo, name="heavy-500-obs1-bare",
                               chain=dataclasses.replace(combo.chain, current_lag_s=0.0))
    monkeypatch.setitem(plant2_cases.COMBOS, bare.name, bare)
    drive, brake = _quadrants(tmp_path, bare.name)
    assert drive == pytest.approx(0.3, rel=0.05)
    assert brake == pytest.approx(0.3, rel=0.1)


def test_a_current_loop_lowers_the_braking_quadrant_only(tmp_path):
    # the chain's 0.3 ms current loop: the driving quadrant still reads mu, the braking one
    # reads the command's rectified chatter less, which one coefficient could not hold
    drive, brake = _quadrants(tmp_path, "heavy-500-obs1")
    assert drive == pytest.approx(0.3, rel=0.05)
    assert brake < 0.85 * drive

