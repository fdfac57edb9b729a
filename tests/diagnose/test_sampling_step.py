"""Gate G6's sampling check read again at each selection step, a payload candidate with
its own fitted force in the model (``pipeline._sampling_refusals``; issue 14, helper
gainband).

Truth: the payload planted into BAM's two fixture runs (kp 400, pooled and calibrated as
the benchmark pools them: ``bampool-400``), and the independent plant's 200 Hz log of a
1 kHz loop with nothing wrong (benchmarks/plant2, which shares no code with fricq), the
log the check was built for. Each test takes seconds.
"""

import pytest

from fricq.diagnose import diagnose
from tests.diagnose.plant2_records import diagnosis as _diagnosis
from tests.diagnose.test_gain_bracket import _bam_pool

#: 4x the payload limit the untouched bampool-400 states (0.001078 kg m^2,
#: benchmarks/diagnose/results_planted_limit.json): refused by G6 before this change
PLANTED_DM = 0.004312


def test_planted_payload_on_bam_pool_is_read_with_its_own_force():
    # unmodelled, the planted -dM a is read into the duty's gain by a share that differs
    # between bands: 0.683 on the own windows, 0.706 and 0.721 at half rate (a move of
    # 0.037 > G1's 0.03), so the baseline reading refuses every gain-type candidate. With
    # the payload's own fitted force in the model the gain reads as the untouched pool's
    # does (0.89, moves below 0.03) and the payload is named, within 30 % of the truth
    planted, recs, rig, given, untouched = _bam_pool()
    unit = planted.plant(recs, rig, "payload_mass", 1.0, 1.0, "bampool")[1]["delta_M"]
    prec, truth = planted.plant(recs, rig, "payload_mass", PLANTED_DM / unit, 1.0,
                                "bampool")
    assert truth["delta_M"] == pytest.approx(PLANTED_DM, rel=1e-9)
    res = diagnose(prec, rig, n_boot=0, given=given)
    cs = res.evidence["current_sampling"]
    assert "payload_mass" in cs["not_identified"], cs  # the reading without the payload
    assert cs["moved"] > cs["allowed"]
    assert "payload_mass" not in cs["not_identified_by_step"][0], cs
    assert res.findings and res.findings[0].effect == "payload_mass", res.findings
    assert res.findings[0].parameters["delta_M"] == pytest.approx(PLANTED_DM, rel=0.30)
    # the untouched pool: no gain-type finding appears (it names BAM's load friction only)
    cs0 = untouched.evidence["current_sampling"]
    assert all(set(s) >= set(cs0["not_identified_bracket"])
               for s in cs0["not_identified_by_step"])
    assert [f.effect for f in untouched.findings] in ([], ["load_dependent_friction"])


def test_decimated_log_with_nothing_wrong_still_refuses_the_payload(tmp_path_factory):
    # plant2's 1 kHz loop logged at 200 Hz, nothing missing: the aliased chatter misreads
    # the current's gain (0.80 on the own windows, 0.92-0.93 at half rate). A payload
    # fitted on the own windows absorbs the own misreading, and held at that value it
    # over-corrects the half-rate and longer windows: still refused at every step
    res, truth = _diagnosis(tmp_path_factory, "light-1k-dec5-obs2", "N0")
    assert truth["parameters"] == {}
    cs = res.evidence["current_sampling"]
    assert cs["checked"] and cs["not_identified_by_step"], cs
    for refused in cs["not_identified_by_step"]:
        assert {"payload_mass", "force_constant_error"} <= set(refused), cs
    assert res.verdict == "nothing_missing", [f.effect for f in res.findings]
