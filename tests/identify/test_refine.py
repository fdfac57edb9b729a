"""Parallel filtering, the k-step refinement and the Fs search's interval (issue 14 item 3).

Truth here is the publishers' (the EMPS record, fixtures/io/emps, Janot et al. 2019) and a
simulated Coulomb + viscous axis's own parameters; docs/realdata.md has the full table.
"""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.cli import main
from fricq.errors import MethodError, UsageError
from fricq.identify import KarnoppLS, identify, refine_kstep
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.physics.plant import simulate_plant
from fricq.rig import Controller, FrictionParams, Mechanics, Rig, load_rig
from fricq.validate import validate

ROOT = Path(__file__).resolve().parents[2]
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
EMPS = ROOT / "fixtures" / "realdata" / "emps"
#: Janot et al. 2019, asymmetric IDIM-LS on the whole record: M, Fc+, Fc-, Fv+, Fv-
PUBLISHED = (95.1540, 20.1440, 20.6277, 166.7061, 240.4236)


def _coulomb(fc_p: float, fc_n: float, fv_p: float, fv_n: float) -> FrictionParams:
    return FrictionParams(model="coulomb", Fc_pos=fc_p, Fc_neg=fc_n, Fs_pos=fc_p, Fs_neg=fc_n,
                          Fv_pos=fv_p, Fv_neg=fv_n)


@pytest.fixture(scope="module")
def emps_halves() -> tuple[Recording, Recording, Rig]:
    rec = read_log(EMPS_MAT, EMPS / "map.toml")
    mid = rec.t[0] + 0.5 * rec.duration
    return rec.select(rec.t < mid), rec.select(rec.t >= mid), load_rig(EMPS / "rig.toml")


def _kstep(held: Recording, rig: Rig, M: float, fr: FrictionParams) -> float:
    r = validate(held, replace(rig, mechanics=replace(rig.mechanics, M=M)), fr, kstep_s=0.05)
    assert r.kstep_rmse_x is not None
    return float(r.kstep_rmse_x)


def test_parallel_filtering_makes_the_emps_friction_independent_of_the_filter(emps_halves):
    fit, _, rig = emps_halves
    fc = {}
    for par in (False, True):
        for order, cut in ((20, 0.2), (400, 0.01)):
            p = KarnoppLS(fs=1000.0, estimate_mass=True, n_boot=0, fir_order=order,
                          fir_cutoff=cut, parallel=par).identify(fit, rig).params
            fc[par, order] = p["Fc_pos"]
    # a 5 Hz FIR smears every reversal: sgn of the filtered velocity no longer follows
    # the filtered force (measured: Fc+ 20.0 -> 18.9 N); the filtered sgn column does
    assert fc[False, 400] < 0.96 * fc[False, 20]
    assert fc[True, 400] == pytest.approx(fc[True, 20], rel=0.02)
    assert fc[True, 400] == pytest.approx(PUBLISHED[1], rel=0.02)


def _refined_on(fit: Recording, rig: Rig, refine: str):
    return identify(fit, rig, methods=("karnopp_ls",), refine=refine,
                    options={"karnopp_ls": {"fs": 1000.0, "estimate_mass": True,
                                            "n_boot": 0}}, fs_search=False)


@pytest.mark.parametrize("fold", [0, 1])
def test_kstep_refinement_predicts_the_held_out_emps_half_better(emps_halves, fold):
    a, b, rig = emps_halves
    fit, held = (a, b) if fold == 0 else (b, a)
    rep = _refined_on(fit, rig, "kstep")
    res = rep.methods["karnopp_ls"]
    ref, reg = res.params, res.diagnostics["refine"]["regression"]
    assert res.diagnostics["refine"]["kstep_rmse_after"] < \
        res.diagnostics["refine"]["kstep_rmse_before"]
    # the axis's friction at rest is lower than its sliding level: the Stribeck curve's
    # Fs - Fc interval excludes 0 (measured Fs 15.5/16.0 and 14.9/16.7 N, Fc 21.4-22.0 N)
    assert res.diagnostics["refine"]["model"] == "stribeck"
    assert rep.model is not None and rep.model.model == "stribeck"
    for side in ("pos", "neg"):
        assert res.intervals[f"Fs_{side}"][1] < ref[f"Fc_{side}"]
    refined = _kstep(held, rig, ref["M"], rep.model)
    regression = _kstep(held, rig, reg["M"], _coulomb(reg["Fc_pos"], reg["Fc_neg"],
                                                      reg["Fv_pos"], reg["Fv_neg"]))
    published = _kstep(held, rig, PUBLISHED[0], _coulomb(*PUBLISHED[1:]))
    # measured on the held-out half (folds 0, 1): regression 14.64, 14.03; refined
    # 11.43, 11.82; the published model (fitted on the whole record, this half
    # included) 13.95, 13.63 um. Coulomb + viscous alone refined: 13.92, 13.73
    assert refined < 0.9 * regression
    assert refined < 0.9 * published
    for k in ("M", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "Fs_pos", "Fs_neg", "vs"):
        lo, hi = res.intervals[k]
        assert lo < ref[k] < hi
    assert ref["M"] == pytest.approx(PUBLISHED[0], rel=0.005)


def test_kstep_refinement_recovers_a_simulated_axis_from_a_biased_start():
    truth = {"Fc_pos": 4.0, "Fc_neg": 6.0, "Fv_pos": 20.0, "Fv_neg": 30.0}
    rig = Rig(mechanics=Mechanics(M=2.0, m=0.0, beta=1.0),
              controller=Controller(kind="none", sample_time=0.001),
              friction=_coulomb(*truth.values()))
    t = np.arange(0.0, 6.0, 0.001)
    u = 12.0 * np.sin(2 * np.pi * 0.7 * t) + 4.0 * np.sin(2 * np.pi * 2.3 * t)
    sim = simulate_plant(rig, t, u=u)
    rng = np.random.default_rng(3)
    x = sim.x_true + rng.normal(0.0, 2e-6, sim.x_true.size)
    rec = Recording(t=sim.t, i=sim.u, x=x, source="axis")  # velocity: differences of x
    start = {"Fc_pos": 3.0, "Fc_neg": 7.5, "Fv_pos": 26.0, "Fv_neg": 22.0, "DV": 0.0,
             "M": 2.4}
    ref = refine_kstep(rec, rig, start, horizon_s=0.05)
    # a consistency check of the optimiser and its intervals on fricq's own plant (the
    # independent truth is the EMPS test above); measured: within 0.6 %, 5 evaluations.
    # The Stribeck curve is tried and refused: its Fs - Fc intervals include 0
    assert ref.model == "coulomb" and ref.stribeck is not None
    assert not ref.stribeck["supported"]
    assert ref.converged and ref.rmse_after < 0.2 * ref.rmse_before
    for k, v in {**truth, "M": 2.0}.items():
        assert ref.params[k] == pytest.approx(v, rel=0.02), k
        lo, hi = ref.intervals[k]
        assert lo <= v <= hi, k


@pytest.mark.parametrize("ratio", [1.5, 0.7])
def test_kstep_refinement_finds_a_stribeck_curve_on_a_simulated_axis(ratio):
    # static friction above Fc (the textbook Stribeck dip) and below it (friction that
    # grows with speed at first, the EMPS record's form), from a Coulomb start 20-30 % off
    truth = FrictionParams(model="stribeck", Fc_pos=4.0, Fc_neg=6.0, Fs_pos=4.0 * ratio,
                           Fs_neg=6.0 * ratio, Fv_pos=20.0, Fv_neg=30.0, vs=0.01)
    rig = Rig(mechanics=Mechanics(M=2.0, m=0.0, beta=1.0),
              controller=Controller(kind="none", sample_time=0.001), friction=truth)
    t = np.arange(0.0, 6.0, 0.001)
    u = 12.0 * np.sin(2 * np.pi * 0.7 * t) + 4.0 * np.sin(2 * np.pi * 2.3 * t)
    sim = simulate_plant(rig, t, u=u)
    x = sim.x_true + np.random.default_rng(3).normal(0.0, 2e-6, sim.x_true.size)
    rec = Recording(t=sim.t, i=sim.u, x=x, source="axis")
    start = {"Fc_pos": 3.0, "Fc_neg": 7.5, "Fv_pos": 26.0, "Fv_neg": 22.0, "DV": 0.0,
             "M": 2.4}
    ref = refine_kstep(rec, rig, start, horizon_s=0.05)
    assert ref.model == "stribeck" and ref.stribeck is not None and ref.stribeck["supported"]
    # measured: Fs within 4 % (ratio 1.5) and 0.6 % (0.7), vs 0.0079 and 0.0104 m/s
    for k in ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "Fs_pos", "Fs_neg"):
        assert ref.params[k] == pytest.approx(getattr(truth, k), rel=0.06), k
    # coverage of the sliding parameters only: 6 s are 3 blocks of the sandwich, and at
    # ratio 1.5 the Fs_neg interval (9.02 .. 9.30 N) misses the true 9 N (docs/identify.md)
    for k in ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg"):
        lo, hi = ref.intervals[k]
        assert lo <= getattr(truth, k) <= hi, k
    assert ref.params["M"] == pytest.approx(2.0, rel=0.02)
    assert ref.params["vs"] == pytest.approx(0.01, rel=0.3)
    # without the curve the same log keeps the Coulomb + viscous form
    assert refine_kstep(rec, rig, start, horizon_s=0.05, stribeck=False).model == "coulomb"


def test_kstep_refinement_refuses_a_cart_and_identify_says_so():
    rig = Rig()  # the seed's cart with a rod
    rec = Recording(t=np.arange(0, 1, 0.01), i=np.zeros(100), x=np.zeros(100),
                    theta=np.zeros(100), source="cart")
    with pytest.raises(MethodError, match="plain axis or a rotary joint"):
        refine_kstep(rec, rig, {"Fc_pos": 1.0, "Fc_neg": 1.0, "Fv_pos": 1.0, "Fv_neg": 1.0})
    with pytest.raises(UsageError):
        identify(rec, rig, refine="bogus")
    for bad in (0.0, -0.05, float("nan"), float("inf")):
        with pytest.raises(UsageError, match="refine horizon"):
            identify(rec, rig, refine="kstep", refine_horizon_s=bad)


def test_fs_search_interval_says_the_emps_half_does_not_support_static_friction(emps_halves):
    fit, _, rig = emps_halves
    rep = identify(fit, rig, methods=("karnopp_ls",),
                   options={"karnopp_ls": {"fs": 1000.0, "estimate_mass": True,
                                           "n_boot": 0}})
    search = rep.methods["karnopp_ls"].diagnostics["Fs_search"]
    fc_neg = rep.methods["karnopp_ls"].params["Fc_neg"]
    # the search's optimum sits at twice Fc (about 40 N) on 8 break-aways, but the cost
    # profile is flat within the likelihood bound down to Fs = Fc
    assert search["Fs_neg"] > 1.5 * fc_neg
    lo, hi = search["Fs_neg_interval"]
    assert lo == pytest.approx(fc_neg) and hi > search["Fs_neg"]
    assert search["Fs_neg_supported"] is False
    assert rep.model is not None and rep.model.Fs_neg == pytest.approx(fc_neg)
    assert any("includes Fs = Fc" in n for n in rep.model_notes)


def test_cli_refine_kstep_and_a_bad_value(tmp_path, capsys):
    out = tmp_path / "r.json"
    args = ["identify", EMPS_MAT, "--map", EMPS / "map.toml", "--rig", EMPS / "rig.toml",
            "--method", "karnopp_ls", "--estimate-mass", "--refine", "kstep", "--json", out]
    assert main([str(a) for a in args]) == 0
    assert "refined by the 0.05 s prediction error" in capsys.readouterr().out
    data = json.loads(out.read_text())["methods"]["karnopp_ls"]
    assert data["refine"]["kstep_rmse_after"] < data["refine"]["kstep_rmse_before"]
    assert data["refine"]["position_unit"] == "m"
    assert main(["identify", str(EMPS_MAT), "--refine", "bogus"]) == 3


@pytest.mark.parametrize("args", [["--refine", "BAD"], ["--refine-horizon", "abc"],
                                  ["--refine-horizon", "0"], ["--refine-horizon", "-1"],
                                  ["--refine-horizon", "nan"], ["--refine-horizon", "inf"]])
def test_cli_refuses_a_bad_refine_value_with_one_line(args, capsys):
    argv = ["identify", str(EMPS_MAT), "--map", str(EMPS / "map.toml"), "--rig",
            str(EMPS / "rig.toml"), "--method", "karnopp_ls", "--refine", "kstep", *args]
    assert main(argv) == 3
    cap = capsys.readouterr()
    err = cap.err.strip()
    assert err.startswith("error:") and "\n" not in err, err
    assert "Traceback" not in cap.err and "internal error" not in err
    assert ("refine" in err) and cap.out == ""
