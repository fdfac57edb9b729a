"""``fricq compensate``: friction compensators in closed-loop simulation (seed chapter 4)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from fricq.choices import COMPENSATORS, INDICES
from fricq.cli._common import (
    Command,
    drive_option,
    jobs_option,
    json_option,
    map_option,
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
    from fricq.io.recording import Recording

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
@click.option("--duration", type=float, default=None,
              help="Simulated time per run [s] (default 30; a run driven by --drive lasts "
              "its log).")
@click.option("--window", type=float, default=None,
              help="Scored window at the end of each run [s] (default 10; with --drive the "
              "whole log).")
@drive_option
@map_option
@jobs_option("Worker processes for sweeps, robustness and tuning")
@json_option("the results")
@plots_option("the comparison's figures (and a sweep's)")
@driver_options
def compensate_cmd(rig_path: Path | None, model_path: str | None, sweeps: tuple[str, ...],
                   do_robust: bool, tune_name: str | None,
                   index: str, maxiter: int, option_items: tuple[str, ...],
                   duration: float | None, window: float | None, drive: Path | None,
                   map_path: Path | None, jobs: int, json_path: str | None,
                   plots_dir: Path | None, runner: DriverArgs) -> int:
    """Compare friction compensators in closed-loop simulation of the rig, or run one on the
    cart with --driver (see fricq run).

    Without --sweep, --robustness or --tune: every compensator and none (seed Table 4.4).
    A plain axis or rotary joint under pid follows the reference x_ref of a --drive log.
    """
    # scipy, numba: imported when the command runs, not for --help
    from fricq.compensate import load_model
    from fricq.compensate.evaluate import EvalConfig, robustness, tune
    from fricq.report.compensate_report import format_indices_table

    rig = load_rig(rig_path)
    cart = EvalConfig()  # a cart's run length and scored window unless given
    model = load_model(model_path) if model_path is not None else None
    options = parse_options(option_items, names=COMPENSATORS, kind="compensator")
    if runner.driver is not None:
        if drive is not None:
            msg = "the real-time runner drives a cart's state feedback, not a log"
            raise UsageError(msg, key="--drive")
        return run_on_driver(runner, rig=rig, model=model,
                             options=options.get(runner.compensator or "", {}),
                             duration=cart.duration if duration is None else duration,
                             json_path=json_path)
    rec = _drive_log(drive, map_path, duration)
    if rec is None:
        config = EvalConfig(duration=cart.duration if duration is None else duration,
                            window=cart.window if window is None else window).check()
    else:  # a driven run lasts its log, scored over all of it unless --window says less
        config = EvalConfig(duration=rec.duration, window=window).check()
    if plots_dir is not None and rec is not None:
        msg = f"the figures show a cart's rod and rail (rig kind {rig.kind})"
        raise UsageError(msg, key="--plots")
    grid = _grid(sweeps) if sweeps else None
    if tune_name is not None:
        check_choice("compensator", tune_name, COMPENSATORS, key="--tune")
    do_compare = not (grid or do_robust or tune_name)
    parts = []
    if do_compare:
        parts.append(_compare_part(rig, model, options, config, plots_dir, rec))
    if grid is not None:
        parts.append(_sweep_part(rig, model, grid, options, config, jobs, plots_dir, rec))
    if do_robust:
        rb = robustness(rig, model, options=options, config=config, jobs=jobs, drive=rec)
        title = "robustness (compensator model off, plant unchanged)"
        parts.append(({"robustness": rb.to_dict()},
                      format_indices_table(title, [(f"{r.name} {r.label}", r)
                                                   for r in rb.rows])))
    if tune_name is not None:
        tr = tune(rig, tune_name, model, index=index, options=options.get(tune_name),
                  maxiter=maxiter, config=config, jobs=jobs, drive=rec)
        best = ", ".join(f"{k}={v:.4g}" for k, v in tr.parameters.items())
        title = f"tune {tune_name} for {index} ({tr.n_evaluations} runs): {best}"
        parts.append(({"tune": tr.to_dict()},
                      format_indices_table(title, [("start", tr.start), ("tuned", tr.best)])))
    if json_path != "-":
        click.echo("\n\n".join(text for _, text in parts))
    if json_path is not None:
        data = {k: v for data, _ in parts for k, v in data.items()}
        write_json(data if drive is None else {**data, "drive": str(drive)}, json_path)
    return ExitCode.OK


def _drive_log(drive: Path | None, map_path: Path | None,
               duration: float | None) -> Recording | None:
    """The --drive log, read as ``fricq simulate --drive`` reads it (None without one)."""
    if drive is None:
        if map_path is not None:
            msg = "maps the --drive log: give --drive"
            raise UsageError(msg, key="--map")
        return None
    if duration is not None:
        msg = "a run driven by --drive lasts its log"
        raise UsageError(msg, key="--duration")
    from fricq.io import read_log

    return read_log(drive, map_path)


def _compare_part(rig: Any, model: Any, options: dict[str, dict[str, Any]],
                  config: EvalConfig, plots_dir: Path | None,
                  drive: Recording | None) -> tuple[dict[str, Any], str]:
    from fricq.compensate.evaluate import compare
    from fricq.report.compensate_report import format_indices_table

    cmp = compare(rig, model, options=options, config=config, drive=drive)
    window = config.duration if config.window is None else config.window
    title = (f"compensators on {rig.source} (t in [{config.duration - window:g}, "
             f"{config.duration:g}] s)")
    if drive is not None:
        title = (f"compensators on {rig.source} ({rig.kind}) following {drive.source} "
                 f"(t in [{config.duration - window:.4g}, {config.duration:.4g}] s of the "
                 "log)")
    text = format_indices_table(title, [(r.name, r) for r in cmp.results])
    if plots_dir is not None:
        from fricq.report.compensate_report import plot_comparison

        text += "\nfigures: " + ", ".join(str(p) for p in plot_comparison(cmp, plots_dir))
    return cmp.to_dict(), text


def _sweep_part(rig: Any, model: Any, grid: tuple[str, dict[str, list[Any]]],
                options: dict[str, dict[str, Any]], config: EvalConfig, jobs: int,
                plots_dir: Path | None, drive: Recording | None,
                ) -> tuple[dict[str, Any], str]:
    from fricq.compensate.evaluate import sweep
    from fricq.report.compensate_report import format_indices_table

    name, values = grid
    sw = sweep(rig, name, values, model, options=options.get(name), config=config,
               jobs=jobs, drive=drive)
    text = format_indices_table(f"sweep of {name}", [(r.label, r) for r in sw.rows])
    if plots_dir is not None:
        from fricq.report.compensate_report import plot_sweep_indices

        text += f"\nfigure: {plot_sweep_indices(sw, plots_dir)}"
    return {"sweep": sw.to_dict()}, text


def register(group: click.Group) -> None:
    """Add ``compensate`` to `group`."""
    group.add_command(compensate_cmd)
