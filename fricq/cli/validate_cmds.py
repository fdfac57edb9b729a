"""``fricq validate``: simulate identified friction models against a recording."""

from __future__ import annotations

from pathlib import Path

import click

from fricq._files import existing_log
from fricq.cli._common import json_option, map_option, plots_option, rig_option, write_json
from fricq.errors import ExitCode

__all__ = ["register"]


@click.command("validate")
@click.argument("log", type=click.Path(path_type=Path))
@click.option("--model", "model_paths", multiple=True, required=True,
              type=click.Path(path_type=Path),
              help="identify JSON, friction JSON or rig TOML; repeat for several.")
@rig_option
@map_option
@click.option("--mode", type=click.Choice(["auto", "closed", "open"]), default="auto",
              show_default=True, help="Closed loop with the rig's K, or open loop driven by "
              "the recorded current; auto: closed when the rod is upright.")
@plots_option("validate_<log>.png (one column per model)")
@json_option()
def validate_cmd(log: Path, model_paths: tuple[Path, ...], rig_path: Path | None,
                 map_path: Path | None, mode: str, plots_dir: Path | None,
                 json_path: str | None) -> int:
    """Simulate each friction model in the recording's conditions and compare."""
    existing_log(log)  # a missing log fails before numpy, scipy, numba are imported
    from fricq.report.validate_report import format_validation, plot_validation
    from fricq.units import axis_units
    from fricq.validate import validate_log

    run = validate_log(log, model_paths, rig_path=rig_path, map_path=map_path,
                       mode=mode)  # type: ignore[arg-type]
    results = run.results
    if json_path != "-":
        click.echo(format_validation(results, axis_units(run.rig.mechanics.kind)))
    if plots_dir is not None:
        path = plot_validation(results, log, plots_dir)
        click.echo(f"wrote {path}", err=True)
    if json_path is not None:
        write_json(run.to_dict(), json_path)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``validate`` to `group`."""
    group.add_command(validate_cmd)
