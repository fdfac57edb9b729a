"""Karnopp LS on records of the independent plant (benchmarks/plant2), issue 15 target 4.

The plant shares no code with fricq (semi-implicit Euler, time-stepping friction, its own
sensor chain): control at 2 kHz logged every other tick with a second-order 30 Hz velocity
observer, and the light cart at 1 kHz with a first-order one. The rig TOML holds only what a
user knows, and ``identify`` runs with its defaults (the analysis rate chosen from the log).
Tolerances are the issue's: Fc within 2 %, Fv within 5 % of the plant's own parameters.
"""

from pathlib import Path

import pytest

from benchmarks.plant2 import write
from fricq.identify import identify
from fricq.io import read_log
from fricq.rig import load_rig

DURATION = 30.0


@pytest.mark.parametrize("combo", ["heavy-2k-dec2-obs2", "light-1k-obs1"])
def test_karnopp_ls_on_an_independent_plant(tmp_path: Path, combo: str) -> None:
    import json

    csv, truth_path, rig_path = write(tmp_path, combo, "N0", seed=11, duration=DURATION)
    truth = json.loads(truth_path.read_text())["rig"]
    report = identify(read_log(csv), load_rig(rig_path), methods=("karnopp_ls",))
    params = report.answer.parameters
    for name, tol in (("Fc_pos", 0.02), ("Fc_neg", 0.02), ("Fv_pos", 0.05), ("Fv_neg", 0.05)):
        value = params[name].value
        assert value == pytest.approx(truth[name], rel=tol), (name, value, truth[name])
