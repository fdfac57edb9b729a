import json

import pytest

from fricq import __version__
from tests._cli import run_cli as run

FIX = __import__("pathlib").Path(__file__).parents[2] / "fixtures" / "limit_cycle"


def test_version_and_help(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0 and __version__ in out
    code, out, _ = run(capsys, "--help")
    assert code == 0 and "identify" in out and "simulate" in out


def test_rig_show_prints_a_rig_that_loads_back(capsys, tmp_path):
    code, out, _ = run(capsys, "rig", "show")
    assert code == 0 and "[friction]" in out
    path = tmp_path / "rig.toml"
    path.write_text(out)
    assert run(capsys, "rig", "show", "--rig", path)[0] == 0


def test_rig_design_reproduces_the_pole_placement_gains(capsys):
    code, out, _ = run(capsys, "rig", "design", "--poles", "-3.8+0.87j,-3.8-0.87j,-10,-10")
    assert code == 0 and "-220.3" in out and ("509.4" in out or "509.5" in out)


def test_rig_design_refuses_a_rotary_servo_in_one_line(capsys):
    rig = FIX.parent / "realdata" / "bam" / "rig.toml"
    code, _, err = run(capsys, "rig", "design", "--lqr", "--rig", rig)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "cart with a rod" in err and "rotary joint" in err


def test_bad_rig_key_is_one_line_error_with_the_input_exit_code(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig]\nM = -3\n")
    code, out, err = run(capsys, "rig", "show", "--rig", bad)
    assert code == 2  # a file that cannot be processed
    assert err.count("\n") == 1 and "Traceback" not in err
    # the file, then the key once, then the problem
    assert err == f"error: {bad}: rig.M: must be >= 0, got -3\n"


def test_simulate_writes_log_and_truth(capsys, tmp_path):
    out = tmp_path / "lc.csv"
    code, _, err = run(capsys, "simulate", "--duration", "2", "-o", out)
    assert code == 0
    header = out.read_text().splitlines()[0]
    assert header == "t,i,x,theta,xdot,thetadot"
    truth = json.loads(out.with_suffix(".json").read_text())
    assert truth["rig"]["friction"]["model"] == "karnopp"


def test_simulate_rejects_a_negative_duration(capsys, tmp_path):
    code, _, err = run(capsys, "simulate", "--duration", "-1", "-o", tmp_path / "x.csv")
    assert code != 0 and "duration" in err and "Traceback" not in err


def test_identify_on_the_bundled_log_writes_the_json_contract(capsys, tmp_path):
    out = tmp_path / "id.json"
    code, text, _ = run(capsys, "identify", FIX / "seed_rig_40s.csv.gz", "--rig",
                        FIX / "rig.toml", "--json", out)
    assert code == 0 and "karnopp_ls: ok" in text
    data = json.loads(out.read_text())
    ls = data["methods"]["karnopp_ls"]
    for key in ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV", "ci"):
        assert key in ls
    for key in ("Fc_pos", "Fc_neg", "Fs_pos", "Fs_neg", "expansion", "regularity", "period_s"):
        assert key in data["methods"]["ellipse"]
    assert set(data["methods"]["ellipse"]["ci"]) == {"Fc_pos", "Fc_neg", "Fs_pos", "Fs_neg"}
    assert data["model"]["model"] == "karnopp"
    # the bundled log's truth (seed Table 3.1): 2 % on Coulomb, as the issue asks
    truth = json.loads((FIX / "seed_rig_40s.json").read_text())["rig"]["friction"]
    for k in ("Fc_pos", "Fc_neg"):
        assert ls[k] == pytest.approx(truth[k], rel=0.02)


def test_identify_on_a_missing_file_is_a_one_line_error(capsys, tmp_path):
    code, _, err = run(capsys, "identify", tmp_path / "absent.csv")
    assert code != 0 and err.startswith("error:") and err.count("\n") == 1


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--method", "magic"], "unknown method 'magic'"),
        (["--segment", "5"], "--segment"),
        (["--segment", "9:3"], "T1 must exceed T0"),
        (["--select", "best"], "select"),
    ],
)
def test_identify_bad_options_are_one_line_errors(capsys, args, needle):
    code, _, err = run(capsys, "identify", FIX / "seed_rig_40s.csv.gz", *args)
    assert code != 0 and needle in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_identify_writes_figures_and_a_markdown_report(capsys, tmp_path):
    report = tmp_path / "report.md"
    code, _, _ = run(capsys, "identify", FIX / "seed_rig_40s.csv.gz", "--rig", FIX / "rig.toml",
                     "--plots", tmp_path / "figs", "--report", report)
    assert code == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert names == ["seed_rig_40s_directions.png", "seed_rig_40s_ellipse.png",
                     "seed_rig_40s_sweep.png"]
    text = report.read_text()
    assert "| karnopp_ls | ok |" in text and "figs/seed_rig_40s_sweep.png" in text


def test_identify_pools_ramp_tests_over_several_logs(capsys, tmp_path):
    ramp = FIX.parent / "ramp"
    logs = []
    for name in ("a", "b"):
        p = tmp_path / f"{name}.csv.gz"
        p.write_bytes((ramp / "seed_rig_ramps_40s.csv.gz").read_bytes())
        logs.append(p)
    out = tmp_path / "pool.json"
    code, text, _ = run(capsys, "identify", *logs, "--rig", ramp / "rig.toml", "--method",
                        "ramp", "--json", out)
    assert code == 0 and "2 logs pooled" in text
    data = json.loads(out.read_text())
    per_log = data["logs"][0]["methods"]["ramp"]["n_tests"]
    assert data["pooled"]["methods"]["ramp"]["n_tests"] == 2 * per_log


def test_logs_that_each_ramp_one_way_are_identified_together(capsys, tmp_path):
    # each half of the ramp log holds tests in one direction only (its own ramp result
    # inconclusive); pooled they are a complete model: exit 0, not "no method identified"
    import pandas as pd

    ramp = FIX.parent / "ramp"
    df = pd.read_csv(ramp / "seed_rig_ramps_40s.csv.gz")
    halves = {"pos": df[df.t < 3.05], "neg": df[(df.t >= 3.05) & (df.t < 6.7)]}
    logs = []
    for name, part in halves.items():
        logs.append(tmp_path / f"{name}.csv")
        part.to_csv(logs[-1], index=False)
    out = tmp_path / "pool.json"
    code, _, err = run(capsys, "identify", *logs, "--rig", ramp / "rig.toml", "--method",
                       "ramp", "--json", out)
    data = json.loads(out.read_text())
    assert [r["methods"]["ramp"]["status"] for r in data["logs"]] == ["inconclusive"] * 2
    assert data["pooled"]["methods"]["ramp"]["status"] == "ok"
    assert code == 0, err
    # one half alone is still refused, naming the reason
    code, _, err = run(capsys, "identify", logs[0], "--rig", ramp / "rig.toml", "--method",
                       "ramp")
    assert code == 2 and "no method identified friction" in err and "+x only" in err
