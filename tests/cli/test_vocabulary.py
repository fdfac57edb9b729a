"""One vocabulary: the same option names on every command, one NAME.KEY=VALUE parser, and
old spellings that still work for one release with a one-line warning."""

import json
import math
from dataclasses import fields
from pathlib import Path

import click
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fricq.cli import COMMANDS, cli, main
from fricq.cli._common import Command, parse_options, parse_value
from fricq.errors import UsageError

FIX = Path(__file__).parents[2] / "fixtures" / "limit_cycle"

#: Old spellings that must not appear as options any more (they live on as aliases).
RETIRED = {"--workers", "--out", "--log", "--plot", "--i-max", "--compare"}


def all_commands() -> dict[str, click.Command]:
    ctx = click.Context(cli)
    out = {}
    for name in COMMANDS:
        cmd = cli.get_command(ctx, name)
        if isinstance(cmd, click.Group):
            out.update({f"{name} {s}": cmd.get_command(ctx, s) for s in cmd.list_commands(ctx)})
        else:
            out[name] = cmd
    return out


def visible_options(cmd: click.Command) -> dict[str, click.Option]:
    return {o: p for p in cmd.params if isinstance(p, click.Option) and not p.hidden
            for o in p.opts}


@pytest.mark.parametrize("name", sorted(all_commands()))
def test_shared_ideas_have_one_spelling(name):
    opts = visible_options(all_commands()[name])
    assert not RETIRED & set(opts), RETIRED & set(opts)
    if "--json" in opts:  # a path, '-' for stdout; never a switch
        assert not opts["--json"].is_flag
    if "--plots" in opts:
        assert isinstance(opts["--plots"].type, click.Path) and not opts["--plots"].type.file_okay
    if "--output" in opts:
        assert "-o" in opts["--output"].opts
    for flag in ("--jobs", "--current-limit"):
        if flag in opts:
            assert opts[flag].help


def test_parallel_commands_take_jobs_and_artefacts_take_output():
    cmds = all_commands()
    for name in ("batch", "compensate"):
        assert "--jobs" in visible_options(cmds[name])
    for name in ("simulate", "convert", "batch", "run", "compensate"):
        assert "--output" in visible_options(cmds[name])
    assert "--current-limit" in visible_options(cmds["run"])
    assert "--current-limit" in visible_options(cmds["fake-driver"])


def test_the_written_out_choices_are_the_library_registries():
    from fricq import choices
    from fricq.compensate import COMPENSATORS
    from fricq.compensate.evaluate import INDICES
    from fricq.diagnose.pipeline import NULL_KINDS
    from fricq.identify import DEFAULT_METHODS, METHODS, REFINE_MODES

    assert choices.IDENTIFY_METHODS == tuple(METHODS)
    assert choices.COMPENSATORS == tuple(COMPENSATORS)
    assert choices.INDICES == tuple(INDICES)
    assert set(choices.DEFAULT_METHODS) <= set(METHODS)
    assert (DEFAULT_METHODS, REFINE_MODES, NULL_KINDS) == (
        choices.DEFAULT_METHODS, choices.REFINE_MODES, choices.NULL_KINDS)
    for name in ("identify", "batch"):
        help_text = " ".join(str(p.help) for p in all_commands()[name].params)
        assert all(m in help_text for m in METHODS), name


def test_the_runner_option_defaults_are_the_safety_defaults():
    from fricq.rt.safety import WATCHDOG_MS, SafetyLimits

    limits = SafetyLimits()
    opts = {p.name: p.default for p in all_commands()["run"].params}
    assert opts["theta_max"] == limits.theta_max and opts["x_soft"] == limits.x_soft
    assert opts["max_misses"] == limits.max_consecutive_misses
    assert opts["max_late_ratio"] == limits.max_late_ratio
    assert opts["sensor_timeout_ms"] == pytest.approx(1e3 * limits.sensor_timeout_s)
    assert opts["wd_ms"] == WATCHDOG_MS
    fake = {p.name: p.default for p in all_commands()["fake-driver"].params}
    assert fake["wd_ms"] == WATCHDOG_MS
    assert {f.name for f in fields(SafetyLimits)} >= {"theta_max", "x_soft"}


# --- deprecated spellings -----------------------------------------------------------------

@pytest.mark.parametrize(("name", "old", "new"), [
    ("compensate", ["--workers", "3"], ["--jobs", "3"]),
    ("compensate", ["--workers=3"], ["--jobs=3"]),
    ("compensate", ["--compare"], []),
    ("compensate", ["--log", "a.frqlog"], ["--output", "a.frqlog"]),
    ("run", ["--log", "a.frqlog"], ["--output", "a.frqlog"]),
    ("batch", ["--out", "d"], ["--output", "d"]),
    ("fake-driver", ["--i-max", "2"], ["--current-limit", "2"]),
])
def test_old_spellings_are_rewritten_with_one_warning(capsys, name, old, new):
    cmd = all_commands()[name]
    assert isinstance(cmd, Command)
    assert cmd.rewrite([*old, *old, "--", *old]) == [*new, *new, "--", *old]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"warning: {old[0].split('=')[0]} is "
                                                  "deprecated; ")


def test_an_old_spelling_works_end_to_end(capsys, tmp_path):
    log = tmp_path / "r.frqlog"
    code = main(["run", "--duration", "0.2", "--quiet", "--log", str(log)])
    err = capsys.readouterr().err
    assert code == 0 and log.stat().st_size > 0
    assert "warning: --log is deprecated; use --output" in err
    code = main(["compensate", "--compare", "--workers", "1", "--option", "nosuch.k=1"])
    err = capsys.readouterr().err.splitlines()
    assert code == 3
    assert err[:2] == ["warning: --compare is deprecated; it does nothing (comparing is "
                       "the default mode)", "warning: --workers is deprecated; use --jobs"]


def test_inspect_json_takes_a_path_and_the_bare_switch_still_prints(capsys, tmp_path):
    log = tmp_path / "l.csv"
    log.write_text("t,i,x\n0,0,0\n0.01,0,0\n")
    out = tmp_path / "inv.json"
    assert main(["inspect", str(log), "--json", str(out)]) == 0
    assert json.loads(out.read_text()) and "mapping" in capsys.readouterr().out.lower()
    assert main(["inspect", str(log), "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(out.read_text())
    assert main(["inspect", str(log), "--json"]) == 0  # the old switch
    cap = capsys.readouterr()
    assert json.loads(cap.out) == json.loads(out.read_text())
    assert cap.err == "warning: inspect --json without a path is deprecated; use --json -\n"


# --- the one NAME.KEY=VALUE parser --------------------------------------------------------

@given(st.integers())
def test_whole_numbers_are_ints(n):
    assert parse_value(str(n)) == n and type(parse_value(str(n))) is int


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_finite_numbers_round_trip_as_floats(x):
    v = parse_value(repr(x))
    assert v == x and isinstance(v, int | float)


@given(st.text(alphabet=st.characters(categories=("L",)), min_size=1))
def test_words_stay_strings_and_only_true_false_are_booleans(word):
    v = parse_value(word)
    if word.lower() in ("true", "false"):
        assert v is (word.lower() == "true")
    elif word.lower() in ("inf", "nan", "infinity"):
        assert v == word
    else:
        try:
            float(word)
        except ValueError:
            assert v == word


def test_non_finite_numbers_stay_strings():
    assert parse_value("nan") == "nan" and parse_value("inf") == "inf"
    assert math.isfinite(parse_value("1e300"))


def test_parse_options_groups_by_name_and_checks_the_names():
    got = parse_options(["cr.direction=delta", "cr.wn=0.25", "lugre.k=1", "knocker.on=true"],
                        names=["cr", "lugre", "knocker"], kind="compensator")
    assert got == {"cr": {"direction": "delta", "wn": 0.25}, "lugre": {"k": 1},
                   "knocker": {"on": True}}
    assert parse_options(["cr.wn=0.1, 0.2"], names=["cr"], lists=True) == {"cr": {"wn": [0.1,
                                                                                         0.2]}}
    with pytest.raises(UsageError, match="unknown compensator 'nosuch'"):
        parse_options(["nosuch.k=1"], names=["cr"], kind="compensator")
    for bad in ("cr", "cr.k", "cr.k=", ".k=1", "cr.=1"):
        with pytest.raises(UsageError, match="--option: expected"):
            parse_options([bad], names=["cr"])


def test_a_bare_key_names_the_default_component_with_a_warning(capsys):
    assert parse_options(["wn=0.3"], names=["cr"], default_name="cr") == {"cr": {"wn": 0.3}}
    assert "use --option cr.wn=0.3" in capsys.readouterr().err
