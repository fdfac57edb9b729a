"""Does the stated detection limit of a delay or lag tell the truth? (issue 14)

``minimum_detectable["actuator_delay"]`` is the smallest delay that, planted into the
record's own command, passes gates G1-G3 of the held-out multiple-shooting profile
(:func:`fricq.diagnose.limits._shooting_limit`). Checked on the fixtures' real records
(``fixtures/realdata``, see its ATTRIBUTION.md; skipped when absent) against planted
truth, the delay planted as ``benchmarks/diagnose/planted.py`` plants it (``u'(t) = u(t +
d)``): on EMPS (1 kHz) 3x the stated limit is named within 30 % and 0.3x is not; on BAM's
``sin_time_square`` run (189 Hz, 6 s), where 2-3 log samples planted were not named
(docs/realdata.md, "Delays on a slow log"), the limit lies above them; on the independent
plant logged at 200 Hz a delay of 8 samples, beyond the former grid, is named within 30 %.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.diagnose import diagnose
from fricq.diagnose.catalogue import EFFECTS, Context
from fricq.diagnose.limits import _planted_command, detection_limit
from fricq.diagnose.text import limits_text
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import Rig, load_rig, stated_keys
from tests.diagnose.bam_fixture import calibrated_bam_run

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
BAM_LOG = FIX / "bam" / "2026-01-15_10h29m37.json"  # sin_time_square, servo gain 400
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
N_BOOT = 19


def _late(rec: Recording, d: float) -> Recording:
    """`rec` logged as if its command acted `d` [s] after its stamp (the planted delay)."""
    return replace(rec, i=np.interp(rec.t + d, rec.t, rec.i))


def _named_delay(rec: Recording, rig: Rig, given: frozenset[str], old: set[str]
                 ) -> float | None:
    """The delay of the first finding the untouched record lacks, if it names one (the
    delay, or the lag listing it as an equal alternative)."""
    res = diagnose(rec, rig, n_boot=N_BOOT, given=given, closed_loop=False)
    new = [f for f in res.findings if f.effect not in old]
    if not new:
        return None
    p = new[0].parameters_for("actuator_delay")
    return None if p is None else float(p["delay"])


def _emps() -> tuple[Recording, Rig, frozenset[str]]:
    if not EMPS_MAT.exists():
        pytest.skip("EMPS fixture absent")
    rig_path = FIX / "emps" / "rig.toml"
    rec = read_log(EMPS_MAT, FIX / "emps" / "map.toml")
    k = rec.t <= rec.t[0] + 8.0  # the first 8 s, as test_detectable's
    rec = replace(rec, t=rec.t[k], i=rec.i[k], x=rec.x[k],
                  xdot=None if rec.xdot is None else rec.xdot[k],
                  x_ref=None if rec.x_ref is None else rec.x_ref[k])
    return rec, load_rig(rig_path), stated_keys(rig_path)


def test_planted_command_is_the_delay_and_the_inverse_lag_piece_by_piece():
    # the command the limit plants into: a whole-sample delay is the log shifted exactly;
    # the lag's inverse, lagged by the catalogue's own lag, returns the command; pooled
    # pieces are shifted each on its own
    dt = 0.001
    t = np.arange(4000) * dt
    u = np.sin(2 * np.pi * 3.0 * t) + 0.3 * np.sin(2 * np.pi * 11.0 * t)
    wd = type("W", (), {"i": u, "dt": dt, "pieces": None})()
    late = _planted_command(wd, "actuator_delay", 3 * dt)  # type: ignore[arg-type]
    assert np.allclose(late[:-3], u[3:])
    lead = _planted_command(wd, "actuator_lag", 0.004)  # type: ignore[arg-type]
    ctx = Context(mech=None, Fc=1.0, current=lead)  # type: ignore[arg-type]
    back = EFFECTS["actuator_lag"].design(wd, ctx, 4.0)[1]  # 4 samples = 4 ms
    assert np.max(np.abs(back[200:] - u[200:])) < 0.02 * np.max(np.abs(u))
    pooled = type("W", (), {"i": u, "dt": dt, "pieces": np.array([0, 2000, 4000])})()
    two = _planted_command(pooled, "actuator_delay", 3 * dt)  # type: ignore[arg-type]
    assert np.allclose(two[:1997], u[3:2000]) and np.all(two[1997:2000] == u[1999])
    assert np.allclose(two[2000:3997], u[2003:])


@pytest.mark.skipif(not EMPS_MAT.exists(), reason="EMPS fixture absent")
def test_emps_delay_at_three_times_the_stated_limit_is_named_and_not_at_a_third():
    rec, rig, given = _emps()
    base = diagnose(rec, rig, n_boot=N_BOOT, given=given, closed_loop=False)
    stated = base.minimum_detectable["actuator_delay"]
    assert "note" not in stated, stated  # reached on the grid (1-48 ms at 1 kHz)
    limit = float(stated["delay"])
    # the stated scan stops at G1's floor (1.49 samples); the finer one goes below it (a
    # delay planted there may pass at the grid's 2 samples) and is never above it
    assert limit >= 1.49 * rec.sample_time * (1 - 1e-6)
    fine = float(detection_limit(base, "actuator_delay")["delay"])
    assert 0.5 * limit <= fine <= limit
    old = {f.effect for f in base.findings}
    got = _named_delay(_late(rec, 3.0 * limit), rig, given, old)
    assert got is not None, "a delay at 3x the stated limit was not named"
    assert got == pytest.approx(3.0 * limit, rel=0.3)
    assert _named_delay(_late(rec, 0.3 * limit), rig, given, old) is None




@pytest.mark.skipif(not BAM_LOG.exists(), reason="BAM fixture absent")
def test_bam_delay_limit_on_the_longer_grid_lies_above_the_delays_not_named():
    # the grid reaches G6's 50 ms on the 189 Hz log (1-8 samples, and 10 beyond the
    # range; it ended at 5): the limit is reached on it, above the 3 samples that,
    # planted, are not named within 30 % (G1's floor of 1.49 samples, the first limit
    # stated, promised them). (8 samples planted are named, but this run's own delay
    # profile falls to the grid's top untouched: docs/diagnose.md, Catalogue)
    rec, rig, given = calibrated_bam_run()
    dt = rec.sample_time
    base = diagnose(rec, rig, n_boot=N_BOOT, given=given, closed_loop=False)
    stated = base.minimum_detectable["actuator_delay"]
    assert "note" not in stated, stated
    assert 4.5 * dt < float(stated["delay"]) < 8 * dt
    assert float(stated["grid_top"]) > 6.5 * dt
    old = {f.effect for f in base.findings}
    got = _named_delay(_late(rec, 3 * dt), rig, given, old)
    assert got is None or abs(got - 3 * dt) > 0.3 * 3 * dt, got


def test_plant2_delay_beyond_the_former_grid_is_named_on_a_slow_log(tmp_path_factory):
    # the independent plant logged at 200 Hz (light-1k-dec5-obs2, its null): 8 samples
    # (40 ms) planted were named at the former grid's top, 5 samples (25 ms, -37.5 %);
    # the grid reaches G6's 50 ms now
    from tests.diagnose.plant2_records import N_BOOT as N2
    from tests.diagnose.plant2_records import files

    csv, _truth, rig_path = files(tmp_path_factory, "light-1k-dec5-obs2", "N0")
    rec, rig, given = read_log(csv), load_rig(rig_path), stated_keys(rig_path)
    d = 8 * rec.sample_time
    res = diagnose(_late(rec, d), rig, n_boot=N2, seed=7, given=given, closed_loop=False)
    assert res.findings, res.evidence
    p = res.findings[0].parameters_for("actuator_delay")
    assert p is not None, [f.effect for f in res.findings]
    assert p["delay"] == pytest.approx(d, rel=0.3)


@pytest.mark.parametrize(("case", "effect", "key", "rel"),
                         [("S7", "actuator_delay", "delay", 0.3),
                          ("S7l", "actuator_lag", "tau", 0.35)])
def test_plant2_limit_on_the_null_lies_below_the_delay_and_lag_it_names(
        tmp_path_factory, case, effect, key, rel):
    # the independent plant's truth: the light rig's null (1 kHz log) states a limit
    # below the 4 ms delay (S7) and the 3 ms lag (S7l) the same rig is named with, to
    # the plant2 benchmark's own tolerances (benchmarks/plant2/cases.py)
    from tests.diagnose.plant2_records import diagnosis

    null, _ = diagnosis(tmp_path_factory, "light-1k-obs1", "N0")
    stated = null.minimum_detectable[effect]
    assert "note" not in stated, stated
    res, truth = diagnosis(tmp_path_factory, "light-1k-obs1", case)
    true = truth["parameters"][key]
    assert float(stated[key]) < true
    assert res.findings, res.evidence
    p = res.findings[0].parameters_for(effect)
    assert p is not None, [f.effect for f in res.findings]
    assert p[key] == pytest.approx(true, rel=rel)


def test_a_limit_not_reached_reads_as_a_lower_bound_in_the_text():
    # "not reached": the gates still fail at the stated size, so it is no smallest size
    u = {"force": "N", "stiffness": "N/m", "inertia": "kg", "viscous": "N s/m",
         "position": "m"}
    line = limits_text({
        "actuator_delay": {"delay": 0.0266, "unit": "s", "basis": "held-out multiple "
                           "shooting; not reached: G2 held out still fail(s) at the grid's "
                           "top", "note": "not detectable at or below this value"},
        "actuator_lag": {"tau": 0.0172, "up_to": 0.027, "unit": "s", "basis": "held-out "
                         "multiple shooting; pass from here on to 0.027 s"},
        "cable_spring": {"k": 12.5, "unit": "N/m", "basis": "G1-G3 as the gates score it"},
    }, u)
    assert line == ("actuator_delay delay > 0.0266 s (not reached); "
                    "actuator_lag tau 0.0172 s up to 0.027 s; cable_spring k 12.5 N/m")
