import json

import pytest

from fricq.errors import RigError
from fricq.rig import FrictionParams, Rig, dump_rig
from fricq.validate import load_models

REPORT = {
    "source": "run1.csv",
    "methods": {
        "ellipse": {"status": "ok", "reason": "", "Fc_pos": 5.5, "Fc_neg": 9.5,
                    "Fs_pos": 7.0, "Fs_neg": 11.0, "expansion": 25.0},
        "karnopp_ls": {"status": "ok", "reason": "", "Fc_pos": 4.9, "Fv_pos": 31.0,
                       "Fc_neg": 8.9, "Fv_neg": 26.0, "DV": 0.02},
        "breakaway": {"status": "inconclusive", "reason": "spikes", "Fs_pos": 5.0},
        "ramp": {"status": "ok", "reason": "", "Fs_pos": 6.0, "Fs_neg": 10.0, "Fc_pos": 5.0,
                 "Fc_neg": 9.0, "Fv_pos": 30.0, "Fv_neg": 25.0, "DV": 0.002, "n_tests": 4},
    },
    "model": {"model": "karnopp", "Fs_pos": 7.0, "Fs_neg": 11.0, "Fc_pos": 4.9,
              "Fc_neg": 8.9, "Fv_pos": 31.0, "Fv_neg": 26.0, "DV": 0.02},
}


def _write(tmp_path, name, data):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def test_an_identify_output_gives_each_method_a_complete_model(tmp_path):
    models = load_models(_write(tmp_path, "id.json", REPORT))
    assert list(models) == ["ellipse", "karnopp_ls", "ramp"]  # model block == karnopp_ls
    el = models["ellipse"]
    assert el.model == "coulomb_static" and (el.Fs_pos, el.Fc_neg, el.Fv_pos) == (7.0, 9.5, 0)
    ls = models["karnopp_ls"]
    assert ls.model == "karnopp" and ls.Fs_pos == 7.0 and ls.Fv_neg == 26.0 and ls.DV == 0.02
    ramp = models["ramp"]
    assert ramp == FrictionParams(model="karnopp", Fs_pos=6.0, Fs_neg=10.0, Fc_pos=5.0,
                                  Fc_neg=9.0, Fv_pos=30.0, Fv_neg=25.0, DV=0.002)


def test_a_model_block_unlike_the_methods_is_kept_and_failed_methods_are_skipped(tmp_path):
    rep = json.loads(json.dumps(REPORT))
    rep["methods"]["karnopp_ls"]["status"] = "failed"
    rep["methods"]["ramp"]["status"] = "inconclusive"
    models = load_models(_write(tmp_path, "id.json", rep))
    assert list(models) == ["ellipse", "model"]


def test_a_multi_log_output_prefixes_each_log(tmp_path):
    data = {"logs": [REPORT, dict(REPORT, source="dir/run2.csv.gz")]}
    models = load_models(_write(tmp_path, "many.json", data))
    assert "run1/ramp" in models and "run2/ellipse" in models


def test_a_rig_file_and_a_friction_table_are_models(tmp_path):
    rig = Rig(friction=FrictionParams(Fs_pos=7.0, Fc_pos=6.0))
    models = load_models(_write(tmp_path, "myrig.toml", dump_rig(rig)))
    assert models == {"myrig": rig.friction}
    table = _write(tmp_path, "fr.json", {"model": "coulomb", "Fc_pos": 3.0, "Fc_neg": 4.0})
    assert load_models(table)["fr"].Fc_neg == 4.0


def test_a_missing_model_file_is_a_rig_error(tmp_path):
    with pytest.raises(RigError, match="nope.json: cannot read model file"):
        load_models(tmp_path / "nope.json")


def test_a_model_file_without_a_usable_model_is_refused(tmp_path):
    rep = {"source": "x.csv", "methods": {"ellipse": {"status": "inconclusive",
                                                      "reason": "no regular oscillation"}}}
    with pytest.raises(RigError, match="holds no usable friction model"):
        load_models(_write(tmp_path, "id.json", rep))
    with pytest.raises(RigError, match="not an identify output"):
        load_models(_write(tmp_path, "other.json", {"hello": 1}))
    with pytest.raises(RigError, match="not valid JSON"):
        load_models(_write(tmp_path, "broken.json", "{"))
    with pytest.raises(RigError, match=r"no \[friction\] table"):
        load_models(_write(tmp_path, "rig.toml", "[rig]\nM = 3.0\n"))


def test_an_unknown_friction_key_is_named(tmp_path):
    with pytest.raises(RigError, match="friction.Fq_pos: unknown key"):
        load_models(_write(tmp_path, "fr.json", {"model": "karnopp", "Fq_pos": 1.0}))
    with pytest.raises(RigError, match="friction.Fs_pos: static friction below"):
        load_models(_write(tmp_path, "r.toml", "[friction]\nFs_pos = 1.0\nFc_pos = 2.0\n"))


@pytest.mark.parametrize("unit", ["N", "N m"])
def test_an_undetermined_static_friction_takes_its_lower_bound_in_the_model_s_unit(unit):
    # a joint's identify JSON bounds Fs in N m: the warning said "N" on BAM and DFKI
    from fricq.compensate.model import model_from_dict
    from fricq.errors import DataWarning

    block = {**REPORT["model"], "complete": False, "parameters": {
        "Fs_pos": {"value": None, "lo": 4.93, "unit": unit, "reason": "too few"}}}
    del block["Fs_pos"]
    with pytest.warns(DataWarning, match=f"lower bound 4.93 {unit} "):
        model = model_from_dict(block)
    assert model.Fs_pos == 4.93
