"""The drive gain read both ways (``evidence.current_sampling``: ``scale_log`` with the
current as the regressor, as the ``force_constant_error`` candidate reads it;
``scale_forward`` with the current as the target) and the bracket that refuses the force
constant where they differ (issue 14; docs/realdata.md, "The force constant on a joint").

Truth: the planted scale on BAM's two fixture runs (kp 400, pooled as the benchmark pools
them, J and mgl calibrated on them), and the independent plant's own scale
(benchmarks/plant2, which shares no code with fricq). Each test takes seconds.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from fricq.diagnose import diagnose
from fricq.io import read_log
from fricq.rig import load_rig

ROOT = Path(__file__).resolve().parents[2]
BAM = ROOT / "fixtures" / "realdata" / "bam"
#: kp 400: sin_sin and sin_time_square (the benchmark's bampool-400)
BAM_RUNS = ("2026-01-15_10h29m14.json", "2026-01-15_10h29m37.json")

_CACHE: dict = {}


def _bam_pool():
    planted = pytest.importorskip("benchmarks.diagnose.planted")
    if not all((BAM / r).exists() for r in BAM_RUNS):
        pytest.skip("BAM fixture runs absent")
    if "pool" not in _CACHE:
        recs = [read_log(BAM / r, BAM / "map.toml") for r in BAM_RUNS]
        rig = load_rig(BAM / "rig.toml")
        given = planted.stated_keys(BAM / "rig.toml")
        rig, _meta = planted.calibrated(recs, rig, given)
        given = given | {"rig.J", "rig.mgl"}
        _CACHE["pool"] = (planted, recs, rig, given,
                          diagnose(recs, rig, n_boot=0, given=given))
    return _CACHE["pool"]


def test_untouched_bam_pool_reads_one_forward_and_less_with_the_duty_as_regressor():
    # J and mgl were fitted on these runs with the duty as the target (planted.calibrated,
    # every row): read the same way the untouched pool's gain is 1 within 3 % on the
    # diagnosis' selection rows (measured 0.986); read as the candidate reads it, it is
    # that times the share of the duty the rigid joint explains (0.90): 0.89
    _planted, _recs, _rig, _given, res = _bam_pool()
    cs = res.evidence["current_sampling"]
    assert cs["scale_forward"] == pytest.approx(1.0, abs=0.03)
    assert cs["scale_log"] == pytest.approx(cs["scale_forward"] * cs["explained_share"],
                                            abs=2e-3)
    assert cs["scale_log"] < 0.95
    cand = res.candidates["force_constant_error"]["parameters"]["scale"]
    assert cand == pytest.approx(cs["scale_log"], abs=1e-3)
    # no gain-type finding; the one thing this pool names is the gear's load-dependent
    # friction of BAM's own m4 model (tests/diagnose/test_load_friction.py)
    assert [f.effect for f in res.findings] in ([], ["load_dependent_friction"])


@pytest.mark.parametrize("s", [0.9, 0.8])
def test_planted_force_constant_on_bam_is_bracketed_and_not_identified(s):
    # u' = u / s in both runs: the drive applies s times what the log says. Both readings
    # scale with s exactly (the explained share does not move), so the untouched reading
    # decides: forward, 1 - scale is within 30 % of 1 - s (measured +12 %, +5 %); with the
    # duty as the regressor it is not (+98 %, +44 %). Where the two readings differ by
    # more than G1's floor the force constant is not identified (a spring under the P loop
    # rides on the unexplained duty): no finding, the candidate's reading not reported
    planted, recs, rig, given, untouched = _bam_pool()
    planted_recs, truth = planted.plant(recs, rig, "force_constant_error", s, 1.0, "bampool")
    res = diagnose(planted_recs, rig, n_boot=0, given=given)
    cs, cs0 = res.evidence["current_sampling"], untouched.evidence["current_sampling"]
    assert cs["explained_share"] == pytest.approx(cs0["explained_share"], abs=1e-3)
    assert cs["scale_forward"] == pytest.approx(s * cs0["scale_forward"], rel=2e-3)
    assert cs["scale_log"] == pytest.approx(s * cs0["scale_log"], rel=2e-3)
    assert 1.0 - cs["scale_forward"] == pytest.approx(truth["one_minus_scale"], rel=0.30)
    assert abs(1.0 - cs["scale_log"] - truth["one_minus_scale"]) > 0.30 * (1.0 - s)
    assert cs["explained_share"] < 0.97
    assert "force_constant_error" in cs["not_identified"], cs
    assert all(f.effect != "force_constant_error" for f in res.findings)


def test_independent_plant_gain_reads_alike_both_ways_and_is_not_refused(tmp_path):
    # the independent plant's 8 % force-constant error (S9, heavy rig, 500 Hz): the rigid
    # cart explains 99.9 % of the current, so the two readings agree to 0.1 % and both are
    # within 30 % of the truth in 1 - scale (measured 0.915 for 0.92); nothing is refused
    from benchmarks.plant2 import write
    from fricq.diagnose.pipeline import _baseline, _current_gain, current_sampling
    from fricq.rig import stated_keys

    csv, truth_path, rig_path = write(tmp_path, "heavy-500-obs1", "S9", seed=100,
                                      duration=20.0)
    s = json.loads(truth_path.read_text())["parameters"]["scale"]
    base = _baseline(read_log(csv), load_rig(rig_path), None, stated_keys(rig_path))
    cs = current_sampling(base)  # a log of every command: no half-rate reading
    regressor = _current_gain(base.wd, base.mech, base.t_sel)
    assert cs["explained_share"] > 0.99, cs
    assert regressor == pytest.approx(cs["scale_forward"], rel=2e-3)
    for scale in (regressor, cs["scale_forward"]):
        assert 1.0 - scale == pytest.approx(1.0 - s, rel=0.30)
    assert cs["not_identified"] == [], cs


def _iv_pool():
    # the kp 400 pool's baseline (as the diagnosis builds it) and its reference weak form
    iv = pytest.importorskip("benchmarks.diagnose.gain_iv")
    planted, recs, rig, given, _res = _bam_pool()
    if "iv" not in _CACHE:
        from fricq.diagnose.pipeline import _pooled

        base = _pooled(recs, [rig, rig], None, given)
        _CACHE["iv"] = (iv, base, iv.reference_wd(base))
    return (planted, recs, rig, given, *_CACHE["iv"])


def test_reference_instrumented_gain_resists_noise_on_either_side():
    # what the IV reading is for (benchmarks/diagnose/gain_iv.py): noise added to one side
    # of the equation only, the physics unchanged. Logging noise on the duty (1x its std)
    # shrinks the duty-as-regressor reading (measured 0.891 -> 0.56-0.67, seeds 1-3) and
    # 3 encoder counts on the logged position raise the forward one (0.986 -> 1.04-1.08);
    # the IV reading moves by 0.09 at most on either (mean of the seeds: +0.03, -0.02)
    from dataclasses import replace

    from fricq.diagnose.pipeline import _pooled

    _planted, recs, rig, given, iv, base, ref = _iv_pool()
    clean = iv.readings(base)
    q = rig.sensors.x_resolution
    for what, moved in (("duty", "regressor"), ("position", "forward")):
        got = []
        for seed in (1, 2, 3):
            rng = np.random.default_rng(seed)
            noisy = [replace(r, i=r.i + rng.normal(0.0, float(np.std(r.i)), r.i.size))
                     if what == "duty" else
                     replace(r, x=r.x + rng.normal(0.0, 3.0 * q, r.x.size)) for r in recs]
            got.append(iv.readings(_pooled(noisy, [rig, rig], base.model, given)))
        shift = np.mean([g[moved] for g in got]) - clean[moved]
        iv_shift = [g["iv"]["default"]["scale"] - clean["iv"]["default"]["scale"]
                    for g in got]
        assert abs(shift) > 0.05, (what, shift)
        assert abs(float(np.mean(iv_shift))) < 0.04 < abs(shift), (what, iv_shift)
        assert max(abs(s) for s in iv_shift) < 0.1, (what, iv_shift)


@pytest.mark.parametrize("s", [0.9, 0.8])
def test_reference_instrumented_gain_on_bam_is_the_regressor_reading_not_the_forward(s):
    # instrumented by the logged goal the kp 400 pool reads 0.913: 0.02 from the regressor
    # reading (0.891) and 0.07 below the forward one (0.986, = 1 by the calibration), and a
    # planted u / s reads s times that. The instruments disagree (Sargan 17 on 2 df) and
    # the goal explains half (0.50) of the duty's unexplained part: that part is locked to
    # the trajectory, not noise on one side, so the IV reading does not pick the forward
    # one and the bracket keeps refusing the force constant (docs/_incoming_fciv.md)
    planted, recs, rig, given, iv, base, ref = _iv_pool()
    u = iv.readings(base)
    read = u["iv"]["default"]
    assert read["partial_r2"] > 0.9  # a strong first stage
    assert abs(read["scale"] - u["regressor"]) < 0.03
    assert u["forward"] - read["scale"] > 0.03  # G1's floor
    assert read["sargan"] > 10.0  # chi^2(2) at 1 %: 9.2
    assert iv.unexplained_on_reference(base, ref) > 0.3
    from fricq.diagnose.pipeline import _pooled

    planted_recs, truth = planted.plant(recs, rig, "force_constant_error", s, 1.0, "bampool")
    pb = _pooled(planted_recs, [rig, rig], base.model, given)
    got = iv.gain_iv(pb, iv.reference_wd(pb))["scale"]
    assert got == pytest.approx(truth["scale"] * read["scale"], rel=2e-3)


def test_records_without_a_reference_have_no_iv_reading(tmp_path):
    # plant2's carts log no reference (state feedback): the IV reading is unavailable
    iv = pytest.importorskip("benchmarks.diagnose.gain_iv")
    from benchmarks.plant2 import write
    from fricq.diagnose.pipeline import _baseline
    from fricq.rig import stated_keys

    csv, _truth, rig_path = write(tmp_path, "heavy-500-obs1", "S9", seed=100, duration=10.0)
    rec = read_log(csv)
    assert rec.x_ref is None
    base = _baseline(rec, load_rig(rig_path), None, stated_keys(rig_path))
    assert iv.reference_wd(base) is None
