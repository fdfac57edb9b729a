"""``fricq inspect`` and ``fricq convert``: look into a log, turn it into a plain table."""

from __future__ import annotations

from pathlib import Path

import click

from fricq.cli._common import Command, json_option, map_option, output_option, write_json
from fricq.errors import ExitCode
from fricq.outputs import escape_control

__all__ = ["register"]

# ``inspect --json`` was a switch (print JSON); it now takes PATH|- like every --json.
# The bare switch still works for one release: a lone ``--json`` (last, or before another
# option) becomes ``--json -`` with a deprecation warning.
_BARE_JSON = "--json"


class _InspectCommand(Command):
    def rewrite(self, args: list[str] | tuple[str, ...]) -> list[str]:  # type: ignore[override]
        out = list(super().rewrite(args))
        for k, arg in enumerate(out):
            if arg == "--":
                break
            if arg == _BARE_JSON and (k + 1 == len(out) or out[k + 1].startswith("-")
                                      and out[k + 1] != "-"):
                click.echo("warning: inspect --json without a path is deprecated; "
                           "use --json -", err=True)
                out.insert(k + 1, "-")
                break
        return out


@click.command("inspect", cls=_InspectCommand)
@click.argument("log", type=click.Path(path_type=Path))
@map_option
@json_option("the inventory")
def inspect_cmd(log: Path, map_path: Path | None, json_path: str | None) -> int:
    """List what LOG holds and print a mapping file to start from.

    With --map, also read LOG through the mapping and summarise the recording.
    """
    from fricq.io import inspect_log, read_log

    inv = inspect_log(log)
    if json_path is not None:
        write_json(inv.to_dict(), json_path, default=str)
    if json_path != "-":
        # names come from the file: no escape sequence of theirs reaches the terminal
        click.echo(escape_control(inv.to_text(), keep="\n"))
        click.echo("")
        click.echo(escape_control(inv.suggest_mapping(), keep="\n"), nl=False)
    if map_path is not None:
        rec = read_log(log, map_path)
        click.echo(escape_control(
            f"# with {map_path}: {rec.n_samples} samples, {rec.duration:.6g} s,"
            f" median dt {rec.sample_time:.6g} s, signals {', '.join(rec.signals())}"
        ), err=json_path == "-")
    return ExitCode.OK


@click.command("convert")
@click.argument("log", type=click.Path(path_type=Path))
@map_option
@output_option("Output table: OUT.csv or OUT.parquet.", required=True, dest="out")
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
