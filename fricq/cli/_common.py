"""Options and helpers shared by the command modules."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from fricq.outputs import (
    OutputError,
    check_output,
    named_twice,
    prepare_dir,
    write_text,
)
from fricq.rig import Rig, load_rig

__all__ = ["check_output_option", "json_option", "map_option", "plots_option", "progress_bar",
           "report_option", "rig_option", "write_json", "write_text"]

rig_option = click.option(
    "--rig", "rig_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Rig TOML file (default: the seed's rig).",
)


def load_rig_option(path: Path | None) -> Rig:
    """Load the rig named by ``--rig`` (or the seed rig)."""
    return load_rig(path)


def write_json(data: Any, path: str | Path, *, inputs: tuple[str | Path, ...] = ()) -> None:
    """Write `data` as indented JSON to `path`, or to stdout when `path` is ``-``.

    Through :func:`fricq.outputs.write_text`: atomic, and never over an input of the
    command (the files it read, plus `inputs`).
    """
    try:
        text = json.dumps(data, indent=2, sort_keys=False, allow_nan=False)
    except ValueError:  # NaN or inf somewhere: null in strict JSON
        from fricq.rt.ticklog import jsonable

        text = json.dumps(jsonable(data), indent=2, sort_keys=False, allow_nan=False)
    if str(path) == "-":
        click.echo(text)
    else:
        write_text(path, text + "\n", inputs=inputs)


def check_output_option(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    """Check an output path when the command line is parsed, before any work is done
    (missing folder, a directory in the way, a name too long); inputs are checked again
    when the file is written."""
    if value is not None and str(value) != "-":
        twin = named_twice(value)
        if twin is not None:
            msg = f"{value}: refusing to write over an input of this command ({twin})"
            raise OutputError(msg)
        try:
            check_output(value)
        except OutputError as err:
            raise click.BadParameter(err.message, param=param) from None
    return value


def _output_dir(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    if value is not None and named_twice(value) is not None:
        msg = f"{value}: refusing to make a folder over an input of this command"
        raise OutputError(msg)
    if value is not None:
        try:
            prepare_dir(value)  # made now: a bad place is one line before any work
        except OutputError as err:
            raise click.BadParameter(err.message, param=param) from None
    return value


map_option = click.option(
    "--map", "map_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Mapping TOML file (signals, units, options; see docs/ingest.md).",
)


def json_option(what: str = "the result") -> Callable[[Any], Any]:
    """``--json PATH`` (``-``: stdout) into ``json_path``."""
    return click.option(
        "--json", "json_path", type=click.Path(dir_okay=False, allow_dash=True),
        default=None, callback=check_output_option, help=f"Write {what} as JSON ('-': stdout).")


def plots_option(what: str = "the figures") -> Callable[[Any], Any]:
    """``--plots DIR`` into ``plots_dir``."""
    return click.option(
        "--plots", "plots_dir", type=click.Path(file_okay=False, path_type=Path),
        default=None, callback=_output_dir, help=f"Write {what} into this folder.")


def report_option(what: str = "a Markdown report") -> Callable[[Any], Any]:
    """``--report PATH.md`` into ``report_path``."""
    return click.option(
        "--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
        default=None, callback=check_output_option, help=f"Write {what}.")


@contextmanager
def progress_bar(label: str, *, enabled: bool = True) -> Iterator[Callable[[float], None]]:
    """Yield a ``progress(fraction)`` callback drawing a click progress bar on stderr."""
    if not enabled:
        yield lambda _f: None
        return
    with click.progressbar(length=1000, label=label, file=sys.stderr,
                           show_eta=True) as bar:
        done = [0]

        def update(fraction: float) -> None:
            step = int(fraction * 1000) - done[0]
            if step > 0:
                bar.update(step)
                done[0] += step

        yield update
