"""The three real rigs of issue 14 against their publishers (docs/realdata.md).

The fixtures are small pieces of the public sets (fixtures/realdata/ATTRIBUTION.md); the
tests that need the full sets skip when ``<repo>/../shared/realdata`` is absent.
"""

from pathlib import Path

import numpy as np
import pytest

from fricq.identify import identify
from fricq.io import read_log
from fricq.rig import load_rig
from fricq.validate import validate

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
SHARED = next((p for p in (ROOT.parent / "shared" / "realdata",
                           ROOT.parent.parent / "shared" / "realdata") if p.is_dir()), None)
#: XL330 firmware P law: duty = kp_fw (4096 / 2 pi) / (256 * 885) (goal - position) (BAM)
XL330_ERROR_GAIN = (4096 / (2 * np.pi)) / (256 * 885)


@pytest.fixture(scope="module")
def emps():
    return (read_log(EMPS_MAT, FIX / "emps" / "map.toml"),
            load_rig(FIX / "emps" / "rig.toml"))


def test_emps_identification_matches_the_published_asymmetric_model(emps):
    rec, rig = emps
    rep = identify(rec, rig, methods=("karnopp_ls",),
                   options={"karnopp_ls": {"fs": 1000.0, "estimate_mass": True,
                                           "n_boot": 0}}, fs_search=False)
    p = rep.methods["karnopp_ls"].params
    # Janot et al. 2019, Script_IDIM_LS_Asym_Fric.m: M 95.154, FC+ 20.144, FC- 20.628,
    # FV+ 166.71, FV- 240.42; another pipeline moves these by about 1 % (SOURCE.md)
    assert p["M"] == pytest.approx(95.154, rel=0.005)
    assert p["Fc_pos"] == pytest.approx(20.144, rel=0.03)
    assert p["Fc_neg"] == pytest.approx(20.628, rel=0.03)
    assert p["Fv_pos"] == pytest.approx(166.71, rel=0.03)
    assert p["Fv_neg"] == pytest.approx(240.42, rel=0.03)


def test_emps_published_model_in_its_pd_loop_tracks_as_published(emps):
    rec, rig = emps  # the rig file carries the published asymmetric friction and M
    r = validate(rec, rig, rig.friction)
    assert r.mode == "closed"
    # the publisher's simulation: position relative error 0.0138 % (symmetric model)
    rel = np.linalg.norm(r.trajectory.x_sim - rec.x) / np.linalg.norm(rec.x)
    assert rel < 1.38e-4
    assert r.kstep_rmse_x is not None and r.kstep_s == pytest.approx(0.05, rel=0.01)


def test_bam_json_log_reads_the_firmware_p_law():
    path = FIX / "bam" / "2026-01-15_10h29m14.json"
    rec = read_log(path, FIX / "bam" / "map.toml")
    run = rec.meta["run"]
    assert (run["kp"], run["trajectory"], run["vin"]) == (400, "sin_sin", 7.4)
    assert rec.x_ref is not None and rec.xdot is not None
    assert -1.0 <= rec.i.min() < 0 < rec.i.max() <= 1.0  # a signed duty, not a register
    e = rec.x_ref - rec.x
    slope = float(np.sum(e * rec.i) / np.sum(e * e))
    assert slope == pytest.approx(run["kp"] * XL330_ERROR_GAIN, rel=0.01)


def test_bam_published_model_in_the_servo_loop_swings_like_the_log():
    path = FIX / "bam" / "2026-01-15_10h29m37.json"  # sin_time_square, kp 400
    rec = read_log(path, FIX / "bam" / "map.toml")
    rig = load_rig(FIX / "bam" / "rig.toml")
    r = validate(rec, rig, rig.friction)
    assert r.mode == "closed"
    assert r.amplitude_x.sim == pytest.approx(r.amplitude_x.real, rel=0.10)
    assert r.period_s.sim == pytest.approx(r.period_s.real, rel=0.05)


def test_dfki_log_reads_as_a_rotary_joint_and_replays_open_loop():
    rec = read_log(FIX / "dfki" / "sysid_data_measured.csv", FIX / "dfki" / "map.toml")
    assert rec.n_samples == 1170 and rec.sample_time == pytest.approx(3.334e-3, rel=0.01)
    rig = load_rig(FIX / "dfki" / "rig.toml")
    r = validate(rec, rig, rig.friction)
    assert r.mode == "open" and r.kstep_rmse_x is not None
    assert np.isfinite(r.rmse_x) and np.isfinite(r.kstep_rmse_x)


@pytest.mark.skipif(SHARED is None, reason="needs ../shared/realdata")
def test_every_bam_run_logs_its_gain_through_the_p_law():
    runs = sorted((SHARED / "rhoban-bam-xl330" / "raw").glob("*.json"))
    assert len(runs) == 16
    for path in runs:
        rec = read_log(path, FIX / "bam" / "map.toml")
        run = rec.meta["run"]
        if run["trajectory"] == "lift_and_drop":
            continue  # the torque is off for most of it
        e = rec.x_ref - rec.x
        live = np.abs(rec.i) < 0.95  # below the duty limit
        slope = float(np.sum(e[live] * rec.i[live]) / np.sum(e[live] ** 2))
        assert slope == pytest.approx(run["kp"] * XL330_ERROR_GAIN, rel=0.05), path.name


@pytest.mark.skipif(SHARED is None, reason="needs ../shared/realdata")
@pytest.mark.filterwarnings("ignore:.*gap")
def test_dfki_gravity_run_shows_another_arm_than_the_published_text():
    """docs/realdata.md: the gravity-compensation log's torque is m cx g sin(q) with
    m cx = 0.338 kg m, not the 0.1022 of sysid_system_identification.txt."""
    path = SHARED / "dfki-simple-pendulum" / "gravity_compensation_data_measured.csv"
    rec = read_log(path, FIX / "dfki" / "map.toml")
    A = np.column_stack([9.81 * np.sin(rec.x), np.ones(rec.n_samples)])
    (mcx, _), *_ = np.linalg.lstsq(A, rec.i, rcond=None)
    assert mcx == pytest.approx(0.338, rel=0.02)
    assert abs(mcx - 0.1022) > 0.2


def test_dfki_regression_runs_when_the_turn_guard_would_leave_too_few_samples():
    """The DFKI swing is mostly turns (79 % of the analysis samples lie within a filter
    window of a reversal or a pause of its 0.0029 rad encoder): the guarded regression has
    too few samples in one direction, so the guard is dropped with a warning (before, every
    fold failed and benchmarks/realdata.py stopped)."""
    rec = read_log(FIX / "dfki" / "sysid_data_measured.csv", FIX / "dfki" / "map.toml")
    rig = load_rig(FIX / "dfki" / "rig.toml")
    first = rec.select(rec.t < rec.t[0] + 0.5 * rec.duration)
    rep = identify(first, rig, methods=("karnopp_ls",), fs_search=False,
                   options={"karnopp_ls": {"edge_s": 0.1, "n_boot": 0}})
    res = rep.methods["karnopp_ls"]
    assert res.status == "ok", res.reason
    assert any("turn guard was not applied" in w for w in res.warnings)
    assert res.diagnostics["n_near_turns"] == 0


@pytest.mark.parametrize(("rig_dir", "log", "position", "torque"), [
    ("bam", FIX / "bam" / "2026-01-15_10h29m37.json", "rad", "N m"),
    ("emps", EMPS_MAT, "m", "N")])
def test_the_validation_json_names_the_units_of_its_measures(rig_dir, log, position, torque):
    # a joint's RMSE and amplitudes are rad and its friction N m: the JSON said neither
    from fricq.validate.files import validate_log

    rig = FIX / rig_dir / "rig.toml"
    d = validate_log(log, [rig], rig_path=rig, map_path=FIX / rig_dir / "map.toml").to_dict()
    u = d["units"]
    assert u["rmse_x"] == u["amplitude_x"] == u["kstep_rmse_x"] == position
    assert u["friction.Fc_pos"] == torque and u["period_s"] == "s"
    measures = next(iter(d["models"].values()))
    assert {k for k in measures if isinstance(measures[k], float | dict)
            and k != "friction"} <= set(u)
    assert {f"friction.{k}" for k in measures["friction"] if k != "model"} <= set(u)
    assert u["friction.sigma0"] == ("N m/rad" if position == "rad" else "N/m")
