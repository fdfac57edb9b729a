"""No command ever writes over one of its inputs, whatever the output option (issue 18).

Every output option of every command is listed in :data:`OUTPUTS`; a test fails when a
command grows an output option this table does not cover. Each case points the option at
an input (the log, a hard link to it, a symbolic link to it, the rig, the model, the
batch results) and checks the input's bytes after the run, the exit code and the one
error line. The writer itself (:mod:`fricq.outputs`) is tested for atomicity and its
one-line errors.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import os
import shutil
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import click
import pytest

from fricq.cli import cli, main
from fricq.outputs import (
    OutputError,
    atomic_path,
    escape_control,
    note_input,
    protect_inputs,
    write_text,
)

ROOT = Path(__file__).resolve().parents[2]
LC = ROOT / "fixtures" / "limit_cycle"

#: command -> its output options (the click parameter names). Keep complete.
OUTPUTS: dict[str, set[str]] = {
    "simulate": {"output"},
    "convert": {"out"},
    "identify": {"json_path", "plots_dir", "report_path"},
    "batch": {"output", "json_path", "junit_path", "report_path", "html_path"},
    "trend": {"plots_dir", "plot_path", "json_path"},
    "validate": {"plots_dir", "json_path"},
    "compensate": {"json_path", "plots_dir", "log_path"},
    "diagnose": {"json_path", "plots_dir", "report_path"},
    "run": {"json_path", "log_path"},
    "inspect": {"json_path"},
}
_OUTPUT_NAMES = {"output", "out", "json_path", "plots_dir", "report_path", "out_dir",
                 "junit_path", "html_path", "plot_path", "log_path"}


def _commands() -> dict[str, click.Command]:
    out: dict[str, click.Command] = {}
    ctx = click.Context(cli)
    for name in cli.list_commands(ctx):  # the group loads its commands lazily
        c = cli.get_command(ctx, name)
        if isinstance(c, click.Group):
            out.update({f"{name} {k}": v for k, v in c.commands.items()})
        else:
            out[name] = c
    return out


def test_the_table_covers_every_output_option_of_every_command():
    found = {}
    for name, c in _commands().items():
        opts = {p.name for p in c.params if p.name in _OUTPUT_NAMES}
        opts |= {p.name for p in c.params if isinstance(p.type, click.Path)
                 and p.name and any(w in p.name for w in ("out", "plot", "json", "report",
                                                          "html", "junit", "log_path"))}
        if opts:
            found[name] = opts
    assert found == OUTPUTS


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def cli_run(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = main([str(a) for a in argv])
    return code, err.getvalue()


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("inputs")
    with gzip.open(LC / "seed_rig_40s.csv.gz", "rb") as fh:
        head = b"".join(fh.readline() for _ in range(12001))  # 6 s of the limit cycle
    log = d / "log.csv"
    log.write_bytes(head)
    shutil.copy(LC / "rig.toml", d / "rig.toml")
    os.link(log, d / "hard.csv")
    (d / "sym.csv").symlink_to(log)
    model = d / "model.json"
    code, err = cli_run("identify", log, "--rig", d / "rig.toml", "--method", "karnopp_ls",
                        "--json", model)
    assert code == 0, err
    return {"log": log, "rig": d / "rig.toml", "hard": d / "hard.csv", "sym": d / "sym.csv",
            "model": model, "dir": d}


def _case(command: str, option: str, target: Path, i: dict[str, Path], tmp: Path
          ) -> list[str]:
    """A command line running `command` with output `option` pointed at `target`."""
    log, rig, model = i["log"], i["rig"], i["model"]
    flag = {"output": "-o", "out": "-o", "json_path": "--json", "plots_dir": "--plots",
            "report_path": "--report", "junit_path": "--junit",
            "html_path": "--html", "plot_path": "--plot", "log_path": "-o"}[option]
    base = {
        "simulate": ["simulate", "--rig", rig, "--duration", "0.5"],
        "convert": ["convert", log],
        "identify": ["identify", log, "--rig", rig, "--method", "karnopp_ls"],
        "batch": ["batch", str(log), "--rig", rig, "--method", "karnopp_ls", "--jobs", "1",
                  "--no-cache", "--quiet"],
        "trend": ["trend", i["results"]] if "results" in i else [],
        "validate": ["validate", log, "--rig", rig, "--model", model],
        "compensate": ["compensate", "--rig", rig, "--model", model, "--duration", "0.3",
                       "--window", "0.1", "--compensator", "coulomb", "--driver", "sim"]
        if option == "log_path" else
        ["compensate", "--rig", rig, "--model", model, "--duration", "0.3", "--window",
         "0.1", "--jobs", "1"],
        "diagnose": ["diagnose", log, "--rig", rig, "--model", model],
        "run": ["run", "--rig", rig, "--duration", "0.3"],
        "inspect": ["inspect", log],
    }[command]
    if command == "batch" and option != "output":
        base += ["-o", tmp / "batch"]
    return [*base, flag, target]


CASES = [(c, o) for c, opts in OUTPUTS.items() for o in sorted(opts)]


@pytest.mark.parametrize(("command", "option"), CASES)
def test_no_output_option_writes_over_an_input(command, option, inputs, tmp_path):
    i = dict(inputs)
    if command == "trend":
        res = tmp_path / "b"
        code, err = cli_run("batch", str(i["log"]), "--rig", i["rig"], "--method",
                            "karnopp_ls", "--jobs", "1", "--no-cache", "--quiet", "-o", res)
        assert code in (0, 1), err
        i["results"] = res / "results.json"
    before = {k: sha(v) for k, v in i.items() if isinstance(v, Path) and v.is_file()}
    if option == "plots_dir" or (command == "batch" and option == "output"):
        targets = [i["log"]]  # a file where the folder should be (an input)
    elif command in ("simulate", "run", "compensate"):
        targets = [i["rig"]] + ([i["model"]] if command == "compensate" else [])
    elif command == "trend":
        targets = [i["results"]]
    elif command == "inspect":  # reads the log alone: the rig is no input of it
        targets = [i["log"], i["hard"], i["sym"]]
    else:
        targets = [i["log"], i["hard"], i["sym"], i["rig"]]
    for target in targets:
        code, err = cli_run(*_case(command, option, target, i, tmp_path))
        after = {k: sha(v) for k, v in i.items() if isinstance(v, Path) and v.is_file()}
        assert after == before, f"{command} {option} -> {target.name} modified an input"
        assert code in (2, 3), err
        lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
        assert len(lines) == 1 and "internal error" not in lines[0], err
        assert target.name in lines[0] or str(target) in lines[0], err


def test_atomic_write_leaves_the_old_file_when_the_write_fails(tmp_path):
    p = tmp_path / "out.json"
    p.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(p) as tmp:
        tmp.write_text("half")
        msg = "interrupted"
        raise RuntimeError(msg)
    assert p.read_text() == "old"
    assert [f.name for f in tmp_path.iterdir()] == ["out.json"]  # no temporary left
    write_text(p, "new")
    assert p.read_text() == "new"


@pytest.mark.parametrize(("name", "expect"), [
    ("missing/x.json", "folder"), ("adir", "directory is in the way"),
    ("a" * 300 + ".json", "too long"),
])
def test_bad_output_places_are_one_line_errors(tmp_path, name, expect):
    (tmp_path / "adir").mkdir()
    with pytest.raises(OutputError, match=expect) as err:
        write_text(tmp_path / name, "x")
    assert "\n" not in str(err.value) and len(str(err.value)) < 400


def test_a_full_disk_is_a_one_line_error():
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    with pytest.raises(OutputError, match="no space left") as err:
        write_text("/dev/full", "x" * 100_000)
    assert err.value.exit_code == 2


def test_reads_inside_protection_become_inputs_and_any_write_onto_them_is_refused(tmp_path):
    a = tmp_path / "a.txt"
    a.write_text("input")
    cache = tmp_path / "cache.bin"
    cache.write_text("library cache")
    with protect_inputs([str(a), "--other"]):
        a.read_text()  # named on the command line and read: noted by the audit hook
        cache.read_text()
        cache.write_text("rewritten")  # not named on the command line: a library's own
        with pytest.raises(OutputError, match="refusing"):
            a.write_text("x")  # even a plain open() for writing
        with pytest.raises(OutputError, match="refusing"):
            write_text(tmp_path / "a.txt", "x")
    assert a.read_text() == "input"
    a.write_text("free again")  # outside protection nothing is refused
    note_input(a)  # outside protection: no effect
    write_text(a, "ok")


def test_control_characters_are_escaped():
    assert escape_control("a\x1b[2Jb\x07\n", keep="\n") == "a\\x1b[2Jb\\x07\n"
    assert escape_control("\x9b\x7f\r") == "\\x9b\\x7f\\r"
