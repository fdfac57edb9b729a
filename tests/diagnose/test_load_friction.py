"""``load_dependent_friction``: a Coulomb level that grows with the transmitted drive force.

Truth is the independent plant's (benchmarks/plant2, case S12: mu |F_drive| on top of its
Coulomb levels, shares no code with fricq) and, for the drive torque of a voltage-driven
servo, BAM's own torque law on its fixture runs (fixtures/realdata/bam, ATTRIBUTION.md).
"""

from pathlib import Path

import numpy as np
import pytest

from fricq.diagnose import diagnose
from fricq.diagnose.catalogue import EFFECTS, Context, drive_force
from fricq.diagnose.rigs import plant_mechanics, plant_weak_data, simulate_plant_effects
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import (
    Actuator,
    Controller,
    FrictionParams,
    Mechanics,
    Rig,
    Sensors,
    load_rig,
    stated_keys,
)
from tests.diagnose.plant2_records import diagnosis as _diagnosis

ROOT = Path(__file__).resolve().parents[2]
BAM = ROOT / "fixtures" / "realdata" / "bam"
BAM_LOG = BAM / "2026-01-15_10h29m14.json"
#: The fixture's two kp-400 runs (sin_sin, sin_time_square)
BAM_LOGS = (BAM_LOG, BAM / "2026-01-15_10h29m37.json")
#: BAM's published m4 for the XL330 (Rhoban/bam ``params/xl330/m4.json`` at HEAD
#: 1b5a1ce, Apache-2.0; ../shared/realdata/rhoban-bam-xl330/SOURCE.md): its motor
#: constants and load-dependent terms
M4 = {"kt": 0.3861709980035537, "R": 3.402572641173151, "q_offset": 0.02807245876562081,
      "load_friction_base": 0.06803357334088644,
      "load_friction_stribeck": 0.07381180834784251,
      "dtheta_stribeck": 2.5577016869227474, "alpha": 0.7601158768377835}
def test_catalogue_entry_is_a_dimensionless_positive_coefficient():
    eff = EFFECTS["load_dependent_friction"]
    assert eff.parameters == ("mu",)
    lo, hi = eff.ranges["mu"]
    assert lo == 0.0 and hi == 1.0


def test_load_friction_on_the_independent_plant_is_named_with_mu_within_30_percent(
        tmp_path_factory):
    res, truth = _diagnosis(tmp_path_factory, "heavy-500-obs1", "S12")
    assert res.findings, res.evidence
    first = res.findings[0]
    assert first.effect == "load_dependent_friction", [f.effect for f in res.findings]
    assert first.parameters["mu"] == pytest.approx(truth["parameters"]["mu"], rel=0.3)


def test_null_of_the_independent_plant_names_no_load_friction(tmp_path_factory):
    res, _truth = _diagnosis(tmp_path_factory, "heavy-500-obs1", "N0")
    assert res.verdict == "nothing_missing", res.evidence
    named = {n for f in res.findings for n in (f.effect, *f.alternatives)}
    assert "load_dependent_friction" not in named


@pytest.mark.skipif(not BAM_LOG.exists(), reason="BAM fixture absent")
def test_drive_force_of_a_duty_servo_is_bams_motor_torque():
    # BAM's torque law (bam/dynamixel/actuator.py): kt (duty vin - kt w) / R, with w the
    # weak form's own smoothed speed; the load the friction grows with is this torque, not
    # the voltage command alone
    rig = load_rig(BAM / "rig.toml")
    rec = read_log(BAM_LOG, BAM / "map.toml")
    wd = plant_weak_data(rec, rig, hold=0.5)
    act = rig.actuator
    ctx = Context(mech=plant_mechanics(rig), Fc=0.01, current=wd.i)
    duty = np.interp(wd.t, rec.t, np.asarray(rec.i))
    expected = act.kt * (duty * act.supply - act.kt * wd.v) / act.R
    assert np.allclose(drive_force(wd, ctx), expected, rtol=1e-9, atol=1e-9)
    # the back-EMF is a sizeable part of it on these swings (not a rounding term)
    emf = np.abs(expected - act.kt * duty * act.supply / act.R)
    assert np.sqrt(np.mean(emf**2)) > 0.1 * np.sqrt(np.mean(expected**2))


def test_closed_loop_resimulation_holds_the_load_friction():
    # an open-loop replay (controller none) of a constant drive F against Coulomb Fc and
    # viscous Fv: the steady speed is (F - Fc) / Fv, and with the load friction
    # (F - Fc - mu F) / Fv (a current drive: no back-EMF)
    rig = Rig(mechanics=Mechanics(kind="axis", M=0.1, m=0.0, beta=2.0),
              sensors=Sensors(x_resolution=0.0, velocity_filter_hz=0.0),
              controller=Controller(kind="none", sample_time=0.001),
              actuator=Actuator(kind="current"))
    t = np.arange(3000) * 0.001
    rec = Recording(t=t, i=np.full(t.size, 1.5), x=np.zeros_like(t), theta=np.zeros_like(t))
    fr = FrictionParams(model="coulomb", Fc_pos=0.5, Fc_neg=0.5, Fs_pos=0.5, Fs_neg=0.5,
                        Fv_pos=1.0, Fv_neg=1.0)
    F, mu = 3.0, 0.2
    speeds = []
    for eff in ([], [("load_dependent_friction", {"mu": mu})]):
        tk, x, skipped = simulate_plant_effects(rig, rec, fr, eff, Fc=0.5)
        assert not skipped
        speeds.append((x[-1] - x[-1001]) / (tk[-1] - tk[-1001]))
    assert speeds[0] == pytest.approx(F - 0.5, rel=1e-3)
    assert speeds[1] == pytest.approx(F - 0.5 - mu * F, rel=1e-3)


def _m4_mu(recs, rig):
    """BAM m4's load term as fricq's mu: its ``(load_friction_base + load_friction_stribeck
    e^-|w/w_s|^alpha) |tau_ext - tau_motor|`` (bam/model.py, compute_frictions; tau_motor
    from m4's own kt and R, tau_ext the 0.49 kg, 0.1 m pendulum's gravity) regressed
    through the origin on fricq's gear load ``|-mgl sin(x) - tau_drive|`` (`rig`'s kt, R
    and mgl) over the moving samples."""
    act, m4 = rig.actuator, M4
    load, ours = [], []
    for rec in recs:
        duty, w, q = (np.asarray(a, dtype=float) for a in (rec.i, rec.xdot, rec.x))
        motor = m4["kt"] * (duty * act.supply - m4["kt"] * w) / m4["R"]
        ext = -0.49 * 9.81 * 0.1 * np.sin(q + m4["q_offset"])
        st = np.exp(-np.abs(w / m4["dtheta_stribeck"]) ** m4["alpha"])
        gear = np.abs(ext - motor)
        moving = np.abs(w) > 0.05
        load.append(((m4["load_friction_base"] + m4["load_friction_stribeck"] * st)
                     * gear)[moving])
        drive = act.kt * (duty * act.supply - act.kt * w) / act.R
        ours.append(np.abs(-rig.mechanics.mgl * np.sin(q) - drive)[moving])
    L, T = np.concatenate(load), np.concatenate(ours)
    return float(L @ T / (T @ T))


def _kp400_pool():
    """The fixture's two kp-400 runs, J and mgl calibrated on both as the planted
    benchmark does, and the keys the rig file (and the calibration) states."""
    from benchmarks.diagnose.planted import calibrated

    rig_path = BAM / "rig.toml"
    recs = [read_log(p, BAM / "map.toml") for p in BAM_LOGS]
    given = stated_keys(rig_path)
    rig, _meta = calibrated(recs, load_rig(rig_path), given)
    return recs, rig, given | {"rig.J", "rig.mgl"}


@pytest.mark.skipif(not all(p.exists() for p in BAM_LOGS), reason="BAM fixture absent")
def test_bam_servo_names_load_friction_near_the_published_m4():
    # the two kp-400 runs pooled, J and mgl calibrated as the planted benchmark does: BAM's
    # own friction rises with the servo's load (its m4-m6 models); mu against m4's load
    # term in fricq's torque units
    recs, rig, given = _kp400_pool()
    res = diagnose(recs, rig, n_boot=19, given=given)
    assert res.findings, res.evidence
    first = res.findings[0]
    assert first.effect == "load_dependent_friction", [f.effect for f in res.findings]
    assert first.parameters["mu"] == pytest.approx(_m4_mu(recs, rig), rel=0.3)


@pytest.mark.skipif(not all(p.exists() for p in BAM_LOGS), reason="BAM fixture absent")
def test_a_planted_payload_keeps_the_servos_own_load_friction():
    # the fixture's kp-400 pool with a 2 Fc payload concealed in its duty (the planted
    # benchmark's plant()): the payload is named first, within 30 % of the planted mass,
    # and the record's own load friction still follows it (within 30 % of BAM m4's term)
    # although it is an alternative of the payload's exact twin, the force constant: the
    # payload did not absorb it (issue 14: a planted record keeps the untouched findings)
    from benchmarks.diagnose.planted import plant

    recs, rig, given = _kp400_pool()
    wf = diagnose(recs, rig, n_boot=0, given=given).baseline["weak_form"]
    fc = 0.5 * (abs(wf["Fc_pos"]) + abs(wf["Fc_neg"]))
    planted, truth = plant(recs, rig, "payload_mass", 2.0, fc, "bampool-400")
    res = diagnose(planted, rig, n_boot=19, given=given)
    found = {f.effect: f.parameters for f in res.findings}
    assert res.findings[0].effect == "payload_mass", list(found)
    assert found["payload_mass"]["delta_M"] == pytest.approx(truth["delta_M"], rel=0.3)
    assert "load_dependent_friction" in found, list(found)
    assert found["load_dependent_friction"]["mu"] == pytest.approx(_m4_mu(recs, rig),
                                                                     rel=0.3)


def test_concealment_under_a_load_friction_is_exact_for_that_model():
    # planted.plant's command u' for a model with mu |F_ext - D| sgn(v): its drive less
    # that friction, plus the planted force, is the untouched command's, sample by sample
    from benchmarks.diagnose.planted import _conceal
    from fricq.diagnose.rigs import back_emf, drive_gain, known_force

    rig = load_rig(BAM / "rig.toml")
    rng = np.random.default_rng(0)
    x, v = rng.uniform(-1.5, 1.5, 500), rng.normal(0.0, 2.0, 500)
    u, fe = rng.normal(0.0, 0.3, 500), rng.normal(0.0, 0.05, 500)
    mu = 0.18
    emf, ext = back_emf(rig, v), known_force(rig, x, v) - back_emf(rig, v)

    def net(cmd):
        drive = drive_gain(rig) * cmd + emf
        return drive - mu * np.sign(v) * np.abs(ext - drive)

    u2 = _conceal(rig, x, v, u, fe, mu)
    assert np.allclose(net(u2) + fe, net(u), rtol=0, atol=1e-12)
    # without a load friction it is the plain u - F_e / g
    assert np.allclose(_conceal(rig, x, v, u, fe, 0.0), u - fe / drive_gain(rig))
