"""Commands that model the drive throughout refuse a log whose drive is switched off."""

from pathlib import Path

import pytest

from fricq.cli import main

BAM = Path(__file__).resolve().parents[2] / "fixtures" / "realdata" / "bam"
LOG, MAP, RIG = (str(BAM / f) for f in ("lift_and_drop/2026-01-15_10h28m17.json", "map.toml",
                                        "rig.toml"))


@pytest.mark.parametrize(("args", "why"), [
    (["diagnose", LOG, "--map", MAP, "--rig", RIG], "diagnose models a driven record"),
    (["compensate", "--rig", RIG, "--drive", LOG, "--map", MAP],
     "the compensators act through the drive"),
])
def test_a_log_with_its_torque_off_is_refused_in_one_line(capsys, args, why):
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("error: ")
    # 1138 of the log's 1510 samples have torque_enable false
    assert f"the drive is off on 75.4 % of the samples (1138 of 1510, enable); {why}" in err

