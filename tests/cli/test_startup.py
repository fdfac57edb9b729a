"""Start-up cost and the top-level help: ``fricq --help`` imports no command, ``rig show``
none of the heavy libraries (timings: ``python -X importtime -m fricq --help``)."""

import json
import subprocess
import sys
from pathlib import Path

import click
import pytest

from fricq.cli import COMMANDS, SECTIONS, cli

ROOT = Path(__file__).parents[2]
HEAVY = ("matplotlib", "numba", "scipy", "pandas")


def _modules_after(code: str) -> set[str]:
    """Top-level packages imported by `code` in a fresh interpreter using this tree."""
    probe = code + "\nimport json, sys\nprint(json.dumps(sorted({m.split('.')[0] " \
                   "for m in sys.modules})))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         cwd=ROOT, check=True, env=_env())
    return set(json.loads(out.stdout.splitlines()[-1]))


def _env() -> dict[str, str]:
    import os

    return {**os.environ, "PYTHONPATH": str(ROOT)}


def test_importing_the_cli_pulls_in_no_heavy_library():
    loaded = _modules_after("import fricq.cli")
    assert not loaded & {*HEAVY, "numpy"}, loaded & {*HEAVY, "numpy"}


def test_help_and_rig_show_import_neither_matplotlib_nor_numba():
    for args in (["--help"], ["rig", "show"]):
        loaded = _modules_after("import contextlib, io\nfrom fricq.cli import main\n"
                                "with contextlib.redirect_stdout(io.StringIO()):\n"
                                f"    main({args!r})")
        assert not loaded & set(HEAVY), (args, loaded & set(HEAVY))


def test_rig_show_imports_no_numpy():
    # its poles come from fricq.physics.poles; numpy alone is most of the 0.3 s budget
    loaded = _modules_after("import contextlib, io\nfrom fricq.cli import main\n"
                            "with contextlib.redirect_stdout(io.StringIO()):\n"
                            "    main(['rig', 'show'])")
    assert "numpy" not in loaded


def test_every_commands_help_imports_no_heavy_library():
    # a command's --help imports its module, which leaves the library (scipy, numba,
    # pandas, and numpy but for simulate, whose options are the simulator's own types)
    # to the command's run (the names the others list: fricq/choices.py)
    for name in COMMANDS:
        loaded = _modules_after("import contextlib, io\nfrom fricq.cli import main\n"
                                "with contextlib.redirect_stdout(io.StringIO()):\n"
                                f"    main([{name!r}, '--help'])")
        heavy = set(HEAVY) if name == "simulate" else {*HEAVY, "numpy"}
        assert not loaded & heavy, (name, loaded & heavy)


@pytest.mark.parametrize("name", ["identify", "diagnose", "validate"])
@pytest.mark.parametrize("problem", ["missing", "empty"])
def test_a_bad_log_fails_in_one_line_before_the_library_loads(tmp_path, name, problem):
    log = tmp_path / "run.csv"
    if problem == "empty":
        log.write_bytes(b"")
    args = [name, str(log)] + (["--model", str(log)] if name == "validate" else [])
    probe = ("import contextlib, io, sys\nfrom fricq.cli import main\n"
             "err = io.StringIO()\n"
             "with contextlib.redirect_stderr(err):\n"
             f"    code = main({args!r})\n"
             "print(json.dumps([code, err.getvalue()]))")
    out = subprocess.run([sys.executable, "-c", "import json\n" + probe + "\n"
                          "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))"],
                         capture_output=True, text=True, cwd=ROOT, env=_env(), check=False)
    (code, err), loaded = (json.loads(line) for line in out.stdout.splitlines()[-2:])
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert ("file not found" if problem == "missing" else "file is empty") in err
    assert "numpy" not in loaded


def test_python_dash_m_fricq_runs_the_command():
    out = subprocess.run([sys.executable, "-m", "fricq", "--version"], capture_output=True,
                         text=True, cwd=ROOT, env=_env())
    assert out.returncode == 0 and "fricq" in out.stdout


def test_top_level_help_groups_every_command_with_a_summary_that_fits(capsys):
    from fricq.cli import main

    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    heads = [f"{s.capitalize()} commands:" for s in SECTIONS]
    positions = [text.index(h) for h in heads]
    assert positions == sorted(positions)
    for name, entry in COMMANDS.items():
        assert entry.section in SECTIONS
        line = next(ln for ln in text.splitlines() if ln.split()[:1] == [name])
        assert line.rstrip().endswith(entry.summary)  # never cut: no "..."
        assert len(line) <= 80 and entry.summary.endswith(".") and "..." not in line
    tools = text[text.index("Tools commands:"):]
    assert "fake-driver" in tools


def test_every_registered_command_loads_under_its_name_with_that_summary():
    ctx = click.Context(cli)
    for name, entry in COMMANDS.items():
        cmd = cli.get_command(ctx, name)
        assert cmd is not None and cmd.name == name
        assert cmd.get_short_help_str(limit=80) == entry.summary or isinstance(
            cmd, click.Group)
        if isinstance(cmd, click.Group):  # rig show / rig design
            for sub in cmd.list_commands(ctx):
                short = cmd.get_command(ctx, sub).get_short_help_str(limit=60)
                assert short.endswith(".") and "..." not in short
