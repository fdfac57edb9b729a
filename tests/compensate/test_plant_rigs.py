"""Compensators on the plain axis and rotary joint of issue 14 (the real EMPS and BAM rigs).

A ``pid`` rig follows the reference of a logged run (``drive``); the indices are the
tracking error's and the command's (fricq.compensate.evaluate, module notes).
"""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.compensate import COMPENSATORS, make_compensator
from fricq.compensate.evaluate import EvalConfig, compare, robustness, run, tune
from fricq.errors import ExitCode, UsageError
from fricq.io import read_log
from fricq.physics.plant import simulate_recording
from fricq.rig import FrictionParams, load_rig
from tests._cli import run_cli as cli

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
EMPS_LOG = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
BAM_LOG = FIX / "bam" / "2026-01-15_10h29m37.json"  # sin_time_square, kp 400
WHOLE = EvalConfig(window=None)


@pytest.fixture(scope="module")
def emps():
    return read_log(EMPS_LOG, FIX / "emps" / "map.toml"), load_rig(FIX / "emps" / "rig.toml")


@pytest.fixture(scope="module")
def bam():
    return read_log(BAM_LOG, FIX / "bam" / "map.toml"), load_rig(FIX / "bam" / "rig.toml")


@pytest.mark.parametrize(("name", "units"), [
    ("emps", {"position_iae": "mm s", "position_var": "mm^2", "control_norm": "A"}),
    ("bam", {"position_iae": "deg s", "position_var": "deg^2", "control_norm": "duty"}),
])
def test_without_compensation_the_tracking_error_is_finite_and_not_zero(name, units, request):
    rec, rig = request.getfixturevalue(name)
    r = run(rig, "none", config=WHOLE, drive=rec)
    ind = r.indices
    assert ind.stable and ind.units == units
    assert ind.angle_iae is None and ind.angle_var is None  # no rod on these rigs
    for v in (ind.position_iae, ind.position_var, ind.control_norm):
        assert v is not None and math.isfinite(v) and v > 0
    # the index is the measured tracking error of the whole log, in the rig's unit
    e = r.result.x_ref - r.result.x
    scale = 1e3 if name == "emps" else 180.0 / math.pi
    T = rig.controller.sample_time
    assert ind.position_iae == pytest.approx(np.sum(np.abs(e)) * scale * T, rel=1e-12)
    assert ind.control_norm == pytest.approx(np.sqrt(np.sum(r.result.u ** 2)), rel=1e-12)


def test_a_run_that_loses_its_reference_is_unstable(emps):
    # the seed-gain LuGre observer (k = 0.05 m/(N s), set for a cart's pushes of a few N)
    # on EMPS's pushes of hundreds of N: finite, but 21 m off a 0.2 m reference
    rec, rig = emps
    r = run(rig, "lugre", config=WHOLE, drive=rec)
    span = float(np.ptp(r.result.x_ref))
    assert np.max(np.abs(r.result.x_ref - r.result.x_true)) > 10 * span
    assert not r.indices.stable and r.indices.position_iae is None
    assert run(rig, "lugre", options={"k": 0.0}, config=WHOLE, drive=rec).indices.stable


def test_a_perfect_coulomb_compensator_tracks_like_the_frictionless_axis(emps):
    """Independent truth: with Coulomb-only plant friction, the true velocity as the
    estimate and no quantisation, ``u_f = Fc sgn(v)`` cancels the plant's friction
    wherever the axis slides. What is left are the ticks that start at rest (``sgn(v) =
    0``: no compensation, the contact holds), where the position is off the frictionless
    run's by at most the PD loop's dead band ``Fc / (beta kp)``; so ``int |x_c - x_0| dt
    <= Fc / (beta kp) * T_stick``, and the IAE differs by no more."""
    rec, rig0 = emps
    Fc = 20.0
    coulomb = FrictionParams(model="coulomb", Fs_pos=Fc, Fs_neg=Fc, Fc_pos=Fc, Fc_neg=Fc,
                             Fv_pos=0.0, Fv_neg=0.0)
    rig = replace(rig0, friction=coulomb,
                  sensors=replace(rig0.sensors, x_resolution=0.0, velocity_filter_hz=0.0),
                  controller=replace(rig0.controller, current_limit=0.0))  # no clip
    free = replace(rig, friction=coulomb.scaled(Fs_pos=0, Fs_neg=0, Fc_pos=0, Fc_neg=0))
    r0 = run(free, "none", config=WHOLE, drive=rec)
    rn = run(rig, "none", config=WHOLE, drive=rec)
    rc = run(rig, "coulomb", config=WHOLE, drive=rec)
    T = rig.controller.sample_time
    dead_band = Fc / (rig.mechanics.beta * rig.controller.kp)  # 14.6 um
    t_stick = np.count_nonzero(rc.result.v_true == 0.0) * T  # 0.09 s of 24.8 s
    bound = dead_band * t_stick * 1e3  # [mm s], 1.3e-3
    off = np.sum(np.abs(rc.result.x - r0.result.x)) * T * 1e3  # measured 6.3e-4
    assert off <= bound
    assert abs(rc.indices.position_iae - r0.indices.position_iae) <= bound
    # without it the axis lags by up to the dead band wherever it moves: 0.35 mm s
    assert rn.indices.position_iae - r0.indices.position_iae > 100 * bound


@pytest.mark.parametrize(("name", "iae", "x_end", "u2"), [
    # stored from main d4fe209, before the compensator entered the plant kernel
    ("bam", 2.061713381799564, 0.10124273200045232, 1252.6187717859102),
    ("emps", 0.012954324309813647, 0.0036127, 59103.04508836326),
])
def test_the_plant_without_a_compensator_is_unchanged(name, iae, x_end, u2, request):
    rec, rig = request.getfixturevalue(name)
    sim = simulate_recording(rig, rec)
    T = rig.controller.sample_time
    assert np.sum(np.abs(sim.x_ref - sim.x)) * T == pytest.approx(iae, rel=1e-12)
    assert sim.x[-1] == pytest.approx(x_end, rel=1e-12)
    assert np.sum(sim.u ** 2) == pytest.approx(u2, rel=1e-12)
    assert not sim.u_f.any()
    # "none" through the compensator path is the same run, bit for bit
    same = simulate_recording(rig, rec, compensator=make_compensator("none", rig.friction,
                                                                     rig.mechanics))
    assert np.array_equal(same.x, sim.x) and np.array_equal(same.u, sim.u)


def test_the_cart_comparison_is_unchanged():
    # stored from main d4fe209: run(Rig(), name, config=EvalConfig(12, 4)) on the seed rig
    from fricq.rig import Rig

    cmp = compare(Rig(), names=("none", "coulomb"), config=EvalConfig(duration=12, window=4))
    none, coulomb = cmp.results
    assert none.position_iae == pytest.approx(115.381254625, rel=1e-12)
    assert none.angle_iae == pytest.approx(2.3044482421875, rel=1e-12)
    assert coulomb.position_iae == pytest.approx(9.188781875, rel=1e-12)
    assert coulomb.control_norm == pytest.approx(36.37979422201041, rel=1e-12)
    assert none.units == {"angle_iae": "deg s", "angle_var": "deg^2",
                          "position_iae": "mm s", "position_var": "mm^2",
                          "control_norm": "A"}


def test_compare_on_bam_scores_every_compensator(bam):
    rec, rig = bam
    cmp = compare(rig, config=WHOLE, drive=rec)
    assert [r.name for r in cmp.results] == list(COMPENSATORS)
    none = cmp.results[0]
    for r in cmp.results:
        assert r.stable and r.position_iae is not None and r.angle_iae is None
    # the compensators do act (the table is not a copy of "none")
    assert len({r.position_iae for r in cmp.results}) == len(COMPENSATORS)
    assert cmp.to_dict()["config"]["window"] is None
    assert none.to_dict()["units"]["position_iae"] == "deg s"


def test_a_voltage_drive_gets_the_compensation_as_the_extra_duty_that_drives_it(bam):
    rec, rig = bam  # duty into 7.4 V: Fc takes the duty Fc R / (kt 7.4) while sliding
    sim = run(rig, "coulomb", config=WHOLE, drive=rec).result
    act, fc = rig.actuator, rig.friction.Fc_pos
    sliding = sim.xdot != 0.0
    assert np.abs(sim.u_f[sliding]) == pytest.approx(fc * act.R / (act.kt * act.supply),
                                                     rel=1e-12)
    assert not sim.u_f[~sliding].any()


def test_the_window_is_the_end_of_the_drive_log(bam):
    rec, rig = bam
    whole = run(rig, "none", config=WHOLE, drive=rec).indices
    last = run(rig, "none", config=EvalConfig(window=2.0), drive=rec).indices
    assert 0 < last.position_iae < whole.position_iae
    with pytest.raises(UsageError, match="longer than the drive log"):
        run(rig, "none", config=EvalConfig(window=10.0), drive=rec)


def test_robustness_and_tune_run_on_bam(bam):
    rec, rig = bam
    rb = robustness(rig, names=("coulomb",), cases={"nominal": (1.0, 1.0),
                                                     "Fc +20%": (1.2, 1.0)},
                    config=WHOLE, jobs=1, drive=rec)
    assert [r.label for r in rb.rows] == ["reference", "nominal", "Fc +20%"]
    assert all(r.stable and r.position_iae > 0 for r in rb.rows)
    with pytest.raises(UsageError, match="no angle_iae"):
        tune(rig, "coulomb", index="angle_iae", config=WHOLE, jobs=1, drive=rec)


def test_cli_compares_on_bam_and_sweeps(capsys, tmp_path):
    out_json = tmp_path / "c.json"
    code, out, err = cli(capsys, "compensate", "--rig", FIX / "bam" / "rig.toml",
                         "--drive", BAM_LOG, "--map", FIX / "bam" / "map.toml",
                         "--json", out_json)
    assert code == 0, err
    lines = out.splitlines()
    assert "rotary/voltage/pid" in lines[0]
    assert lines[2].split() == ["-", "-", "[deg", "s]", "[deg^2]", "[duty]"]
    none = lines[3].split()
    assert none[:3] == ["none", "-", "-"] and float(none[3]) > 0
    data = json.loads(out_json.read_text())
    assert data["drive"] == str(BAM_LOG)
    assert data["results"][0]["angle_iae"] is None
    code, out, err = cli(capsys, "compensate", "--rig", FIX / "bam" / "rig.toml",
                         "--drive", BAM_LOG, "--map", FIX / "bam" / "map.toml",
                         "--sweep", "cr.amplitude=0.5,1", "--window", "3", "--jobs", "1")
    assert code == 0, err
    assert "amplitude=0.5 " in out and "amplitude=1 " in out


@pytest.mark.parametrize(("rig", "args", "code", "needle"), [
    ("bam", [], ExitCode.USAGE, "give --drive LOG [--map MAP] (rig kind rotary/voltage/pid)"),
    ("emps", [], ExitCode.USAGE, "give --drive LOG [--map MAP] (rig kind axis/current/pid)"),
    ("dfki", ["--drive", FIX / "dfki" / "sysid_data_measured.csv", "--map",
              FIX / "dfki" / "map.toml"], ExitCode.INPUT_FAILED,
     "a replayed command has none (rig kind rotary/current/none)"),
    ("dfki", ["--driver", "sim", "--compensator", "coulomb"], ExitCode.INPUT_FAILED,
     "drives a cart's state feedback u = -K X; this rig has none (rig kind "
     "rotary/current/none)"),
    ("bam", ["--driver", "sim", "--compensator", "coulomb"], ExitCode.INPUT_FAILED,
     "(rig kind rotary/voltage/pid)"),
    ("emps", ["--drive", BAM_LOG, "--map", FIX / "bam" / "map.toml", "--duration", "3"],
     ExitCode.USAGE, "--duration: a run driven by --drive lasts its log"),
    ("emps", ["--drive", BAM_LOG, "--map", FIX / "bam" / "map.toml", "--plots", "{tmp}"],
     ExitCode.USAGE, "--plots: the figures show a cart's rod and rail"),
])
def test_refusals_are_one_line_with_the_rig_kind(capsys, tmp_path, rig, args, code, needle):
    args = [str(a).replace("{tmp}", str(tmp_path / "figs")) for a in args]
    got, out, err = cli(capsys, "compensate", "--rig", FIX / rig / "rig.toml", *args)
    assert got == code
    assert needle in err and len(err.strip().splitlines()) == 1 and not out


def test_a_drive_log_without_a_reference_is_refused(capsys, tmp_path):
    path = tmp_path / "noref.csv"
    path.write_text("t,i,x\n0,0,0\n0.001,0,0\n0.002,0,0\n")
    got, out, err = cli(capsys, "compensate", "--rig", FIX / "emps" / "rig.toml",
                        "--drive", path)
    assert got == ExitCode.INPUT_FAILED
    assert "map x_ref in the mapping file (rig kind axis/current/pid)" in err
    assert len(err.strip().splitlines()) == 1


def test_fricq_run_refuses_a_rig_without_state_feedback(capsys):
    got, _, err = cli(capsys, "run", "--rig", FIX / "bam" / "rig.toml", "--driver", "sim",
                      "--duration", "0.1")
    assert got == ExitCode.INPUT_FAILED
    assert "(rig kind rotary/voltage/pid)" in err and len(err.strip().splitlines()) == 1


def test_a_cart_under_state_feedback_is_not_driven_by_a_log(capsys):
    got, out, err = cli(capsys, "compensate", "--drive", BAM_LOG, "--map",
                        FIX / "bam" / "map.toml")
    assert got == ExitCode.USAGE and not out
    assert "--drive: a rig under state feedback is simulated from the seed's lean" in err
    assert "(rig kind cart/current/state_feedback)" in err
