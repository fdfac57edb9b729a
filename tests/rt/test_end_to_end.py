"""End to end: the cart with known friction -> limit cycle -> identify -> compensate.

Lock-step virtual time (deterministic, about 3 s of CPU per 30 s run). The plant is the
simulated cart with the seed rig's Karnopp truth (Fc+ 5 N, Fc- 9 N); the same chain over
loopback UDP in wall-clock time is ``benchmarks/runner``.
"""

import json

import numpy as np

from fricq.cli import main
from fricq.io import read_log
from fricq.rig import Rig

from .test_runner import position_iae

TRUTH = Rig().friction


def test_run_identify_compensate_recovers_the_friction_and_shrinks_the_limit_cycle(
        tmp_path, capsys):
    plain, ident, comp = tmp_path / "plain.frqlog", tmp_path / "id.json", tmp_path / "cr.frqlog"
    # 1. plain state feedback for 30 s: the friction limit cycle appears
    assert main(["run", "--compensator", "none", "--duration", "30", "--quiet",
                 "-o", str(plain)]) == 0
    rec = read_log(plain)
    late = rec.t > 10.0
    assert np.ptp(rec.x[late]) > 0.02  # tens of millimetres of stick-slip oscillation
    crossings = np.count_nonzero(np.diff(np.sign(rec.x[late] - rec.x[late].mean())))
    assert crossings >= 10  # several periods, not a drift

    # 2. identify on the tick log, with the defaults
    assert main(["identify", str(plain), "--json", str(ident)]) == 0
    model = json.loads(ident.read_text())["model"]
    for side in ("pos", "neg"):
        truth = getattr(TRUTH, f"Fc_{side}")
        # the issue asks 5 %; measured here -1.5 % and -0.9 %
        assert abs(model[f"Fc_{side}"] / truth - 1) < 0.05, (side, model[f"Fc_{side}"])

    # the validation ingests the tick log too: the identified model re-creates the cycle
    assert main(["validate", str(plain), "--model", str(ident), "--json",
                 str(tmp_path / "v.json")]) == 0
    fit = json.loads((tmp_path / "v.json").read_text())["models"]["karnopp_ls"]
    assert fit["fit_x_pct"] > 25  # measured 51 %; the seed's fit measure on a stick-slip cycle

    # 3. CR compensation with the identified model, on the same runner
    assert main(["run", "--compensator", "cr", "--model", str(ident), "--duration", "30",
                 "--quiet", "-o", str(comp)]) == 0
    capsys.readouterr()
    before, after = position_iae(plain), position_iae(comp)
    assert after < 0.8 * before  # measured: 269 -> 147 mm s
