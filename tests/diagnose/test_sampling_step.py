"""Gate G6's sampling check read again at each selection step, a payload candidate with
its own fitted force in the model (``pipeline._sampling_refusals``; issue 14, helper
gainband).

Truth: the payload planted into BAM's two fixture runs (kp 400, pooled and calibrated as
the benchmark pools them: ``bampool-400``), and the independent plant's 200 Hz log of a
1 kHz loop with nothing wrong (benchmarks/plant2, which shares no code with fricq), the
log the check was built for. Each test takes seconds.
"""

import numpy as np
import pytest
from scipy.signal import savgol_filter

from fricq.diagnose import diagnose
from tests.diagnose.plant2_records import diagnosis as _diagnosis
from tests.diagnose.test_gain_bracket import _bam_pool

#: 4x the payload limit the untouched bampool-400 states (0.001078 kg m^2,
#: benchmarks/diagnose/results_planted_limit.json): refused by G6 before this change
PLANTED_DM = 0.004312


def _noisy_acceleration(rec):
    """The benchmark's former payload motion: velocity and acceleration on ~30 ms (7
    samples at BAM's 189 Hz), the acceleration up to 58 % (rms) the encoder's
    twice-differentiated noise and its clock's jitter."""
    dt = float(np.median(np.diff(rec.t)))
    n = max(7, int(round(0.03 / dt)) | 1)
    return (savgol_filter(rec.x, n, 3, deriv=1, delta=dt),
            savgol_filter(rec.x, n, 3, deriv=2, delta=dt))


def _planted_payload(planted, recs, rig):
    unit = planted.plant(recs, rig, "payload_mass", 1.0, 1.0, "bampool")[1]["delta_M"]
    prec, truth = planted.plant(recs, rig, "payload_mass", PLANTED_DM / unit, 1.0,
                                "bampool")
    assert truth["delta_M"] == pytest.approx(PLANTED_DM, rel=1e-9)
    return prec


def test_planted_payload_on_bam_pool_is_named_and_the_pool_keeps_its_load_friction():
    # the payload's force of the motion (planted.smoothed: its acceleration's noise at
    # most 5 % of it): the half-rate gain moves 0.022 < 0.03, the payload is not refused
    planted, recs, rig, given, untouched = _bam_pool()
    res = diagnose(_planted_payload(planted, recs, rig), rig, n_boot=0, given=given)
    cs = res.evidence["current_sampling"]
    assert cs["moved"] <= cs["allowed"] and "payload_mass" not in cs["not_identified"], cs
    assert [f.effect for f in res.findings] == ["payload_mass", "load_dependent_friction"]
    assert res.findings[0].parameters["delta_M"] == pytest.approx(PLANTED_DM, rel=0.30)
    assert [f.effect for f in untouched.findings] in ([], ["load_dependent_friction"])


def test_payload_with_a_noisy_force_is_read_with_its_own_force(monkeypatch):
    # a force -dM a with the encoder's noise in a is read into the duty's gain by a share
    # that differs between bands: 0.683 on the own windows, 0.706 and 0.721 at half rate
    # (a move of 0.037 > G1's 0.03), so the baseline reading refuses every gain-type
    # candidate. With the payload's own fitted force in the model the gain reads as the
    # untouched pool's does (0.89, moves below 0.03) and the payload is named, within
    # 30 % of the truth
    planted, recs, rig, given, untouched = _bam_pool()
    monkeypatch.setattr(planted, "smoothed", _noisy_acceleration)
    res = diagnose(_planted_payload(planted, recs, rig), rig, n_boot=0, given=given)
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


def test_an_accepted_force_is_held_in_the_re_read_as_fitted():
    # BAM's kp 800 pool (../shared/realdata) with a spring concealed at 2 Fc and accepted:
    # re-read with the spring held at its fitted stiffness the gain is one constant across
    # the bands (moves 0.011 at half rate, 0.029 on the longer windows; the untouched pool
    # 0.018 and 0.047, same sign) and the load friction its untouched record holds stays
    # open; as a free column, each band refitting it its own way, the reading moved by
    # 0.041 at half rate, past G1's 0.03, and refused it (the first version of the re-read)
    from fricq.diagnose.pipeline import (
        _current_gain,
        _gain_moves,
        _gain_on,
        _pooled,
        _record_rigs,
        _sampling_forms,
    )
    from fricq.diagnose.select import build_equations, fit_one

    planted = pytest.importorskip("benchmarks.diagnose.planted")
    if not all(p.exists() for p in planted.RECORDS["bampool-800"][0]):
        pytest.skip("../shared/realdata (BAM) absent")
    recs, rigs, given = planted.load_record("bampool-800")  # both runs at servo gain 800
    (rig,), _meta, given = planted.calibrated_rigs(recs, rigs, given)
    fc = 0.084  # the pooled baseline's Fc [N m] (docs/realdata.md, "Magnitudes")
    prec, truth = planted.plant(recs, rig, "cable_spring", 2.0, fc, "bampool-800")
    base = _pooled(prec, _record_rigs(prec, rig), None, given)
    spring = fit_one("cable_spring", base.wd, base.eq, select_until=base.t_sel, q=base.q,
                     Fs=base.Fs)
    assert spring.params["k"] == pytest.approx(truth["k"], rel=0.1)  # measured +4 %
    _window, forms, longer = _sampling_forms(base)
    assert longer is not None
    held = [_gain_on(base, f, [spring]) for f in [*forms, longer]]
    free = [_current_gain(w, base.mech, until,
                          build_equations(w, base.mech, [spring], select_until=until))
            for w, until in [*forms, longer]]
    floor = 0.03  # G1's floor of the force-constant scale
    moved, _moved_window, unseen = _gain_moves(held[:3], held[3], floor)
    assert moved <= floor and not unseen, held  # the check's rule: not refused
    assert _gain_moves(free[:3], free[3], floor)[0] > floor, free
