"""``fricq run`` and ``fricq fake-driver`` on the command line: contract, errors, codes."""

import json

import pytest

from fricq.errors import ExitCode
from fricq.rt import CONTRACT_KEYS
from tests._cli import run_cli as cli


def test_run_writes_the_json_contract_and_prints_the_latency_statistics(capsys, tmp_path):
    path = tmp_path / "s.json"
    code, out, err = cli(capsys, "run", "--duration", "1", "--quiet", "--json", path)
    assert code == ExitCode.OK, err
    data = json.loads(path.read_text())
    assert list(data)[:len(CONTRACT_KEYS)] == list(CONTRACT_KEYS)
    assert data["ticks"] == 2003 and data["stop_reason"] == "completed"
    assert data["late_ticks"] == 0 and data["late_fraction"] == 0.0
    for line in ("lateness p50", "tick compute p50", "stop: completed"):
        assert line in out


def test_json_to_stdout_is_the_only_output(capsys):
    code, out, _ = cli(capsys, "run", "--duration", "0.2", "--quiet", "--json", "-",
                       "--compensator", "cr", "--option", "direction=delta")
    assert code == 0
    assert json.loads(out)["stop_reason"] == "completed"


def test_live_status_goes_to_stderr(capsys):
    code, _, err = cli(capsys, "run", "--clock", "wall", "--rate", "500", "--duration", "1.2",
                       "--max-misses", "1000", "--max-late-ratio", "1",
                       "--sensor-timeout-ms", "5000")
    assert code == 0, err
    assert "rate" in err and "theta" in err and "i " in err


@pytest.mark.parametrize(("args", "text"), [
    (["--option", "nonsense"], "expected COMPENSATOR.KEY=VALUE"),
    (["--compensator", "cr", "--option", "knocker.period=1"], "for the cr compensator"),
    (["--compensator", "cr", "--option", "cr.bogus=1"], "cr.bogus: unknown option"),
    (["--driver", "serial://x"], "unknown driver"),
    (["--driver", "udp://127.0.0.1:9", "--clock", "virtual"], "wall clock"),
    (["--driver", "udp://nowhere"], "expected HOST:PORT"),
    (["--rate", "-5"], "--rate"),
])
def test_bad_options_are_one_line_errors(capsys, args, text):
    code, _, err = cli(capsys, "run", "--duration", "0.1", "--quiet", *args)
    assert code == ExitCode.USAGE  # every one is a bad command-line value
    assert err.startswith("error: ") and text in err and err.count("\n") == 1


def test_a_refused_arming_exits_4_with_the_reason(capsys):
    code, _, err = cli(capsys, "run", "--theta0", "0.2", "--quiet")
    assert code == ExitCode.SAFETY_TRIP
    assert "error: safety stop: arm_refused" in err and "catch window" in err


def test_a_trip_exits_4_with_the_reason_in_the_stats_and_on_stderr(capsys, tmp_path):
    path = tmp_path / "s.json"
    code, _, err = cli(capsys, "run", "--duration", "10", "--x-soft", "0.004", "--quiet",
                       "--json", path)
    assert code == ExitCode.SAFETY_TRIP
    assert "error: safety stop: rail_limit" in err
    assert json.loads(path.read_text())["stop_reason"] == "rail_limit"


def test_list_drivers_names_each_and_why_one_is_unavailable(capsys):
    code, out, _ = cli(capsys, "run", "--list-drivers")
    assert code == 0
    lines = {line.split()[0]: line for line in out.splitlines()}
    assert set(lines) == {"sim", "udp", "quanser"}
    assert "available" in lines["sim"]
    if "unavailable" in lines["quanser"]:  # the Quanser SDK is not installed here
        assert "quanser.hardware does not import" in lines["quanser"]


def test_fake_driver_rejects_bad_fault_knobs(capsys):
    code, _, err = cli(capsys, "fake-driver", "--drop-prob", "1.5")
    assert code == ExitCode.USAGE and "error: --drop-prob: must be a probability" in err
