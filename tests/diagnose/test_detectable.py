"""Does ``minimum_detectable`` tell the truth on a real record? (issue 14)

The stated limit of an effect is the smallest coefficient that, added to the record's own
weak-form target, passes gates G1-G3 (:func:`fricq.diagnose.limits._min_detectable`).
Checked on real records of the fixtures (``fixtures/realdata``, see its ATTRIBUTION.md;
skipped when absent): a cable spring concealed in the logged command as
``benchmarks/diagnose/planted.py`` conceals it (``u' = u - F_e / g``, ``F_e = -k (x -
x0)``, ``g`` the drive gain) at 3x the untouched record's stated ``k`` is named, with
``k`` within 30 % of the planted one; at 0.3x it is not; so is a cogging at 3x and 0.3x
its limit at the planted pitch (:func:`fricq.diagnose.limits.detection_limit`). The
truth is the planted coefficient.

On BAM's 6 s runs the former in-sample formula stated ``k`` = 0.026 N m/rad (servo gain
100, ``sin_sin``) where 6.4x that (1 Fc) was still missed at G3: the record's effective
sample size is ~10 (docs/diagnose.md, "What the record could have shown").
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.diagnose import diagnose
from fricq.diagnose.limits import detection_limit
from fricq.diagnose.rigs import drive_gain
from fricq.diagnose.select import _design, _fit_candidate, fit_candidate_multi
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import Rig, load_rig, stated_keys
from tests.diagnose.bam_fixture import calibrated_bam_run

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
BAM_LOG = FIX / "bam" / "2026-01-15_10h29m37.json"  # sin_time_square, servo gain 400
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
N_BOOT = 19


def _spring(rec: Recording, rig: Rig, k: float) -> Recording:
    """`rec` with a spring ``-k (x - median x)`` concealed in its logged command."""
    x0 = float(np.median(rec.x))
    return replace(rec, i=np.asarray(rec.i) + k * (rec.x - x0) / drive_gain(rig))


def _cogging(rec: Recording, rig: Rig, amp: float) -> Recording:
    """`rec` with a cogging ``-amp sin(2 pi x / PITCH + 0.3)`` concealed (planted.py's)."""
    fe = -amp * np.sin(2 * np.pi * rec.x / PITCH + 0.3)
    return replace(rec, i=np.asarray(rec.i) - fe / drive_gain(rig))


#: The cogging pitch planted [rad] (planted.py's on BAM).
PITCH = 0.04


def _named(rec: Recording, rig: Rig, given: frozenset[str], effect: str, key: str,
           old: set[str]) -> float | None:
    """`key` of the first finding the untouched record lacks, if it names `effect`."""
    res = diagnose(rec, rig, n_boot=N_BOOT, given=given)
    new = [f for f in res.findings if f.effect not in old]
    if not new:
        return None
    p = new[0].parameters_for(effect)
    return None if p is None else float(p[key])


def _check(rec: Recording, rig: Rig, given: frozenset[str], effect: str = "cable_spring"
           ) -> float:
    """The stated limit of `effect`; asserts 3x it is named within 30 %, 0.3x is not."""
    base = diagnose(rec, rig, n_boot=N_BOOT, given=given)
    old = {f.effect for f in base.findings}
    if effect == "cable_spring":
        key, plant = "k", _spring
        limit = float(base.minimum_detectable[effect][key])
    else:  # at the planted pitch, not only the grid values the diagnosis states
        key, plant = "amplitude", _cogging
        limit = float(detection_limit(base, effect, PITCH)[key])
    assert limit > 0
    got = _named(plant(rec, rig, 3.0 * limit), rig, given, effect, key, old)
    assert got is not None, f"{effect} at 3x the stated limit was not named"
    assert got == pytest.approx(3.0 * limit, rel=0.3)
    assert _named(plant(rec, rig, 0.3 * limit), rig, given, effect, key, old) is None
    return limit




@pytest.mark.skipif(not BAM_LOG.exists(), reason="BAM fixture absent")
def test_bam_spring_at_three_times_the_stated_limit_is_named_and_not_at_a_third():
    limit = _check(*calibrated_bam_run())
    # G3 on a correlated residual: far above the in-sample 5 % formula's ~0.02 N m/rad
    assert limit > 0.05


@pytest.mark.skipif(not BAM_LOG.exists(), reason="BAM fixture absent")
def test_bam_cogging_at_three_times_its_limit_at_the_planted_pitch_is_named():
    _check(*calibrated_bam_run(), effect="cogging")


@pytest.mark.skipif(not EMPS_MAT.exists(), reason="EMPS fixture absent")
def test_emps_spring_at_three_times_the_stated_limit_is_named_and_not_at_a_third():
    # the record's first 8 s (three diagnoses of the whole 24.8 s took ~35 s)
    rig_path = FIX / "emps" / "rig.toml"
    rec = read_log(EMPS_MAT, FIX / "emps" / "map.toml")
    k = rec.t <= rec.t[0] + 8.0
    rec = replace(rec, t=rec.t[k], i=rec.i[k], x=rec.x[k],
                  xdot=None if rec.xdot is None else rec.xdot[k],
                  x_ref=None if rec.x_ref is None else rec.x_ref[k])
    _check(rec, load_rig(rig_path), stated_keys(rig_path))


DFKI = FIX / "dfki"


@pytest.mark.skipif(not (DFKI / "sysid_data_measured.csv").exists(),
                    reason="DFKI fixture absent")
def test_dfki_cogging_in_cosine_phase_is_named_at_its_planted_pitch():
    # ~125 periods of travel at 0.04 rad: the grid's 8 % steps rank 0.0368 above the
    # bracketing 0.0397 and 0.0429 in this phase, so refining about the best grid value
    # alone stayed below 0.0397 (cv ~0.3, G3 failed) at 1x-4x the limit
    rig_path = DFKI / "rig.toml"
    rec, rig = read_log(DFKI / "sysid_data_measured.csv", DFKI / "map.toml"), load_rig(rig_path)
    given = stated_keys(rig_path)
    base = diagnose(rec, rig, n_boot=N_BOOT, given=given)
    amp = 2.0 * float(detection_limit(base, "cogging", PITCH)["amplitude"])
    fe = -amp * np.cos(2 * np.pi * rec.x / PITCH)
    res = diagnose(replace(rec, i=np.asarray(rec.i) - fe / drive_gain(rig)), rig,
                   n_boot=N_BOOT, given=given)
    assert res.findings and res.findings[0].effect == "cogging"
    p = res.findings[0].parameters_for("cogging")
    # the profile's width over N periods is ~1/N: 0.8 %
    assert p["pitch"] == pytest.approx(PITCH, rel=0.005)
    assert p["amplitude"] == pytest.approx(amp, rel=0.3)


@pytest.mark.skipif(not (DFKI / "sysid_data_measured.csv").exists(),
                    reason="DFKI fixture absent")
def test_dfki_cogging_column_replicates_refine_as_the_record_does():
    # the bootstrap's replicate fit (fit_candidate_multi) searches the pitch as the
    # record's own fit does: the column at 0.04 rad in cosine phase, at 2x its stated
    # limit, added to the untouched target, is placed at 0.04 by both
    rig_path = DFKI / "rig.toml"
    rec, rig = read_log(DFKI / "sysid_data_measured.csv", DFKI / "map.toml"), load_rig(rig_path)
    base = diagnose(rec, rig, n_boot=0, given=stated_keys(rig_path))
    wd, eq = base.maps["wd"], base.maps["eq_after"]
    amp = 2.0 * float(detection_limit(base, "cogging", PITCH)["amplitude"])
    cols, _cur = _design("cogging", wd, eq.ctx, PITCH)
    y = eq.cart_y + amp * cols[1]
    record = _fit_candidate("cogging", wd, replace(eq, cart_y=y))
    reps = fit_candidate_multi("cogging", wd, eq, np.column_stack([eq.cart_y, y]))
    assert record.nl == pytest.approx(PITCH, rel=0.005)
    assert reps[1].nl == record.nl
    assert reps[1].gain == pytest.approx(record.gain, abs=1e-9)
