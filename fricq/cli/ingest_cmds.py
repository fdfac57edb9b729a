"""``fricq inspect`` and ``fricq convert``: look into a log, turn it into a plain table."""

from __future__ import annotations

import json
from pathlib import Path

import click

from fricq.cli._common import map_option
from fricq.errors import ExitCode
from fricq.outputs import escape_control

__all__ = ["register"]

@click.command("inspect")
@click.argument("log", type=click.Path(path_type=Path))
@map_option
@click.option("--json", "as_json", is_flag=True, help="Print the inventory as JSON.")
def inspect_cmd(log: Path, map_path: Path | None, as_json: bool) -> int:
    """List what LOG holds and print a mapping file to start from.

    With --map, also read LOG through the mapping and summarise the recording.
    """
    from fricq.io import inspect_log, read_log

    inv = inspect_log(log)
    if as_json:
        click.echo(json.dumps(inv.to_dict(), indent=2, default=str))
    else:
        # names come from the file: no escape sequence of theirs reaches the terminal
        click.echo(escape_control(inv.to_text(), keep="\n"))
        click.echo("")
        click.echo(escape_control(inv.suggest_mapping(), keep="\n"), nl=False)
    if map_path is not None:
        rec = read_log(log, map_path)
        click.echo(escape_control(
            f"# with {map_path}: {rec.n_samples} samples, {rec.duration:.6g} s,"
            f" median dt {rec.sample_time:.6g} s, signals {', '.join(rec.signals())}"
        ))
    return ExitCode.OK


@click.command("convert")
@click.argument("log", type=click.Path(path_type=Path))
@map_option
@click.option(
    "-o",
    "--output",
    "out",
    type=click.Path(path_type=Path),
    required=True,
    help="Output table: OUT.csv or OUT.parquet.",
)
@click.option(
    "--min-samples",
    type=int,
    default=2,
    show_default=True,
    help="Refuse recordings with fewer samples.",
)
def convert_cmd(log: Path, map_path: Path | None, out: Path, min_samples: int) -> int:
    """Write LOG as the canonical recording (t, i, x[, theta, xdot, thetadot]; SI units)."""
    from fricq.io import read_log, write_recording

    rec = read_log(log, map_path, min_samples=min_samples)
    fmt = write_recording(rec, out)
    notes = "; ".join(rec.meta.get("notes", []))
    click.echo(escape_control(
        f"{out}: {rec.n_samples} samples, {rec.duration:.6g} s ({fmt})"
        + (f"; {notes}" if notes else "")),
        err=True,
    )
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add the ingest commands to the ``fricq`` group."""
    group.add_command(inspect_cmd)
    group.add_command(convert_cmd)
