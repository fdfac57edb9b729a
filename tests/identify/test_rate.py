"""The analysis rate and filter chosen from the log (issue 15, target 4)."""

from pathlib import Path

import numpy as np
import pytest

from fricq.identify import KarnoppLS
from fricq.identify._rate import choose_rate
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.physics import simulate
from fricq.rig import Rig, Sensors

FIX = Path(__file__).parents[2] / "fixtures"
TRUTH = {"Fc_pos": 5.0, "Fc_neg": 9.0, "Fv_pos": 30.0, "Fv_neg": 25.0}  # seed Table 3.1


def test_a_coarse_encoder_is_read_at_ten_counts_per_sample_a_fine_one_at_its_own_rate():
    seed_rig = choose_rate(read_log(FIX / "limit_cycle" / "seed_rig_40s.csv.gz"))
    # IP02 cart encoder 22.75 um, typical speed 0.05 m/s: 220 Hz, as 2000 Hz / 10
    assert seed_rig.count == pytest.approx(2.275e-5, rel=1e-6)
    assert seed_rig.rate == pytest.approx(200.0)
    emps = choose_rate(read_log(FIX / "io" / "emps" / "DATA_EMPS.mat",
                                FIX / "emps" / "map.toml"))
    assert emps.count == 0 and emps.rate == pytest.approx(1000.0, rel=1e-3)  # its own rate


def _logged_at_1khz(seed: int) -> tuple[Recording, Rig]:
    """Control at 2 kHz with the 50 Hz velocity observer, logged at 1 kHz by a logger
    that averages each pair of control ticks' commands."""
    rig = Rig(sensors=Sensors(current_noise=0.02))
    rec = simulate(rig, duration=40.0, seed=seed,
                   x0=(0.0, np.deg2rad(0.1 + 0.2 * seed), 0.0, 0.0)).to_recording()
    n = rec.t.size // 2 * 2
    return Recording(t=rec.t[:n:2], i=0.5 * (rec.i[:n:2] + rec.i[1:n:2]), x=rec.x[:n:2],
                     theta=rec.theta[:n:2], source=f"seed{seed}_1khz"), rig


@pytest.mark.parametrize("seed", [0, 1])
def test_karnopp_ls_with_defaults_on_a_log_decimated_from_the_control_loop(seed):
    rec, rig = _logged_at_1khz(seed)
    res = KarnoppLS().identify(rec, rig)
    for k, v in TRUTH.items():
        # the targets: Fc 2 %, Fv 5 % (measured: 0.9 % / 2.2 % at worst)
        assert res.params[k] == pytest.approx(v, rel=0.02 if k.startswith("Fc") else 0.05), k
    assert res.diagnostics["n_near_turns"] > 0  # the stick-slip corners were left out


def test_leaving_out_the_turns_removes_the_smearing_bias():
    rec = read_log(FIX / "limit_cycle" / "seed_rig_40s.csv.gz")
    rig = Rig()
    guarded = KarnoppLS(fs=100.0, n_boot=0).identify(rec, rig).params
    smeared = KarnoppLS(fs=100.0, n_boot=0, guard_turns=False).identify(rec, rig).params
    # smeared stuck pushes read as slow sliding: a lower Coulomb level, a steeper slope
    assert smeared["Fv_pos"] > guarded["Fv_pos"]
    assert abs(guarded["Fc_pos"] / 5.0 - 1) < abs(smeared["Fc_pos"] / 5.0 - 1)
