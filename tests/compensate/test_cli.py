"""``fricq compensate``: tables, the JSON contract, figures and one-line errors."""

import json

import pytest

from fricq.compensate import COMPENSATORS, load_model
from fricq.errors import RigError
from tests._cli import run_cli as run

IDENTIFY_JSON = {
    "source": "lc.csv", "methods": {},
    "model": {"model": "karnopp", "Fs_pos": 10.23, "Fs_neg": 13.79, "Fc_pos": 5.83,
              "Fc_neg": 9.24, "Fv_pos": 11.0, "Fv_neg": 9.25, "DV": 0.004},
}


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "model.json"
    path.write_text(json.dumps(IDENTIFY_JSON))
    return path


def test_compare_prints_the_table_and_writes_the_json_contract(capsys, tmp_path, model_file):
    out_json = tmp_path / "c.json"
    code, out, err = run(capsys, "compensate", "--model", model_file,
                         "--duration", "12", "--window", "4", "--json", out_json,
                         "--plots", tmp_path / "fig")
    assert code == 0, err
    assert "angle IAE" in out and "ctrl norm" in out
    for name in COMPENSATORS:
        assert f"\n{name} " in out
    data = json.loads(out_json.read_text())
    assert [r["name"] for r in data["results"]] == list(COMPENSATORS)
    assert {"angle_iae", "angle_var", "position_iae", "position_var", "control_norm",
            "stable"} <= set(data["results"][0])
    # the model's parameters reached the compensators
    karnopp = next(r for r in data["results"] if r["name"] == "karnopp")
    assert karnopp["settings"]["Fs_neg"] == 13.79
    assert (tmp_path / "fig" / "compensation_overview.png").stat().st_size > 0
    assert (tmp_path / "fig" / "compensation_lugre.png").stat().st_size > 0


def test_a_sweep_prints_one_row_per_value(capsys):
    code, out, _ = run(capsys, "compensate", "--sweep", "cr.wn=0.1,0.25", "--option",
                       "cr.direction=delta", "--duration", "8", "--window", "3",
                       "--jobs", "1")
    assert code == 0
    assert "wn=0.1 " in out and "wn=0.25 " in out


def test_json_to_stdout_is_only_json(capsys):
    code, out, _ = run(capsys, "compensate", "--sweep", "knocker.amplitude=1,1.2",
                       "--duration", "6", "--window", "2", "--jobs", "1", "--json", "-")
    assert code == 0
    assert json.loads(out)["sweep"]["parameters"] == ["amplitude"]


@pytest.mark.parametrize(("args", "needle"), [
    (["--option", "nosuch.k=1"], "unknown compensator 'nosuch'"),
    (["--tune", "nosuch"], "unknown compensator 'nosuch'"),
    (["--sweep", "lugre.k"], "--sweep"),
    (["--sweep", "lugre.k=0.1,,0.2"], "empty value"),
    (["--sweep", "lugre.k=0.1", "--sweep", "cr.wn=0.2"], "one compensator per sweep"),
    (["--sweep", "lugre.gain=1"], "lugre.gain"),
    (["--option", "cr.direction=up"], "cr.direction"),
    (["--model", "/nonexistent/model.json"], "cannot read model file"),
    (["--window", "40"], "window"),
])
def test_bad_input_is_a_one_line_error_with_a_nonzero_exit(capsys, args, needle):
    code, out, err = run(capsys, "compensate", "--duration", "2", "--window", "1", *args)
    assert code != 0
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_load_model_reads_the_identify_block_and_sets_vs_from_dv(model_file):
    m = load_model(model_file)
    assert m.Fc_neg == 9.24 and m.DV == 0.004
    assert m.vs == pytest.approx(0.004 / 0.6)


@pytest.mark.parametrize(("content", "needle"), [
    ("{not json", "not valid JSON"),
    (json.dumps({"logs": [IDENTIFY_JSON]}), "multi-log"),
    (json.dumps({"source": "x", "methods": {}}), "no friction model"),
    (json.dumps({"model": {"model": "karnopp", "Fc_pos": -1.0}}), "friction.Fc_pos"),
])
def test_load_model_rejects_files_without_a_usable_model(tmp_path, content, needle):
    path = tmp_path / "m.json"
    path.write_text(content)
    with pytest.raises(RigError, match=needle):
        load_model(path)


def test_the_word_seed_names_the_seed_chapter_4_parameters():
    m = load_model("seed")
    assert (m.Fs_neg, m.Fs_pos, m.Fc_neg, m.Fc_pos, m.Fv_neg, m.Fv_pos, m.DV) == (
        13.79, 10.23, 9.24, 5.83, 9.25, 11.00, 0.004)


@pytest.mark.parametrize(("content", "needle"), [
    ("[rig]\nM = 2.0\n", r"m.toml: rig file has no \[friction\] table"),
    ("[friction\n", "m.toml: not valid TOML"),
    ('[friction]\nmodel = "karnopp"\nFc_pos = -1.0\n', "friction.Fc_pos"),
])
def test_a_rig_file_as_model_must_hold_a_valid_friction_table(tmp_path, content, needle):
    # the same reader as validate --model: no silent default table for a rig without one
    path = tmp_path / "m.toml"
    path.write_text(content)
    with pytest.raises(RigError, match=needle):
        load_model(path)
    from fricq.validate import load_models

    with pytest.raises(RigError, match=needle):
        load_models(path)
