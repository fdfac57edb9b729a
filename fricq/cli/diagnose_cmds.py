"""``fricq diagnose``: find what physics the friction model leaves out of a log."""

from __future__ import annotations

from pathlib import Path

import click

from fricq._files import existing_log
from fricq.choices import NULL_KINDS
from fricq.cli._common import (
    json_option,
    map_option,
    plots_option,
    progress_bar,
    report_option,
    write_json,
    write_text,
)
from fricq.errors import ExitCode

__all__ = ["register"]


@click.command("diagnose")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--rig", "rig_paths", multiple=True, type=click.Path(path_type=Path),
              help="Rig TOML file (default: the seed's rig); or one per LOG, in order, for "
                   "logs of one rig under different controller settings (servo gains).")
@map_option
@click.option("--model", "model_path", type=click.Path(path_type=Path),
              default=None, help="Baseline friction model (identify JSON or rig TOML).")
@click.option("--boot", "n_boot", type=click.IntRange(0, 199), default=19, show_default=True,
              help="Parametric-bootstrap replicates (gate G4).")
@click.option("--null", "null", type=click.Choice(NULL_KINDS), default="auto",
              show_default=True,
              help="Gate G4's null: parametric replicates where they resemble the log "
                   "(auto), always replicates, or a block bootstrap of the log's residual.")
@json_option()
@plots_option()
@report_option()
def diagnose_cmd(logs: tuple[Path, ...], rig_paths: tuple[Path, ...], map_path: Path | None,
                 model_path: Path | None, n_boot: int, null: str, json_path: str | None,
                 plots_dir: Path | None, report_path: Path | None) -> int:
    """Locate where the identified model and the log disagree and name the missing physics.

    Several LOGS of one rig (short runs of the same joint, say) are diagnosed together:
    each keeps its own windows and segments, the selection sees the first three quarters
    of every log and the held-out check the last quarter, and gate G4's null is the block
    bootstrap. The logs must share one sample rate (within 5 %). Logs run under different
    controller settings take one ``--rig`` each (the rigs may differ in their controller
    only).
    """
    for log in logs:  # a missing log fails before numpy, scipy, numba are imported
        existing_log(log)
    from fricq.diagnose.files import diagnose_logs
    from fricq.diagnose.text import format_diagnosis, markdown_diagnosis

    with progress_bar("diagnosing", enabled=json_path != "-") as bar:
        result = diagnose_logs(logs, rig_paths, map_path=map_path, model_path=model_path,
                               n_boot=n_boot, null=null, progress=bar)
    data = result.to_dict()
    figures: list[str] = []
    if plots_dir is not None:
        from fricq.diagnose.plots import plot_diagnosis

        paths = plot_diagnosis(result, plots_dir)
        base = report_path.parent if report_path is not None else Path.cwd()
        figures = [str(p.resolve().relative_to(base.resolve())) if p.resolve().is_relative_to(
            base.resolve()) else str(p) for p in paths]
    if report_path is not None:
        write_text(report_path, markdown_diagnosis(data, figures))
    if json_path != "-":
        click.echo(format_diagnosis(data))
    if json_path is not None:
        write_json(data, json_path)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``diagnose`` to `group`."""
    group.add_command(diagnose_cmd)
