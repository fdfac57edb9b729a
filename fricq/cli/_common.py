"""Options and helpers shared by the command modules."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from fricq.rig import Rig, load_rig

__all__ = ["json_option", "map_option", "plots_option", "progress_bar", "report_option",
           "rig_option", "write_json"]

rig_option = click.option(
    "--rig", "rig_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Rig TOML file (default: the seed's rig).",
)


def load_rig_option(path: Path | None) -> Rig:
    """Load the rig named by ``--rig`` (or the seed rig)."""
    return load_rig(path)


def write_json(data: Any, path: str | Path) -> None:
    """Write `data` as indented JSON to `path`, or to stdout when `path` is ``-``."""
    text = json.dumps(data, indent=2, sort_keys=False, allow_nan=False)
    if str(path) == "-":
        click.echo(text)
    else:
        Path(path).write_text(text + "\n", encoding="utf-8")


map_option = click.option(
    "--map", "map_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="Mapping TOML file (signals, units, options; see docs/ingest.md).",
)


def json_option(what: str = "the result") -> Callable[[Any], Any]:
    """``--json PATH`` (``-``: stdout) into ``json_path``."""
    return click.option(
        "--json", "json_path", type=click.Path(dir_okay=False, allow_dash=True),
        default=None, help=f"Write {what} as JSON ('-': stdout).")


def plots_option(what: str = "the figures") -> Callable[[Any], Any]:
    """``--plots DIR`` into ``plots_dir``."""
    return click.option(
        "--plots", "plots_dir", type=click.Path(file_okay=False, path_type=Path),
        default=None, help=f"Write {what} into this folder.")


def report_option(what: str = "a Markdown report") -> Callable[[Any], Any]:
    """``--report PATH.md`` into ``report_path``."""
    return click.option(
        "--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
        default=None, help=f"Write {what}.")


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
