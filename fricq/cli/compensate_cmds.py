"""``fricq compensate``: friction compensators in closed-loop simulation (seed chapter 4)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from fricq.choices import COMPENSATORS, INDICES
from fricq.cli._common import (
    Command,
    jobs_option,
    json_option,
    parse_options,
    plots_option,
    rig_option,
    write_json,
)
from fricq.cli.run_cmds import RENAMED, DriverArgs, driver_options, run_on_driver
from fricq.errors import ExitCode, UsageError, check_choice
from fricq.rig import load_rig

if TYPE_CHECKING:
    from fricq.compensate.evaluate import EvalConfig

__all__ = ["register"]


def _grid(items: Sequence[str]) -> tuple[str, dict[str, list[Any]]]:
    """``--sweep NAME.OPTION=V1,V2,...`` items: one compensator and its grid."""
    parsed = parse_options(items, names=COMPENSATORS, kind="compensator", flag="--sweep",
                           lists=True)
    if len(parsed) > 1:
        msg = f"one compensator per sweep, got {', '.join(sorted(parsed))}"
        raise UsageError(msg, key="--sweep")
    return next(iter(parsed.items()))


@click.command("compensate", cls=Command,
               renamed={"--workers": "--jobs", "--compare": None, **RENAMED},
               renamed_notes={"--compare": "comparing is the default mode"})
@rig_option
@click.option("--model", "model_path", default=None,
              help="The compensators' model: fricq identify --json output, a rig TOML, or "
              "'seed' (the seed's chapter 4 parameters); default: the rig's own friction "
              "(perfect knowledge).")
@click.option("--sweep", "sweeps", multiple=True, metavar="NAME.KEY=V1,V2,...",
              help="Parameter study (seed Tables 4.1-4.3); repeat for a grid.")
@click.option("--robustness", "do_robust", is_flag=True,
              help="Models off by +-20 % on Fc and Fs.")
@click.option("--tune", "tune_name", default=None, metavar="NAME",
              help="Optimise one compensator's parameters in simulation.")
@click.option("--index", default="position_iae", show_default=True,
              type=click.Choice(list(INDICES)), help="Index minimised by --tune.")
@click.option("--maxiter", type=int, default=10, show_default=True,
              help="--tune: generations of the differential evolution.")
@click.option("--option", "option_items", multiple=True, metavar="NAME.KEY=VALUE",
              help="A compensator option, e.g. lugre.k=0.1 or cr.direction=delta.")
@click.option("--duration", type=float, default=30.0, show_default=True,
              help="Simulated time per run [s].")
@click.option("--window", type=float, default=10.0, show_default=True,
              help="Scored window at the end of each run [s].")
@jobs_option("Worker processes for sweeps, robustness and tuning")
@json_option("the results")
@plots_option("the comparison's figures (and a sweep's)")
@driver_options
def compensate_cmd(rig_path: Path | None, model_path: str | None, sweeps: tuple[str, ...],
                   do_robust: bool, tune_name: str | None,
                   index: str, maxiter: int, option_items: tuple[str, ...], duration: float,
                   window: float, jobs: int, json_path: str | None,
                   plots_dir: Path | None, runner: DriverArgs) -> int:
    """Compare friction compensators in closed-loop simulation of the rig, or run one on the
    cart with --driver (see fricq run).

    Without --sweep, --robustness or --tune: every compensator and none (seed Table 4.4).
    """
    # scipy, numba: imported when the command runs, not for --help
    from fricq.compensate import load_model
    from fricq.compensate.evaluate import EvalConfig, robustness, tune
    from fricq.report.compensate_report import format_indices_table

    rig = load_rig(rig_path)
    model = load_model(model_path) if model_path is not None else None
    options = parse_options(option_items, names=COMPENSATORS, kind="compensator")
    if runner.driver is not None:
        return run_on_driver(runner, rig=rig, model=model,
                             options=options.get(runner.compensator or "", {}),
                             duration=duration, json_path=json_path)
    config = EvalConfig(duration=duration, window=window).check()
    grid = _grid(sweeps) if sweeps else None
    if tune_name is not None:
        check_choice("compensator", tune_name, COMPENSATORS, key="--tune")
    do_compare = not (grid or do_robust or tune_name)
    parts = []
    if do_compare:
        parts.append(_compare_part(rig, model, options, config, plots_dir))
    if grid is not None:
        parts.append(_sweep_part(rig, model, grid, options, config, jobs, plots_dir))
    if do_robust:
        rb = robustness(rig, model, options=options, config=config, jobs=jobs)
        title = "robustness (compensator model off, plant unchanged)"
        parts.append(({"robustness": rb.to_dict()},
                      format_indices_table(title, [(f"{r.name} {r.label}", r)
                                                   for r in rb.rows])))
    if tune_name is not None:
        tr = tune(rig, tune_name, model, index=index, options=options.get(tune_name),
                  maxiter=maxiter, config=config, jobs=jobs)
        best = ", ".join(f"{k}={v:.4g}" for k, v in tr.parameters.items())
        title = f"tune {tune_name} for {index} ({tr.n_evaluations} runs): {best}"
        parts.append(({"tune": tr.to_dict()},
                      format_indices_table(title, [("start", tr.start), ("tuned", tr.best)])))
    if json_path != "-":
        click.echo("\n\n".join(text for _, text in parts))
    if json_path is not None:
        write_json({k: v for data, _ in parts for k, v in data.items()}, json_path)
    return ExitCode.OK


def _compare_part(rig: Any, model: Any, options: dict[str, dict[str, Any]],
                  config: EvalConfig, plots_dir: Path | None) -> tuple[dict[str, Any], str]:
    from fricq.compensate.evaluate import compare
    from fricq.report.compensate_report import format_indices_table

    cmp = compare(rig, model, options=options, config=config)
    title = (f"compensators on {rig.source} (t in [{config.duration - config.window:g}, "
             f"{config.duration:g}] s)")
    text = format_indices_table(title, [(r.name, r) for r in cmp.results])
    if plots_dir is not None:
        from fricq.report.compensate_report import plot_comparison

        text += "\nfigures: " + ", ".join(str(p) for p in plot_comparison(cmp, plots_dir))
    return cmp.to_dict(), text


def _sweep_part(rig: Any, model: Any, grid: tuple[str, dict[str, list[Any]]],
                options: dict[str, dict[str, Any]], config: EvalConfig, jobs: int,
                plots_dir: Path | None) -> tuple[dict[str, Any], str]:
    from fricq.compensate.evaluate import sweep
    from fricq.report.compensate_report import format_indices_table

    name, values = grid
    sw = sweep(rig, name, values, model, options=options.get(name), config=config,
               jobs=jobs)
    text = format_indices_table(f"sweep of {name}", [(r.label, r) for r in sw.rows])
    if plots_dir is not None:
        from fricq.report.compensate_report import plot_sweep_indices

        text += f"\nfigure: {plot_sweep_indices(sw, plots_dir)}"
    return {"sweep": sw.to_dict()}, text


def register(group: click.Group) -> None:
    """Add ``compensate`` to `group`."""
    group.add_command(compensate_cmd)
