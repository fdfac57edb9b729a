"""``fricq compensate --driver``: the compensation command on the runner."""

import json

import pytest

from fricq.cli import main
from fricq.cli.compensate_cmds import compensate_cmd

WIRED = any("--driver" in param.opts for param in compensate_cmd.params)


@pytest.mark.skipif(not WIRED, reason="fricq compensate --driver is not wired to the runner "
                    "yet (fricq.cli.run_cmds.driver_options / run_on_driver)")
def test_compensate_on_a_driver_runs_the_runner_and_writes_the_contract(tmp_path, capsys):
    out = tmp_path / "s.json"
    code = main(["compensate", "--driver", "sim", "--compensator", "cr", "--duration", "1",
                 "--quiet", "-o", str(tmp_path / "c.frqlog"), "--json", str(out)])
    assert code == 0, capsys.readouterr().err
    stats = json.loads(out.read_text())
    assert stats["stop_reason"] == "completed" and stats["ticks"] == 2003
    assert (tmp_path / "c.frqlog").exists()
