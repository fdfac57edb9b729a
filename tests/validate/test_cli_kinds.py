"""``rig show``, ``simulate`` and ``validate`` on the rig kinds of the real fixtures."""

import json
from pathlib import Path

import numpy as np

from fricq.io import read_log
from tests._cli import run_cli as run

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"


def test_rig_show_prints_the_kind(capsys):
    code, out, _ = run(capsys, "rig", "show", "--rig", FIX / "bam" / "rig.toml")
    assert code == 0
    first = out.splitlines()[0]
    assert first.startswith("# kind: rotary/voltage/pid: rotary joint (J = 0.0065432")
    assert "PWM duty of 7.4 V" in first and "closed-loop poles" not in out
    code, out, _ = run(capsys, "rig", "show")
    assert out.startswith("# kind: cart/current/state_feedback") and "poles" in out


def test_simulate_reruns_a_pid_axis_on_its_logged_reference(capsys, tmp_path):
    out_csv = tmp_path / "emps_sim.csv"
    code, _, err = run(capsys, "simulate", "--rig", FIX / "emps" / "rig.toml", "--drive",
                       EMPS_MAT, "--map", FIX / "emps" / "map.toml", "-o", out_csv)
    assert code == 0, err
    sim = read_log(out_csv)
    real = read_log(EMPS_MAT, FIX / "emps" / "map.toml")
    assert sim.x_ref is not None and sim.n_samples == real.n_samples
    # the published model in its PD loop: within 20 um of the measured axis all along
    assert np.max(np.abs(sim.x - real.x)) < 2e-5
    truth = json.loads(out_csv.with_suffix(".json").read_text())
    assert truth["kind"] == "axis/current/pid"


def test_simulate_a_plant_rig_needs_a_drive_log(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--rig", FIX / "bam" / "rig.toml", "-o",
                       tmp_path / "x.csv")
    assert code != 0 and "--drive" in err


def test_validate_a_servo_log_prints_rmse_and_k_step(capsys, tmp_path):
    log = FIX / "bam" / "2026-01-15_10h29m37.json"
    code, out, err = run(capsys, "validate", log, "--map", FIX / "bam" / "map.toml",
                         "--rig", FIX / "bam" / "rig.toml", "--model",
                         FIX / "bam" / "rig.toml", "--json", tmp_path / "v.json")
    assert code == 0, err
    assert "closed loop" in out and "k-step prediction RMSE" in out and " rad" in out
    res = json.loads((tmp_path / "v.json").read_text())["models"]["rig"]
    assert res["kstep_s"] > 0 and 0 < res["kstep_rmse_x"] < res["rmse_x"]
