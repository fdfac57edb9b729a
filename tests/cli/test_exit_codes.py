"""The exit-code rule over every command: 2 for a file that cannot be processed (log, rig,
map, model, results), 3 for a bad command-line value; always one ``error:`` line."""

import sys
from pathlib import Path

import click
import pytest

from fricq.cli import COMMANDS, cli, main

FIX = Path(__file__).parents[2] / "fixtures" / "limit_cycle"


def leaf_commands() -> list[str]:
    """``rig show``, ``rig design``, ``identify``, ...: every command a user can run."""
    ctx = click.Context(cli)
    out = []
    for name in COMMANDS:
        cmd = cli.get_command(ctx, name)
        if isinstance(cmd, click.Group):
            out.extend(f"{name} {sub}" for sub in cmd.list_commands(ctx))
        else:
            out.append(name)
    return out


@pytest.fixture
def files(tmp_path):
    (tmp_path / "broken.csv").write_text("this is not a log\n")
    (tmp_path / "bad.toml").write_text("[rig]\nM = -3\n")
    (tmp_path / "good.csv").write_bytes(b"t,i,x\n0,0,0\n0.01,0,0\n0.02,0,0\n")
    return tmp_path


# one or more invocations per command; {d} is the folder of the `files` fixture
BAD_FILE = {
    "identify": [["{d}/broken.csv"], ["{d}/good.csv", "--rig", "{d}/bad.toml"]],
    "diagnose": [["{d}/broken.csv"], ["{d}/good.csv", "--rig", "{d}/bad.toml"]],
    "validate": [["{d}/broken.csv", "--model", str(FIX / "rig.toml")],
                 ["{d}/good.csv", "--model", "{d}/bad.toml"]],
    "batch": [["{d}/broken.csv", "-o", "{d}/out", "--quiet", "--jobs", "1"],
              ["{d}/good.csv", "--rig", "{d}/bad.toml", "-o", "{d}/out"]],
    "trend": [["{d}/broken.csv"]],
    "simulate": [["--rig", "{d}/bad.toml", "--duration", "1", "-o", "{d}/sim.csv"]],
    "compensate": [["--rig", "{d}/bad.toml"], ["--model", "{d}/broken.csv"]],
    "run": [["--rig", "{d}/bad.toml", "--quiet"], ["--model", "{d}/broken.csv", "--quiet"]],
    "rig show": [["--rig", "{d}/bad.toml"], ["--rig", "{d}/missing.toml"]],
    "rig design": [["--lqr", "--rig", "{d}/bad.toml"]],
    "inspect": [["{d}/missing.csv"]],
    "convert": [["{d}/broken.csv", "-o", "{d}/out.csv"]],
    "fake-driver": [["--rig", "{d}/bad.toml"]],
}

BAD_VALUE = {
    "identify": [["{d}/good.csv", "--select", "bogus"], ["{d}/good.csv", "--nope"]],
    "diagnose": [["{d}/good.csv", "--boot", "500"]],
    "validate": [["{d}/good.csv", "--model", str(FIX / "rig.toml"), "--mode", "bogus"]],
    "batch": [["{d}/good.csv", "--method", "bogus", "-o", "{d}/out"],
              ["{d}/good.csv", "--jobs", "0", "-o", "{d}/out"],
              ["{d}/good.csv", "--fail-if", "Fc >", "-o", "{d}/out"],
              ["{d}/nothing*.csv", "-o", "{d}/out"]],
    "trend": [["{d}/broken.csv", "--by", "bogus"]],
    "simulate": [["--duration", "1", "--mode", "bogus", "-o", "{d}/sim.csv"]],
    "compensate": [["--option", "nosuch.k=1"], ["--tune", "nosuch"], ["--jobs", "0"],
                   ["--sweep", "lugre.k"], ["--option", "cr.direction=up"],
                   ["--index", "bogus"]],
    "run": [["--compensator", "bogus"], ["--option", "nonsense"], ["--rate", "-5"],
            ["--driver", "serial://x"]],
    "rig show": [["--bogus"]],
    "rig design": [["--poles", "nonsense"], ["--lqr", "--q", "1,2,x,4"], []],
    "inspect": [["{d}/good.csv", "--json", "{d}/good.csv"]],
    "convert": [["{d}/good.csv", "-o", "{d}/good.csv"]],
    "fake-driver": [["--drop-prob", "1.5"], ["--udp", "nowhere"]],
}


def test_every_command_has_a_bad_file_and_a_bad_value_case():
    assert set(BAD_FILE) == set(leaf_commands()) == set(BAD_VALUE)


def _cases(table):
    return [pytest.param(name, args, id=f"{name}-{k}")
            for name, runs in table.items() for k, args in enumerate(runs)]


def _run(capsys, name, args, folder):
    code = main([*name.split(), *(a.format(d=folder) for a in args)])
    out, err = capsys.readouterr()
    return code, err


@pytest.mark.parametrize(("name", "args"), _cases(BAD_FILE))
def test_a_file_that_cannot_be_processed_exits_2(capsys, files, name, args):
    code, err = _run(capsys, name, args, files)
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(("name", "args"), _cases(BAD_VALUE))
def test_a_bad_command_line_value_exits_3(capsys, files, name, args):
    code, err = _run(capsys, name, args, files)
    assert code == 3, err
    assert "Traceback" not in err
    assert err.splitlines()[-1].startswith("error: ")


def test_an_unknown_command_exits_3(capsys):
    assert main(["identfy"]) == 3
    assert "No such command" in capsys.readouterr().err


def test_a_rig_error_names_the_file_and_the_key_once(capsys, files):
    code, err = _run(capsys, "rig show", ["--rig", "{d}/bad.toml"], files)
    assert code == 2
    assert err == f"error: {files}/bad.toml: rig.M: must be >= 0, got -3\n"
    (files / "unknown.toml").write_text("[rig]\nMass = 3\n")
    code, err = _run(capsys, "rig show", ["--rig", "{d}/unknown.toml"], files)
    assert code == 2 and err.count("rig.Mass") == 1 and "unknown key" in err


def test_a_missing_optional_dependency_is_a_usage_error(capsys, files, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    code, err = _run(capsys, "batch", ["{d}/good.csv", "-o", "{d}/out", "--quiet",
                                       "--no-cache", "--scheduler", "tcp://127.0.0.1:9"],
                     files)
    assert code == 3
    assert err == ("error: --scheduler: needs Dask, which is not installed: "
                   "pip install 'fricq[dask]'\n")


def test_json_output_writes_numpy_values_as_their_values(tmp_path):
    # a numpy scalar in a result (a comparison's np.bool_) made `--json` an internal error
    import json

    import numpy as np

    from fricq.cli._common import write_json

    data = {"ok": np.bool_(True), "n": np.int64(3), "x": np.float32(0.5),
            "v": np.arange(3), "where": Path("a/b"), "bad": float("nan")}
    write_json(data, tmp_path / "out.json", default=str)
    assert json.loads((tmp_path / "out.json").read_text()) == {
        "ok": True, "n": 3, "x": 0.5, "v": [0, 1, 2], "where": "a/b", "bad": None}
    with pytest.raises(TypeError, match="object"):
        write_json({"o": object()}, tmp_path / "o.json")


def test_json_output_writes_nan_inside_numpy_values_as_null(tmp_path):
    import json

    import numpy as np

    from fricq.cli._common import write_json

    write_json({"a": np.array([1.0, np.nan]), "b": np.float32("inf")}, tmp_path / "n.json")
    assert json.loads((tmp_path / "n.json").read_text()) == {"a": [1.0, None], "b": None}
