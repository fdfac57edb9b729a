"""``fricq identify``: the new option names, exit codes and the one library call."""

import json
from pathlib import Path

import pytest

from fricq.identify import identify_many
from fricq.rig import load_rig
from tests._cli import run_cli as run

FIX = Path(__file__).parents[2] / "fixtures" / "limit_cycle"
LOG = FIX / "seed_rig_40s.csv.gz"


def test_fs_still_works_with_a_one_line_deprecation_warning(capsys, tmp_path):
    out = tmp_path / "id.json"
    code, _, err = run(capsys, "identify", LOG, "--fs", "100", "--method", "karnopp_ls",
                       "--json", out)
    assert code == 0
    assert err == "warning: --fs is deprecated; use --rate\n"
    assert json.loads(out.read_text())["methods"]["karnopp_ls"]["rate_hz"] == pytest.approx(100.0)


def test_rate_auto_is_the_default_and_a_bad_rate_is_a_usage_error(capsys, tmp_path):
    out = tmp_path / "id.json"
    code, text, err = run(capsys, "identify", LOG, "--method", "karnopp_ls", "--json", out)
    assert code == 0 and err == ""
    assert "rig: seed default" in text  # no --rig: the seed rig, said so
    ls = json.loads(out.read_text())["methods"]["karnopp_ls"]
    assert ls["rate_hz"] == pytest.approx(200.0) and ls["units"]["rate_hz"] == "Hz"
    code, _, err = run(capsys, "identify", LOG, "--rate", "fast")
    assert code == 3 and err.startswith("error:") and "--rate" in err


def test_an_unknown_method_exits_3_naming_the_known_ones(capsys):
    code, _, err = run(capsys, "identify", LOG, "--method", "karnopp_ls,elipse")
    assert code == 3
    assert err == ("error: unknown method 'elipse' (known: ellipse, karnopp_ls, breakaway, "
                   "ramp)\n")


def test_jobs_gives_the_serial_answer_and_the_cli_matches_the_library(capsys, tmp_path):
    out = tmp_path / "two.json"
    code, _, _ = run(capsys, "identify", LOG, LOG, "--rig", FIX / "rig.toml", "--method",
                     "karnopp_ls", "--jobs", "2", "--json", out)
    assert code == 0
    data = json.loads(out.read_text())
    lib = identify_many([LOG, LOG], load_rig(FIX / "rig.toml"), methods=("karnopp_ls",),
                        rig_source=str(FIX / "rig.toml")).to_dict()
    assert len(data["logs"]) == 2
    for got, want in zip(data["logs"], lib["logs"], strict=True):
        assert got["model"] == want["model"]


def test_estimate_delay_reports_the_delay_with_its_unit(capsys, tmp_path):
    out = tmp_path / "id.json"
    code, _, _ = run(capsys, "identify", LOG, "--method", "karnopp_ls", "--estimate-delay",
                     "--json", out)
    ls = json.loads(out.read_text())["methods"]["karnopp_ls"]
    # the bundled log's command is on time (fricq's simulator has no delay): |d| < 0.3 ms
    # (measured 0.09 ms), and the friction stays within 1 % of seed Table 3.1
    assert code == 0 and ls["units"]["command_delay_s"] == "s"
    assert abs(ls["command_delay_s"]) < 3e-4
    for name, value in {"Fc_pos": 5.0, "Fc_neg": 9.0, "Fv_pos": 30.0, "Fv_neg": 25.0}.items():
        assert ls[name] == pytest.approx(value, rel=0.01), name
