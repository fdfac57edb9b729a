"""The answer of ``identify``: the model first, every number traceable (issue 15)."""

import json
from pathlib import Path

import numpy as np
import pytest

from fricq.identify import IdentificationResult, identify
from fricq.identify.base import boot_interval
from fricq.identify.model import assemble_model
from fricq.io import read_log
from fricq.physics import simulate
from fricq.report.identify_text import WIDTH, format_identify
from fricq.rig import Rig, Sensors, load_rig

FIX = Path(__file__).parents[2] / "fixtures" / "limit_cycle"
# the bundled log's generator (its sidecar): seed Table 3.1 Karnopp friction
TRUTH = json.loads((FIX / "seed_rig_40s.json").read_text())["rig"]["friction"]
PARAM_KEYS = {"value", "lo", "hi", "unit", "source"}


@pytest.fixture(scope="module")
def bundled():
    rec = read_log(FIX / "seed_rig_40s.csv.gz")
    rig = load_rig(FIX / "rig.toml")
    return identify(rec, rig, fs_search=False, rig_source=str(FIX / "rig.toml"))


def test_the_json_leads_with_the_model_and_keeps_every_method_key(bundled):
    out = bundled.to_dict()
    assert list(out)[:4] == ["source", "rig", "model", "checks"]
    assert set(out["methods"]) == {"ellipse", "karnopp_ls", "breakaway", "ellipse_corrected"}
    for key in ("Fc_pos", "Fs_neg", "ci", "regularity", "period_s", "expansion"):
        assert key in out["methods"]["ellipse"]
    assert out["methods"]["ellipse"]["units"]["expansion"] == "%"
    params = out["model"]["parameters"]
    assert list(params) == ["Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV"]
    units = {"Fs_pos": "N", "Fc_neg": "N", "Fv_pos": "N s/m", "DV": "m/s"}
    for name, p in params.items():
        assert set(p) >= PARAM_KEYS
        assert p["source"] in (*out["methods"], "undetermined")
        if name in units:
            assert p["unit"] == units[name]
    for check in out["checks"]:
        assert set(check) == {"parameter", "methods", "values", "unit", "agree", "trust",
                              "finding"}
        assert check["trust"] in check["methods"]
    json.dumps(out, allow_nan=False)  # the contract is plain JSON


def test_every_interval_contains_its_estimate(bundled):
    for name, res in bundled.methods.items():
        if res.status != "ok":
            continue
        for key, (lo, hi) in res.intervals.items():
            assert lo <= res.params[key] <= hi, (name, key)
    for key, p in bundled.answer.parameters.items():
        if p.value is not None and p.lo is not None:
            assert p.lo <= p.value <= p.hi, key


def test_the_bundled_log_answer_is_near_the_truth(bundled):
    m = bundled.answer
    for side in ("pos", "neg"):
        # the targets: Coulomb 2 %, viscous 5 % (regression); static 10 % (the
        # viscous-corrected ellipse, the break-aways being spike-triggered here)
        assert m.value(f"Fc_{side}") == pytest.approx(TRUTH[f"Fc_{side}"], rel=0.02)
        assert m.value(f"Fv_{side}") == pytest.approx(TRUTH[f"Fv_{side}"], rel=0.05)
        assert m.parameters[f"Fs_{side}"].source == "ellipse_corrected"
        assert m.value(f"Fs_{side}") == pytest.approx(TRUTH[f"Fs_{side}"], rel=0.10)


def test_the_seeds_ellipse_is_distrusted_for_the_viscous_friction_it_assumes_away(bundled):
    checks = [c for c in bundled.answer.checks if c.methods == ("ellipse", "karnopp_ls")]
    assert len(checks) == 2
    for c in checks:
        assert not c.agree and c.trust == "karnopp_ls"
        assert "assumes no viscous friction" in c.finding and "Fv v" in c.finding
        assert ("ellipse", c.parameter) in bundled.answer.distrusted()
    corrected = [c for c in bundled.answer.checks if c.methods[0] == "ellipse_corrected"]
    assert corrected and all(c.agree for c in corrected)


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_the_viscous_corrected_ellipse_on_karnopp_limit_cycles(seed):
    rig = Rig(sensors=Sensors(current_noise=0.02))  # IP02 encoders, 50 Hz observer
    rec = simulate(rig, duration=30.0, seed=seed,
                   x0=(0.0, np.deg2rad(0.1 + 0.1 * seed), 0.0, 0.0)).to_recording()
    rep = identify(rec, rig, methods=("ellipse", "karnopp_ls"), fs_search=False)
    res = rep.methods["ellipse_corrected"]
    for side in ("pos", "neg"):
        # the seed's form on the same loop reads Fc far high: the viscous widening
        assert rep.methods["ellipse"].params[f"Fc_{side}"] > 1.2 * TRUTH[f"Fc_{side}"]
    if res.status != "ok":
        # a loop flattened into two straight sides has no elliptic fit (seed 5 here):
        # the method says so, and static friction is then left undetermined
        assert res.status == "failed" and "not elliptic" in res.reason
        assert rep.answer.value("Fs_pos") is None
        return
    for side in ("pos", "neg"):
        # the targets for the corrected variant: Fc 5 %, Fs 10 %
        assert res.params[f"Fc_{side}"] == pytest.approx(TRUTH[f"Fc_{side}"], rel=0.05)
        assert res.params[f"Fs_{side}"] == pytest.approx(TRUTH[f"Fs_{side}"], rel=0.10)


def test_static_friction_without_a_conclusive_method_is_undetermined_with_a_range():
    rec = read_log(FIX / "seed_rig_40s.csv.gz")
    rep = identify(rec, load_rig(FIX / "rig.toml"), methods=("karnopp_ls", "breakaway"),
                   fs_search=False)
    out = rep.to_dict()["model"]
    for side in ("pos", "neg"):
        fs = out["parameters"][f"Fs_{side}"]
        assert fs["value"] is None and fs["source"] == "undetermined"
        assert "command spikes" in fs["reason"]
        # the range the log does bound: Fs >= Fc
        assert fs["lo"] == out["parameters"][f"Fc_{side}"]["value"]
        assert f"Fs_{side}" not in out  # never copied from Fc into the flat table
    assert out["complete"] is False
    # a model to simulate with still exists, its stand-in said so (never the answer)
    assert rep.model is not None
    assert any(n.startswith("Fs_pos stand-in") for n in rep.model_notes)


def test_a_negative_viscous_term_warns_and_points_to_diagnose():
    ls = IdentificationResult(method="karnopp_ls", status="ok",
                              params={"Fc_pos": 5.0, "Fv_pos": -3.0, "Fc_neg": 9.0,
                                      "Fv_neg": 25.0, "DV": 0.002})
    model = assemble_model({"karnopp_ls": ls})
    (w,) = model.warnings
    assert w.startswith("Fv_pos = -3 N s/m is negative") and "fricq diagnose" in w


def test_a_bootstrap_to_one_side_of_its_estimate_still_brackets_it_and_reports_the_bias():
    rng = np.random.default_rng(0)
    reps = 10.0 + rng.normal(0.0, 0.1, 500)  # a replicate median 2 N below the estimate
    b = boot_interval(12.0, reps)
    assert b.one_sided and b.lo <= 12.0 <= b.hi
    assert b.bias == pytest.approx(-2.0, abs=0.05)
    assert b.hi - b.lo == pytest.approx(0.39, rel=0.15)  # the replicates' spread, kept
    centred = boot_interval(10.0, reps)
    assert not centred.one_sided and centred.lo < 10.0 < centred.hi


def test_the_text_leads_with_the_model_in_units_and_fits_in_100_columns(bundled):
    text = format_identify(bundled.to_dict())
    lines = text.splitlines()
    assert max(len(ln) for ln in lines) <= WIDTH
    assert lines[1].strip() == f"rig: {FIX / 'rig.toml'}"
    assert lines[2].strip().startswith("friction model")
    assert text.index("friction model") < text.index("per method")
    assert "(> 1: a regular oscillation; <= 1: inconclusive)" in text
    assert " s\n" in text and "period_s" not in text
    assert "expansion  26.8 %" in text
    rows = [ln.split()[0] for ln in lines[3:text.count("\n", 0, text.index("checks"))]]
    names = [r for r in rows if r != "reads"]  # "reads ...": a bias the source states
    assert names == ["Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV"]


def test_a_joint_with_few_break_aways_and_a_negative_fc_gets_honest_fs_bounds():
    # BAM kp 400 sin_sin (real, fixtures/realdata/bam): 2 datable break-aways upward, the
    # regression's Fc_neg negative (poorly identified). Fs >= Fc bounds Fs_pos only; the
    # break-away reason beside each Fs names the direction that fell short
    bam = FIX.parent / "realdata" / "bam"
    rec = read_log(bam / "2026-01-15_10h29m14.json", bam / "map.toml")
    params = identify(rec, load_rig(bam / "rig.toml"), fs_search=False).to_dict()[
        "model"]["parameters"]
    fc_pos, fc_neg = params["Fc_pos"]["value"], params["Fc_neg"]["value"]
    assert fc_pos > 0 > fc_neg
    assert params["Fs_pos"]["value"] is None and params["Fs_pos"]["lo"] == fc_pos
    assert params["Fs_neg"]["value"] is None and params["Fs_neg"]["lo"] is None
    for side in ("Fs_pos", "Fs_neg"):
        assert "only 2 in the pos direction (at least 3 needed in each)" in params[side][
            "reason"]


def test_a_joint_reports_its_gravity_load_with_one_interval_and_writes_json(tmp_path):
    # BAM kp 400 sin_sin (real): the regression estimates what the rig file's mgl 0.481 N m
    # lacks and the report adds it back; its "poorly identified" warning quoted the missing
    # part's interval (-0.244 .. 0.121) beside the load's own [0.237, 0.601], and the
    # velocity-error search's numpy bool made `--json` an internal error
    from fricq.cli._common import write_json

    bam = FIX.parent / "realdata" / "bam"
    rec = read_log(bam / "2026-01-15_10h29m14.json", bam / "map.toml")
    rig = load_rig(bam / "rig.toml")
    report = identify(rec, rig, methods=("karnopp_ls",),
                      options={"karnopp_ls": {"estimate_mass": True, "gravity": True}})
    ls = report.methods["karnopp_ls"]
    lo, hi = ls.intervals["mgl"]
    assert lo < ls.params["mgl"] < hi
    assert ls.diagnostics["mgl_rig_file"] == pytest.approx(rig.mechanics.mgl)
    for name, (a, b) in ls.intervals.items():
        said = [w for w in ls.warnings if w.startswith(f"{name} is poorly identified")]
        # the rule: an interval wider than the estimate's size, quoted as reported
        assert len(said) == (b - a > abs(ls.params[name])), name
        assert all(f"{a:.4g} .. {b:.4g}" in w for w in said)
    write_json(report.to_dict(), tmp_path / "id.json")
    back = json.loads((tmp_path / "id.json").read_text())
    search = back["methods"]["karnopp_ls"]["Fs_search"]
    assert isinstance(search["Fs_neg_supported"], bool)
