"""The planted experiment's concealment (``benchmarks/diagnose/planted.py`` ``plant()``)
through the rig's command timing: where the diagnosis applies the logged command
``d = [sensors] command_delay`` late, a force of the motion at ``t`` is logged at ``t - d``,
so that the command as applied (:func:`fricq.diagnose.rigs.applied_command`) carries the
force of the motion at its own time."""

from dataclasses import replace

import numpy as np
import pytest

planted = pytest.importorskip("benchmarks.diagnose.planted")

from fricq.diagnose.rigs import applied_command  # noqa: E402
from fricq.io import read_log  # noqa: E402
from fricq.rig import load_rig  # noqa: E402

FIX = planted.FIX
BAM_LOGS = sorted((FIX / "bam").glob("*.json"))


@pytest.mark.parametrize("effect", ["cable_spring", "payload_mass"])
def test_force_is_concealed_where_the_command_acts(effect):
    if not BAM_LOGS:
        pytest.skip("BAM fixture absent")
    rec = read_log(BAM_LOGS[0], FIX / "bam" / "map.toml")
    rig = load_rig(FIX / "bam" / "rig.toml")
    dt = float(np.median(np.diff(rec.t)))
    late = replace(rig, sensors=replace(rig.sensors, command_delay=3.3 * dt))
    (now,), truth = planted.plant([rec], rig, effect, 1.0, 0.04, "bam-400-sin_sin")
    (ahead,), truth_late = planted.plant([rec], late, effect, 1.0, 0.04, "bam-400-sin_sin")
    assert truth_late == truth  # sized on the logged motion either way
    t = np.asarray(rec.t)
    du_now = np.asarray(now.i) - np.asarray(rec.i)
    du_late = np.asarray(ahead.i) - np.asarray(rec.i)
    # the force effects are linear in the motion: logged d ahead exactly
    inner = t + late.sensors.command_delay < t[-1]
    np.testing.assert_allclose(du_late[inner],
                               np.interp(t + late.sensors.command_delay, t, du_now)[inner],
                               rtol=1e-9, atol=1e-12)
    # so the command as applied d late carries the force of the motion at its own time
    # (up to interpolating twice across the log's jittered clock), where the force logged
    # at its own time arrives d late
    def off(planted_rec):
        applied = np.asarray(applied_command(planted_rec, late).i) - np.asarray(
            applied_command(rec, late).i)
        return float(np.sqrt(np.mean((applied[k] - du_now[k]) ** 2)))

    k = (t > t[0] + 2 * late.sensors.command_delay) & inner
    rms = float(np.sqrt(np.mean(du_now[k] ** 2)))
    # measured: spring 0.0004 and 0.030 of the force's rms, payload (an acceleration
    # that jumps between samples) 0.14 and 0.94
    assert off(ahead) < 0.25 * rms
    assert off(ahead) < 0.3 * off(now)
