"""The ``fricq`` command: a thin click layer over the library.

Each command module parses its options, calls library functions, renders through
:mod:`fricq.report` and returns an :class:`~fricq.errors.ExitCode`. :func:`main` turns every
:class:`~fricq.errors.FricqError` and click usage error into one ``error: ...`` line on
stderr and the documented exit code; ``--debug`` shows tracebacks instead.
"""

from __future__ import annotations

import importlib
import signal
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import click

from fricq import __version__
from fricq.errors import ExitCode, FricqError
from fricq.outputs import escape_control, protect_inputs

__all__ = ["cli", "main"]

#: Command modules; each defines ``register(group)``.
_COMMAND_MODULES = (
    "fricq.cli.rig_cmds",
    "fricq.cli.simulate_cmds",
    "fricq.cli.ingest_cmds",
    "fricq.cli.identify_cmds",
    "fricq.cli.batch_cmds",
    "fricq.cli.validate_cmds",
    "fricq.cli.compensate_cmds",
    "fricq.cli.diagnose_cmds",
    "fricq.cli.run_cmds",
)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="fricq")
@click.option("--debug", is_flag=True, help="Show tracebacks instead of one-line errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Measure friction in electro-mechanical positioning systems from their logs."""
    ctx.obj = {"debug": debug}
    ctx.with_resource(protect_inputs())  # no output of this command may replace an input


for _name in _COMMAND_MODULES:
    importlib.import_module(_name).register(cli)


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, file: Any = None, line: str | None = None) -> None:
    """Warnings as one ``warning: ...`` line on stderr (no source path, no code line)."""
    text = " ".join(str(message).split())
    click.echo(f"warning: {escape_control(text)}", err=True)


def _sigterm(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt  # ends like Ctrl-C: outputs are not half written, exit 130


@contextmanager
def _process_setup() -> Iterator[None]:
    """One-line warnings and SIGTERM -> exit 130 while a command runs; restored after."""
    old_show = warnings.showwarning
    warnings.showwarning = _one_line_warning
    old_term = None
    try:
        old_term = signal.signal(signal.SIGTERM, _sigterm)
    except ValueError:  # not the main thread: leave signals alone
        pass
    try:
        yield
    finally:
        warnings.showwarning = old_show
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)


def _say(text: str) -> None:
    click.echo("error: " + escape_control(" ".join(text.split("\n"))), err=True)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI and return (and exit with) its exit code."""
    args = sys.argv[1:] if argv is None else argv
    with _process_setup(), protect_inputs(args):
        code = _run(args)
    if argv is None:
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
    except click.UsageError as exc:
        if debug:
            raise
        _say(exc.format_message())
        code = ExitCode.USAGE
    except click.ClickException as exc:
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
        if debug:
            raise
        _say(f"internal error: {type(exc).__name__}: {exc} "
             "(run with --debug for the traceback)")
        code = ExitCode.INPUT_FAILED
    else:
        code = int(rv) if isinstance(rv, int) else ExitCode.OK
    return int(code)
