"""The ``fricq`` command: a thin click layer over the library.

Each command module parses its options, calls library functions, renders through
:mod:`fricq.report` and returns an :class:`~fricq.errors.ExitCode`. :func:`main` turns every
:class:`~fricq.errors.FricqError` and click usage error into one ``error: ...`` line on
stderr and the documented exit code; ``--debug`` shows tracebacks instead.

Start-up is kept short: this module imports only click and :mod:`fricq.errors`. The
command modules (and through them numpy, scipy, numba, matplotlib) are imported only when
their command runs, or its ``--help`` is asked for (:class:`LazyGroup`); ``fricq --help``
lists the commands from :data:`COMMANDS` without importing any of them.
"""

from __future__ import annotations

import gc
import importlib
import signal
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, NamedTuple

import click

from fricq import __version__
from fricq.errors import ExitCode, FricqError
from fricq.outputs import escape_control, protect_inputs, request_stop, stop_requested

__all__ = ["COMMANDS", "SECTIONS", "LazyGroup", "cli", "main"]


class CommandEntry(NamedTuple):
    """Where a command lives and how ``fricq --help`` lists it (a NamedTuple, not a
    dataclass: importing :mod:`dataclasses` costs ``fricq --help`` a fifth of its time).

    Attributes
    ----------
    module : str
        Module defining ``register(group)``, which adds the command under its name.
    section : str
        One of :data:`SECTIONS`.
    summary : str
        The one-line summary of ``fricq --help`` (it fits: <= 60 characters).
    """

    module: str
    section: str
    summary: str


#: Sections of ``fricq --help``, in order.
SECTIONS = ("analysis", "simulation", "real time", "tools")

#: Every command: name -> where it lives, its section and summary.
COMMANDS: dict[str, CommandEntry] = {
    "identify": CommandEntry("fricq.cli.identify_cmds", "analysis",
                             "Friction per direction from closed-loop logs."),
    "diagnose": CommandEntry("fricq.cli.diagnose_cmds", "analysis",
                             "Name the physics a friction model leaves out."),
    "validate": CommandEntry("fricq.cli.validate_cmds", "analysis",
                             "Simulate friction models against a recording."),
    "batch": CommandEntry("fricq.cli.batch_cmds", "analysis",
                          "Identify many logs in parallel, with CI gates."),
    "trend": CommandEntry("fricq.cli.batch_cmds", "analysis",
                          "Friction drift across a batch, with a change test."),
    "simulate": CommandEntry("fricq.cli.simulate_cmds", "simulation",
                             "Write a simulated log and its truth."),
    "compensate": CommandEntry("fricq.cli.compensate_cmds", "simulation",
                               "Compare friction compensators in closed loop."),
    "run": CommandEntry("fricq.cli.run_cmds", "real time",
                        "State feedback (+ compensator) on a cart, safely."),
    "rig": CommandEntry("fricq.cli.rig_cmds", "tools",
                        "Show a rig file or design its feedback gains."),
    "inspect": CommandEntry("fricq.cli.ingest_cmds", "tools",
                            "What a log holds, and a mapping to start from."),
    "convert": CommandEntry("fricq.cli.ingest_cmds", "tools",
                            "Write a log as the canonical SI table."),
    "fake-driver": CommandEntry("fricq.cli.run_cmds", "tools",
                                "Serve a simulated cart over UDP (for tests)."),
}


class LazyGroup(click.Group):
    """A click group that imports a command's module only when the command is used."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Every command name (none imported)."""
        return sorted(set(COMMANDS) | set(self.commands))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """The command `cmd_name`, importing its module on first use."""
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        entry = COMMANDS.get(cmd_name)
        if entry is None:
            return None
        staging = click.Group()
        importlib.import_module(entry.module).register(staging)
        for name, command in staging.commands.items():
            if command.short_help is None and name in COMMANDS:
                command.short_help = COMMANDS[name].summary
            self.add_command(command, name)
        return self.commands.get(cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The commands by section, each with its one-line summary."""
        width = max(len(name) for name in COMMANDS)  # one column across the sections
        for section in SECTIONS:
            rows = [(name.ljust(width), entry.summary) for name, entry in COMMANDS.items()
                    if entry.section == section]
            if rows:
                with formatter.section(f"{section.capitalize()} commands"):
                    formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fricq")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Measure friction in electro-mechanical positioning systems from their logs.

    Exit codes: 0 ok, 1 a gate failed, 2 a file (log, rig, map, model) could not be
    processed, 3 a bad command-line value, 4 safety stop, 130 interrupted.
    """
    ctx.obj = {"debug": debug}
    ctx.with_resource(protect_inputs())  # no output of this command may replace an input


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, file: Any = None, line: str | None = None) -> None:
    """Warnings as one ``warning: ...`` line on stderr (no source path, no code line)."""
    text = " ".join(str(message).split())
    click.echo(f"warning: {escape_control(text)}", err=True)


def _sigterm(signum: int, frame: Any) -> None:
    # A KeyboardInterrupt raised inside a C or garbage-collector callback is swallowed there
    # (numba compiling a kernel on a first run) and the command then fails with another
    # exception or runs on: the stop mark keeps it the interrupt (exit 130) and keeps every
    # later output uncommitted (fricq.outputs.request_stop).
    request_stop()
    raise KeyboardInterrupt  # ends like Ctrl-C: outputs are not half written, exit 130


@contextmanager
def _process_setup() -> Iterator[None]:
    """One-line warnings and SIGTERM -> exit 130 while a command runs; restored after."""
    old_show = warnings.showwarning
    warnings.showwarning = _one_line_warning
    request_stop(False)
    old: dict[int, Any] = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGINT):
            old[sig] = signal.signal(sig, _sigterm)
    except ValueError:  # not the main thread: leave signals alone
        pass
    try:
        yield
    finally:
        warnings.showwarning = old_show
        for sig, handler in old.items():
            signal.signal(sig, handler)
        request_stop(False)


def _say(text: str) -> None:
    click.echo("error: " + escape_control(" ".join(text.split("\n"))), err=True)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI and return (and exit with) its exit code."""
    args = sys.argv[1:] if argv is None else argv
    with _process_setup(), protect_inputs(args):
        code = _run(args)
    if argv is None:
        # The process ends here: keep the interpreter's last cyclic collection off the
        # objects numba, pyarrow and the results left (0.4 s at exit after a 600 s
        # simulate); refcounting still closes files and atexit handlers still run.
        gc.freeze()
        sys.exit(int(code))
    return int(code)


def _run(args: list[str]) -> int:
    debug = "--debug" in args
    code: int
    try:
        rv = cli.main(args=args, prog_name="fricq", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("error: interrupted", err=True)
        code = ExitCode.INTERRUPTED
    except click.exceptions.Exit as exc:
        code = int(exc.exit_code)
    except click.exceptions.NoArgsIsHelpError as exc:  # a group without its command
        click.echo(exc.format_message(), err=True)
        code = ExitCode.USAGE
    except click.FileError as exc:  # click could not open a file it was given
        if debug:
            raise
        _say(exc.format_message())
        code = ExitCode.INPUT_FAILED
    except click.ClickException as exc:  # UsageError, BadParameter, ...: a bad value
        if debug:
            raise
        _say(exc.format_message())
        code = ExitCode.USAGE
    except FricqError as exc:
        if debug:
            raise
        _say(str(exc))
        code = exc.exit_code
    except KeyboardInterrupt:
        click.echo("error: interrupted", err=True)
        code = ExitCode.INTERRUPTED
    except Exception as exc:  # a bug, not bad input: still one line, and how to see more
        if stop_requested():  # the interrupt, surfacing as another error (see _sigterm)
            click.echo("error: interrupted", err=True)
            return ExitCode.INTERRUPTED
        if debug:
            raise
        _say(f"internal error: {type(exc).__name__}: {exc} "
             "(run with --debug for the traceback)")
        code = ExitCode.INPUT_FAILED
    else:
        code = int(rv) if isinstance(rv, int) else ExitCode.OK
        if stop_requested():  # it ran on after a swallowed interrupt: no output committed since
            click.echo("error: interrupted", err=True)
            code = ExitCode.INTERRUPTED
    return int(code)
