"""The limit-sized planted experiment (``benchmarks/diagnose/planted.py --sizing limit``):
each effect's stated limit converts to the planted parameter exactly (planted coefficient
== multiple x limit), on the EMPS record (linear, delay in s) and a BAM run (rotary, delay
in log samples, pooled runs), and a multiple that is not physical is not planted."""

import numpy as np
import pytest

planted = pytest.importorskip("benchmarks.diagnose.planted")

from fricq.io import read_log  # noqa: E402
from fricq.rig import load_rig  # noqa: E402

FIX = planted.FIX
EMPS = planted.ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
BAM_LOGS = sorted((FIX / "bam").glob("*.json"))

#: Limits of the size EMPS and BAM state (results_planted.json), any positive value does
LIMITS = {"cable_spring": 9.3, "position_dependent_friction": 0.096, "cogging": 1.14,
          "payload_mass": 3.54, "actuator_delay": 0.002, "force_constant_error": 0.036}


def _records(name):
    if name == "emps":
        if not EMPS.exists():
            pytest.skip("EMPS fixture absent")
        return [read_log(EMPS, FIX / "emps" / "map.toml")], load_rig(FIX / "emps" / "rig.toml")
    if len(BAM_LOGS) < 2:
        pytest.skip("BAM fixture absent")
    return ([read_log(p, FIX / "bam" / "map.toml") for p in BAM_LOGS],
            load_rig(FIX / "bam" / "rig.toml"))


@pytest.mark.parametrize("name", ["emps", "bampool-400"])
@pytest.mark.parametrize("effect", sorted(LIMITS))
def test_limit_level_plants_multiple_times_the_limit(name, effect):
    recs, rig = _records(name)
    if name != "emps":
        recs = recs[:1] if effect == "actuator_delay" else recs  # one run and a pool
    fc = 21.6 if name == "emps" else 0.042
    lim = LIMITS[effect] * (1.0 if name == "emps" else 0.01)
    for m in planted.LIMIT_MULTIPLES:
        level = planted.limit_level(recs, rig, effect, m * lim, fc, name)
        truth = planted.plant(recs, rig, effect, level, fc, name)[1]
        assert planted.planted_value(effect, truth, fc) == pytest.approx(m * lim, rel=1e-12)
    if effect == "actuator_delay" and name != "emps":  # BAM's delay is in log samples
        dt = float(recs[0].t[1] - recs[0].t[0])
        assert level == pytest.approx(4.0 * lim / dt, rel=0.05)


def test_not_plantable_cases_are_reported_with_their_reason():
    recs, rig = _records("emps")
    md = {"force_constant_error": {"one_minus_scale": 0.3, "basis": "G1-G3 pass"},
          "payload_mass": {"delta_M": 3.0, "basis": "G1-G3 pass"},
          "cable_spring": {"k": 0.5, "basis": "not reached: G2 held out still fail(s) here"},
          "actuator_delay": {"delay": 0.02, "basis": "effect-size floor (G1) only"}}
    untouched = {"fc_weak": 21.6, "minimum_detectable": md}

    def sized(effect, m):
        return planted.limit_levels(recs, rig, "emps", effect, m, untouched, None)

    # s = 1 - 0.6 = 0.4 lies below the catalogue's range [0.5, 1.5]; s = 1 - 1.2 is no drive
    assert "G6: the planted scale = 0.4 " in sized("force_constant_error", 2.0)["reason"]
    assert "s = 1 - 1.2 <= 0" in sized("force_constant_error", 4.0)["reason"]
    # the catalogue's G6 range of delta_M is [-1, 10] kg: 6 kg inside, 12 kg outside
    assert sized("payload_mass", 2.0)["target"] == pytest.approx(6.0)
    assert sized("payload_mass", 2.0)["level"] is not None
    assert "G6" in sized("payload_mass", 4.0)["reason"]
    assert sized("actuator_delay", 2.0)["level"] == pytest.approx(0.04)
    assert "G6" in sized("actuator_delay", 4.0)["reason"]  # 80 ms > 50 ms
    assert sized("cable_spring", 2.0)["reason"].startswith("no stated limit: not reached")
    assert sized("cogging", 2.0)["reason"].startswith("no untouched diagnosis")


BAM_SIN = FIX / "bam" / "2026-01-15_10h29m14.json"  # sin_sin, servo gain 400


@pytest.mark.skipif(not BAM_SIN.exists(), reason="BAM fixture absent")
def test_cogging_between_grid_pitches_is_named_at_its_pitch():
    """A cogging at 0.04 rad lies between the cogging grid's 0.0397 and 0.0429 rad; over
    the ~53 pitches this run travels the column's phase at 0.0397 drifts against the
    effect's (held-out gain -0.13 there, 2 of 4 phase directions never named). The
    selection refines the pitch between the grid values (``Effect.refine``), so the
    limit is stated at the pitch itself, and at 3x that limit both the sine and the
    cosine phase are named with the planted amplitude within 30 % and the pitch within
    1 %."""
    import json
    from dataclasses import replace

    from fricq.diagnose import diagnose
    from fricq.diagnose.limits import detection_limit
    from fricq.diagnose.rigs import drive_gain
    from fricq.rig import stated_keys

    rig_path = FIX / "bam" / "rig.toml"
    rec = read_log(BAM_SIN, FIX / "bam" / "map.toml")
    rig = load_rig(rig_path)
    kp = float(json.loads(BAM_SIN.read_text())["kp"]) * planted.BAM_KP_PER_REGISTER
    rig = replace(rig, controller=replace(rig.controller, kp=kp))
    given = stated_keys(rig_path)
    rig, _meta = planted.calibrated([rec], rig, given)
    given = given | {"rig.J", "rig.mgl"}
    base = diagnose(rec, rig, n_boot=19, given=given)
    lim = detection_limit(base, "cogging", 0.04)
    assert "fitted_at" not in lim
    amp = 3.0 * lim["amplitude"]
    for phase in (0.0, np.pi / 2):
        fe = -amp * np.sin(2 * np.pi * rec.x / 0.04 + phase)
        res = diagnose(replace(rec, i=np.asarray(rec.i) - fe / drive_gain(rig)), rig,
                       n_boot=19, given=given)
        f = next(f for f in res.findings
                 if f.effect not in {g.effect for g in base.findings})
        assert f.effect == "cogging"
        assert f.parameters["amplitude"] == pytest.approx(amp, rel=0.3)
        assert f.parameters["pitch"] == pytest.approx(0.04, rel=0.01)
