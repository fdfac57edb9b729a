"""A delay concealed in a real record, and the rig's stated command timing (issue 14).

``[sensors] command_delay`` states when the logged command acts; the diagnosis reads the
command shifted by it, so an ``actuator_delay`` is what lies beyond it. Checked on the
fixtures' real records (``fixtures/realdata``, see its ATTRIBUTION.md; skipped when
absent): BAM's ``sin_time_square`` run at servo gain 400 (189 Hz log) and EMPS (1 kHz),
each with a delay planted as ``benchmarks/diagnose/planted.py`` plants it, ``u'(t) =
u(t + d)``; the truth is the planted ``d``. (On the 6 s BAM runs the shooting profile
does not resolve 2-4 samples held out, docs/realdata.md "Delays on a slow log"; EMPS's
does, to the sample.)
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.diagnose import diagnose
from fricq.diagnose.calibrate import infer_sensor_chain
from fricq.diagnose.rigs import applied_command, plant_mechanics, plant_weak_data
from fricq.diagnose.select import build_equations
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import Rig, load_rig, stated_keys

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
BAM_LOG = FIX / "bam" / "2026-01-15_10h29m37.json"
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
N_BOOT = 4


def _load(log: Path, folder: Path) -> tuple[Recording, Rig]:
    if not log.exists():
        pytest.skip(f"fixture {log} absent")
    return read_log(log, folder / "map.toml"), load_rig(folder / "rig.toml")


def _late(rec: Recording, d: float) -> Recording:
    """`rec` logged as if its command acted `d` [s] after its stamp (the planted delay)."""
    return replace(rec, i=np.interp(rec.t + d, rec.t, rec.i))


def _stated(rig: Rig, d: float) -> Rig:
    return replace(rig, sensors=replace(rig.sensors, command_delay=d))


def test_applied_command_is_the_logged_one_shifted_by_the_stated_delay():
    t = np.arange(200) * 0.005
    rec = Recording(t=t, i=np.sin(7.0 * t), x=np.zeros_like(t))
    assert applied_command(rec, Rig()) is rec  # on time: untouched
    late = applied_command(rec, _stated(Rig(), 3 * 0.005))
    assert np.allclose(late.i[3:], rec.i[:-3])  # u(t - d), whole samples exactly
    assert np.all(late.i[:3] == rec.i[0])  # the first value held before the log
    early = applied_command(rec, _stated(Rig(), -0.0025))  # half a sample early
    assert np.allclose(early.i[:-1], 0.5 * (rec.i[:-1] + rec.i[1:]))


def test_stated_command_delay_undoes_a_delay_planted_in_a_bam_run():
    # the weak-form baseline (Coulomb, viscous, the sub-sample timing column) of the run
    # logged 3 samples late with those 3 samples stated is the untouched run's; without
    # them the timing column takes the delay (about -3 samples more)
    rec, rig = _load(BAM_LOG, FIX / "bam")
    given = stated_keys(FIX / "bam" / "rig.toml")
    d = 3 * rec.sample_time

    def coef(r: Recording, rg: Rig) -> np.ndarray:
        wd = plant_weak_data(r, rg, hold=infer_sensor_chain(r, rg, given).hold_weight)
        t_sel = float(wd.t[0] + 0.75 * (wd.t[-1] - wd.t[0]))
        return build_equations(wd, plant_mechanics(rg), [], select_until=t_sel
                               ).base_coef("cart")

    c0, c_late, c_stated = coef(rec, rig), coef(_late(rec, d), rig), coef(_late(rec, d),
                                                                         _stated(rig, d))
    assert np.allclose(c_stated, c0, rtol=2e-3)
    assert c_late[4] - c0[4] == pytest.approx(-3.0, abs=0.5)


def _emps_piece() -> tuple[Recording, Rig]:
    rec, rig = _load(EMPS_MAT, FIX / "emps")
    k = rec.t <= rec.t[0] + 8.0
    return replace(rec, t=rec.t[k], i=rec.i[k], x=rec.x[k],
                   xdot=None if rec.xdot is None else rec.xdot[k],
                   x_ref=None if rec.x_ref is None else rec.x_ref[k]), rig


@pytest.mark.parametrize("d", [0.0, 0.003, -0.002])
def test_benchmark_timing_calibration_reads_a_planted_timing_on_emps(d):
    # the planted-effect benchmark's calibration of the command's own timing
    # (planted.command_timing) on EMPS logged d late (early for d < 0): d to the sample;
    # the untouched axis is on time (its weak-form timing column reads -0.07 samples)
    planted = pytest.importorskip("benchmarks.diagnose.planted")
    rec, rig = _emps_piece()
    given = stated_keys(FIX / "emps" / "rig.toml")
    chain = infer_sensor_chain(rec, rig, given)
    got = planted.command_timing([_late(rec, d)], rig, chain.hold_weight,
                                 chain.x_step_m or chain.x_step_log_m)
    assert got == pytest.approx(d, abs=0.25 * rec.sample_time)


def test_emps_delay_beyond_the_stated_timing_is_found_and_the_stated_part_is_not():
    # EMPS (1 kHz) logged 6 ms late: with 3 ms stated the diagnosis names the 3 ms beyond
    # them, to the sample; with all 6 ms stated it names no delay
    rec, rig = _emps_piece()
    late = _late(rec, 0.006)
    res = diagnose(late, _stated(rig, 0.003), n_boot=N_BOOT, closed_loop=False)
    assert res.to_dict()["sensor_chain"]["command_delay_s"] == 0.003
    assert res.findings, res.verdict
    assert res.findings[0].effect == "actuator_delay"
    assert res.findings[0].parameters["delay"] == pytest.approx(0.003, abs=0.0005)
    res6 = diagnose(late, _stated(rig, 0.006), n_boot=N_BOOT, closed_loop=False)
    assert "actuator_delay" not in {f.effect for f in res6.findings}
