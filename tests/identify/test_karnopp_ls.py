from pathlib import Path

import numpy as np
import pytest

from fricq.identify import KarnoppLS, identify
from fricq.identify._regression import sweep_thresholds
from fricq.physics import simulate
from fricq.rig import Rig, Sensors

TRUTH = {"Fc_pos": 5.0, "Fc_neg": 9.0, "Fv_pos": 30.0, "Fv_neg": 25.0}  # seed Table 3.1
IDEAL = Sensors(x_resolution=0.0, theta_resolution=0.0, velocity_filter_hz=0.0)


def test_sweep_recovers_exact_karnopp_data_to_machine_precision():
    rng = np.random.default_rng(1)
    v = rng.uniform(-0.2, 0.2, 5000)
    dv = 0.01
    y = np.where(v > 0, 5.0 + 30.0 * v, -9.0 + 25.0 * v)
    inside = np.abs(v) <= dv
    y[inside] = rng.normal(0, 5, inside.sum())  # stuck samples follow no sliding law
    sweep = sweep_thresholds(y, v, n_thresholds=400, Z=1000)
    k = int(np.searchsorted(sweep.thresholds, dv * 1.01))
    np.testing.assert_allclose(sweep.estimates[k], [5.0, 30.0, 9.0, 25.0], rtol=1e-9)


def test_every_threshold_equals_a_direct_least_squares_fit():
    rng = np.random.default_rng(2)
    v = rng.uniform(-0.1, 0.1, 3000)
    a = rng.normal(0, 1, v.size)
    y = 50.0 * a + np.where(v > 0, 4 + 20 * v, -6 + 30 * v) + rng.normal(0, 0.3, v.size)
    sweep = sweep_thresholds(y, v, shared=a[:, None], shared_names=("M",),
                             n_thresholds=50, Z=100)
    for k in (0, 17, 49):
        sel = np.abs(v) >= sweep.thresholds[k] * (1 + 1e-12)
        pos = v[sel] > 0
        X = np.column_stack([a[sel], pos, v[sel] * pos, -1.0 * ~pos, v[sel] * ~pos])
        direct = np.linalg.lstsq(X, y[sel], rcond=None)[0]
        # bucket edges: a sample exactly at the threshold may fall either side; the random
        # velocities make that a measure-zero event, so the two must agree to rounding
        np.testing.assert_allclose(sweep.estimates[k], direct, rtol=1e-8)


def test_noise_free_simulation_gives_the_truth_within_0_1_percent():
    rig = Rig(sensors=IDEAL)
    rec = simulate(rig, duration=60.0).to_recording()
    # noise-free data need no low-pass, and every sample above the band obeys the sliding
    # law exactly, so the regression's own error (select="mse") can prefer the fast
    # samples, free of the derivative error at the break-aways (seed Table 3.5a: 0.03 %)
    res = KarnoppLS(fir_order=0, select="mse").identify(rec, rig)
    for k, v in TRUTH.items():
        assert res.params[k] == pytest.approx(v, rel=1e-3), k


@pytest.mark.parametrize("seed", [0, 1])
def test_quantised_noisy_simulation_gives_fc_within_2_and_fv_within_5_percent(seed):
    rig = Rig(sensors=Sensors(current_noise=0.02))  # IP02 encoders, 50 Hz observer
    rec = simulate(rig, duration=60.0, seed=seed,
                   x0=(0.0, np.deg2rad(0.1 + 0.2 * seed), 0.0, 0.0)).to_recording()
    # the plant's friction is exactly the model's, so the regression's own error may pick
    # the fast samples the 10 Hz filter leaves unsmeared (docs/identify.md: the default
    # whole-model score reaches 2.1 % / 5.7 % here, this one 1.5 % / 3.8 % over 6 seeds)
    res = KarnoppLS(select="mse").identify(rec, rig)
    for k, v in TRUTH.items():
        tol = 0.02 if k.startswith("Fc") else 0.05
        assert res.params[k] == pytest.approx(v, rel=tol), k
        lo, hi = res.intervals[k]
        assert lo < res.params[k] < hi


def test_identify_assembles_a_model_whose_complete_form_is_a_friction_table():
    rig = Rig()
    rec = simulate(rig, duration=40.0).to_recording()
    report = identify(rec, rig, fs_search=False)
    out = report.to_dict()
    assert set(out["methods"]) == {"ellipse", "karnopp_ls", "breakaway", "ellipse_corrected"}
    model = out["model"]
    assert model["model"] == "karnopp"
    params = model["parameters"]
    for name in ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV"):
        assert set(params[name]) >= {"value", "lo", "hi", "unit", "source"}
    assert params["Fc_pos"]["source"] == "karnopp_ls"
    for side in ("pos", "neg"):
        fs = params[f"Fs_{side}"]
        if fs["value"] is None:  # undetermined: a reason, never Fc copied
            assert fs["source"] == "undetermined" and fs["reason"]
            assert f"Fs_{side}" not in model
        else:
            assert fs["value"] >= params[f"Fc_{side}"]["value"]
    if model["complete"]:
        from fricq.rig import rig_from_dict
        table = {k: v for k, v in model.items()
                 if k not in ("parameters", "complete", "warnings")}
        rig_from_dict({"friction": table})


def test_a_log_without_motion_fails_the_regression_with_a_reason():
    rig = Rig(sensors=IDEAL)
    t = np.arange(0, 10, 0.01)
    from fricq.io.recording import Recording
    rec = Recording(t=t, i=np.zeros_like(t), x=np.zeros_like(t), theta=np.zeros_like(t),
                    source="still.csv")
    report = identify(rec, rig)
    ls = report.methods["karnopp_ls"]
    assert ls.status == "failed" and "never moves" in ls.reason
    assert report.methods["ellipse"].status in ("inconclusive", "failed")
    assert report.model is None
    # nothing to assemble from: every parameter undetermined, each with its reason
    for p in report.answer.parameters.values():
        assert p.value is None and p.source == "undetermined" and p.reason


def test_an_offset_is_the_asymmetric_fit_reparametrised():
    # a constant is collinear with direction-dependent Coulomb friction: the same fit
    rig = Rig(sensors=IDEAL)
    rec = simulate(rig, duration=20.0).to_recording()
    plain = KarnoppLS(n_boot=0).identify(rec, rig).params
    off = KarnoppLS(n_boot=0, offset=True).identify(rec, rig).params
    assert off["offset"] == pytest.approx(0.5 * (plain["Fc_pos"] - plain["Fc_neg"]), rel=1e-9)
    assert off["Fc_pos"] == off["Fc_neg"] == pytest.approx(
        0.5 * (plain["Fc_pos"] + plain["Fc_neg"]), rel=1e-9)
    assert off["Fv_pos"] == pytest.approx(plain["Fv_pos"], rel=1e-9)


EMPS = __import__("pathlib").Path(__file__).parents[2] / "fixtures"


@pytest.mark.parametrize("estimate_mass", [False, True])
def test_emps_real_record_with_defaults_matches_the_published_asymmetric_estimates(
        estimate_mass):
    from fricq.io import read_log
    from fricq.rig import load_rig
    rec = read_log(EMPS / "io" / "emps" / "DATA_EMPS.mat", EMPS / "emps" / "map.toml")
    rig = load_rig(EMPS / "emps" / "rig.toml")
    # the defaults: the rate is chosen from the log (its position is not quantised, so
    # its own 1 kHz; at the seed's 100 Hz the 10 Hz filter rounds the reversals, Fc -3.5 %)
    res = KarnoppLS(estimate_mass=estimate_mass).identify(rec, rig)
    assert res.diagnostics["rate_hz"] == pytest.approx(1000.0, rel=1e-3)
    p = res.params | ({} if estimate_mass else {"M": rig.mechanics.M})
    # Janot, Gautier & Brunot 2019 (EMPS_Description.pdf), Script_IDIM_LS_Asym_Fric.m;
    # tolerances are the (the pipelines differ: filter, decimation, threshold)
    assert p["M"] == pytest.approx(95.154, rel=0.01)
    assert p["Fc_pos"] == pytest.approx(20.144, rel=0.02)
    assert p["Fc_neg"] == pytest.approx(20.628, rel=0.02)
    assert p["Fv_pos"] == pytest.approx(166.71, rel=0.03)
    assert p["Fv_neg"] == pytest.approx(240.42, rel=0.03)


def test_a_log_shorter_than_eight_blocks_is_cut_into_eight():
    from fricq.identify.karnopp_ls import MIN_BLOCKS, KarnoppLS
    rig = Rig(sensors=IDEAL)
    rec = simulate(rig, duration=20.0).to_recording()
    fit = KarnoppLS().fit(rec, rig)
    # blocks of 1000 s on a 20 s log: eight shorter blocks instead, the estimate unchanged
    res = KarnoppLS(block_s=1e3).fit(rec, rig).result
    assert res.diagnostics["bootstrap_blocks"]["n"] in (MIN_BLOCKS, MIN_BLOCKS + 1)
    assert res.params["Fc_pos"] == fit.result.params["Fc_pos"]
    for name in ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg"):
        lo, hi = res.intervals[name]
        assert lo <= res.params[name] <= hi


FIX = Path(__file__).resolve().parents[2] / "fixtures" / "realdata"


def test_real_short_logs_get_intervals_or_say_why_not():
    from fricq.io import read_log
    from fricq.rig import load_rig

    # a 6 s BAM servo run: eight blocks of 0.7 s, intervals that hold their estimates
    bam = FIX / "bam"
    rep = identify(read_log(bam / "2026-01-15_10h29m37.json", bam / "map.toml"),
                   load_rig(bam / "rig.toml"), methods=("karnopp_ls",),
                   options={"karnopp_ls": {"estimate_mass": True, "gravity": True}})
    res = rep.methods["karnopp_ls"]
    assert res.diagnostics["bootstrap_blocks"]["n"] in (8, 9)  # the last one partial
    for name in ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "M", "mgl"):
        lo, hi = res.intervals[name]
        assert lo <= res.params[name] <= hi, name
    # the DFKI run leaves 0.8 s of regression samples: blocks under 0.25 s, no interval,
    # and the warning says so
    dfki = FIX / "dfki"
    res = identify(read_log(dfki / "sysid_data_measured.csv", dfki / "map.toml"),
                   load_rig(dfki / "rig.toml"), methods=("karnopp_ls",)).methods["karnopp_ls"]
    assert res.intervals == {}
    assert any(w.startswith("no intervals:") and "0.25 s" in w for w in res.warnings)


def test_the_gravity_load_reported_is_the_joints_whole_load():
    from fricq.io import read_log
    from fricq.rig import load_rig

    # the methods see the rig file's 0.48 N m removed; the report adds it back, so a file
    # that overstates the load reads as a smaller load, not a negative one
    bam = FIX / "bam"
    rig = load_rig(bam / "rig.toml")
    rec = read_log(bam / "2026-01-15_10h29m37.json", bam / "map.toml")
    opts = {"karnopp_ls": {"estimate_mass": True, "gravity": True, "n_boot": 0}}
    whole = identify(rec, rig, methods=("karnopp_ls",), options=opts)
    from dataclasses import replace
    none = replace(rig, mechanics=replace(rig.mechanics, mgl=0.0))
    alone = identify(rec, none, methods=("karnopp_ls",), options=opts)
    mgl = whole.methods["karnopp_ls"].params["mgl"]
    assert whole.answer.parameters["mgl"].value == mgl
    assert whole.methods["karnopp_ls"].diagnostics["mgl_rig_file"] == rig.mechanics.mgl
    # the same regression column: estimating the whole load from a rig without one agrees
    assert mgl == pytest.approx(alone.methods["karnopp_ls"].params["mgl"], rel=0.05)
    assert 0.1 < mgl < rig.mechanics.mgl


@pytest.mark.parametrize("delay", [0.001, 0.004])
def test_the_delay_column_removes_a_planted_command_delay(delay):
    """The bundled log (seed Table 3.1 friction, its sidecar) with its command logged
    `delay` early: the force at t is beta i_logged(t - delay). The seed's regression reads
    Fv 2-7 % low (measured: Fv- -2.3 % at 1 ms, -6.9 % at 4 ms); with the delay column
    every parameter is within 1 % and the delay within 15 % (measured 0.88, 4.45 ms)."""
    from dataclasses import replace
    from pathlib import Path

    from fricq.io import read_log
    from fricq.rig import load_rig

    fix = Path(__file__).parents[2] / "fixtures" / "limit_cycle"
    rec, rig = read_log(fix / "seed_rig_40s.csv.gz"), load_rig(fix / "rig.toml")
    t = np.asarray(rec.t)
    late = replace(rec, i=np.interp(t + delay, t, np.asarray(rec.i)))
    plain = KarnoppLS(n_boot=0).identify(late, rig)
    assert plain.params["Fv_neg"] < 0.98 * TRUTH["Fv_neg"]  # the bias the column removes
    assert "command_delay_s" not in plain.diagnostics
    res = KarnoppLS(n_boot=0, delay=True).identify(late, rig)
    for name, value in TRUTH.items():
        assert res.params[name] == pytest.approx(value, rel=0.01), name
    assert res.diagnostics["command_delay_s"] == pytest.approx(delay, rel=0.15)
