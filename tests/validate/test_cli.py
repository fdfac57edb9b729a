import json

import pytest

from fricq.io import write_csv
from fricq.physics import simulate
from fricq.rig import Rig, dump_rig
from fricq.validate import load_model_files, validate_log
from tests._cli import run_cli as run

MODEL = {"model": "karnopp", "Fs_pos": 6.0, "Fs_neg": 10.0, "Fc_pos": 5.0, "Fc_neg": 9.0,
         "Fv_pos": 30.0, "Fv_neg": 25.0, "DV": 0.002}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("validate")
    rig = Rig()
    write_csv(simulate(rig, duration=8.0).to_recording(), d / "lc.csv")
    (d / "rig.toml").write_text(dump_rig(rig))
    report = {"source": "lc.csv", "methods": {"ellipse": {
        "status": "ok", "reason": "", "Fc_pos": 5.5, "Fc_neg": 9.5, "Fs_pos": 7.0,
        "Fs_neg": 11.0}}, "model": MODEL}
    (d / "id.json").write_text(json.dumps(report))
    return d


def test_validate_prints_a_table_draws_the_figure_and_writes_json(capsys, files, tmp_path):
    code, out, err = run(capsys, "validate", files / "lc.csv", "--rig", files / "rig.toml",
                         "--model", files / "id.json", "--model", files / "rig.toml",
                         "--plots", tmp_path, "--json", tmp_path / "v.json")
    assert code == 0, err
    assert "closed loop" in out and "ellipse" in out and "model" in out and "rig" in out
    assert (tmp_path / "validate_lc.png").stat().st_size > 10_000
    data = json.loads((tmp_path / "v.json").read_text())
    assert data["mode"] == "closed" and set(data["models"]) == {"ellipse", "model", "rig"}
    assert data["models"]["rig"]["fit_x_pct"] > 80


def test_validate_json_to_stdout_is_pure_json(capsys, files):
    code, out, _ = run(capsys, "validate", files / "lc.csv", "--model", files / "rig.toml",
                       "--json", "-")
    assert code == 0
    assert json.loads(out)["models"]["rig"]["model"] == "rig"


@pytest.mark.parametrize(("content", "message"), [
    (None, "cannot read model file"),
    ('{"source": "a", "methods": {}}', "holds no usable friction model"),
    ('{"model": "karnopp", "Fz_pos": 1}', "friction.Fz_pos: unknown key"),
])
def test_bad_model_files_are_one_line_errors_with_the_input_code(capsys, files, tmp_path,
                                                                 content, message):
    path = tmp_path / "m.json"
    if content is not None:
        path.write_text(content)
    code, out, err = run(capsys, "validate", files / "lc.csv", "--model", path)
    assert code == 2  # a model file that cannot be processed
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_missing_log_is_an_input_error(capsys, files, tmp_path):
    code, _, err = run(capsys, "validate", tmp_path / "gone.csv", "--model", files / "rig.toml")
    assert code == 2 and "file not found" in err and err.count("\n") == 1


def test_model_is_required(capsys, files):
    code, _, err = run(capsys, "validate", files / "lc.csv")
    assert code == 3 and "--model" in err


def test_validate_log_names_a_model_repeated_across_files_by_its_file(files, tmp_path):
    # the library call behind ``fricq validate``: the second file's "model" keeps its
    # values under the file's stem
    other = {"source": "b.csv", "methods": {}, "model": {**MODEL, "Fc_pos": 4.0}}
    (tmp_path / "other.json").write_text(json.dumps(other))
    run_ = validate_log(files / "lc.csv", [files / "id.json", tmp_path / "other.json"],
                        rig_path=files / "rig.toml")
    assert [r.model for r in run_.results] == ["ellipse", "model", "other/model"]
    models = load_model_files([files / "id.json", tmp_path / "other.json"])
    assert models["model"].Fc_pos == 5.0 and models["other/model"].Fc_pos == 4.0
    assert run_.to_dict()["models"]["other/model"]["model"] == "other/model"
