"""``fricq compensate``: friction compensators in closed-loop simulation (seed chapter 4)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import click

from fricq.cli._common import json_option, plots_option, rig_option, write_json
from fricq.cli.run_cmds import DriverArgs, driver_options, run_on_driver
from fricq.compensate import COMPENSATORS, load_model
from fricq.compensate.evaluate import (
    INDICES,
    EvalConfig,
    compare,
    robustness,
    sweep,
    tune,
)
from fricq.errors import ExitCode, RigError
from fricq.report.compensate_report import (
    format_indices_table,
    plot_comparison,
    plot_sweep_indices,
)
from fricq.rig import load_rig

__all__ = ["register"]


def _value(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _dotted(text: str, flag: str) -> tuple[str, str, str]:
    name, sep, rest = text.partition(".")
    key, eq, value = rest.partition("=")
    if not (sep and eq and name and key and value):
        msg = f"expected COMPENSATOR.OPTION=VALUE, got {text!r}"
        raise RigError(msg, key=flag)
    if name not in COMPENSATORS:
        msg = f"unknown compensator {name!r} (known: {', '.join(COMPENSATORS)})"
        raise RigError(msg, key=flag)
    return name, key, value


def _options(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        name, key, value = _dotted(item, "--option")
        out.setdefault(name, {})[key] = _value(value)
    return out


def _grid(items: Sequence[str]) -> tuple[str, dict[str, list[Any]]]:
    names, grid = set(), {}
    for item in items:
        name, key, values = _dotted(item, "--sweep")
        parts = [v.strip() for v in values.split(",")]
        if not all(parts):
            msg = f"empty value in {item!r}"
            raise RigError(msg, key="--sweep")
        names.add(name)
        grid[key] = [_value(v) for v in parts]
    if len(names) > 1:
        msg = f"one compensator per sweep, got {', '.join(sorted(names))}"
        raise RigError(msg, key="--sweep")
    return names.pop(), grid


@click.command("compensate")
@rig_option
@click.option("--model", "model_path", default=None,
              help="The compensators' model: fricq identify --json output, a rig TOML, or "
              "'seed' (the seed's chapter 4 parameters); default: the rig's own friction "
              "(perfect knowledge).")
@click.option("--compare", "do_compare", is_flag=True,
              help="Every compensator and none (seed Table 4.4); the default mode.")
@click.option("--sweep", "sweeps", multiple=True, metavar="NAME.OPTION=V1,V2,...",
              help="Parameter study (seed Tables 4.1-4.3); repeat for a grid.")
@click.option("--robustness", "do_robust", is_flag=True,
              help="Models off by +-20 % on Fc and Fs.")
@click.option("--tune", "tune_name", default=None, metavar="NAME",
              help="Optimise one compensator's parameters in simulation.")
@click.option("--index", default="position_iae", show_default=True,
              type=click.Choice(list(INDICES)), help="Index minimised by --tune.")
@click.option("--maxiter", type=int, default=10, show_default=True,
              help="--tune: generations of the differential evolution.")
@click.option("--option", "option_items", multiple=True, metavar="NAME.OPTION=VALUE",
              help="A compensator option, e.g. lugre.k=0.1 or cr.direction=delta.")
@click.option("--duration", type=float, default=30.0, show_default=True,
              help="Simulated time per run [s].")
@click.option("--window", type=float, default=10.0, show_default=True,
              help="Scored window at the end of each run [s].")
@click.option("--workers", type=int, default=2, show_default=True,
              help="Processes for sweeps, robustness and tuning.")
@json_option("the results")
@plots_option("the figures of --compare (and a sweep)")
@driver_options
def compensate_cmd(rig_path: Path | None, model_path: str | None, do_compare: bool,
                   sweeps: tuple[str, ...], do_robust: bool, tune_name: str | None,
                   index: str, maxiter: int, option_items: tuple[str, ...], duration: float,
                   window: float, workers: int, json_path: str | None,
                   plots_dir: Path | None, runner: DriverArgs) -> int:
    """Compare friction compensators in closed-loop simulation of the rig, or run one on the
    cart with --driver (see fricq run)."""
    rig = load_rig(rig_path)
    model = load_model(model_path) if model_path is not None else None
    options = _options(option_items)
    if runner.driver is not None:
        return run_on_driver(runner, rig=rig, model=model,
                             options=options.get(runner.compensator or "", {}),
                             duration=duration, json_path=json_path)
    config = EvalConfig(duration=duration, window=window).check()
    grid = _grid(sweeps) if sweeps else None
    if tune_name is not None and tune_name not in COMPENSATORS:
        msg = f"unknown compensator {tune_name!r} (known: {', '.join(COMPENSATORS)})"
        raise RigError(msg, key="--tune")
    do_compare = do_compare or not (grid or do_robust or tune_name)
    parts = []
    if do_compare:
        parts.append(_compare_part(rig, model, options, config, plots_dir))
    if grid is not None:
        parts.append(_sweep_part(rig, model, grid, options, config, workers, plots_dir))
    if do_robust:
        rb = robustness(rig, model, options=options, config=config, workers=workers)
        title = "robustness (compensator model off, plant unchanged)"
        parts.append(({"robustness": rb.to_dict()},
                      format_indices_table(title, [(f"{r.name} {r.label}", r)
                                                   for r in rb.rows])))
    if tune_name is not None:
        tr = tune(rig, tune_name, model, index=index, options=options.get(tune_name),
                  maxiter=maxiter, config=config, workers=workers)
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
    cmp = compare(rig, model, options=options, config=config)
    title = (f"compensators on {rig.source} (t in [{config.duration - config.window:g}, "
             f"{config.duration:g}] s)")
    text = format_indices_table(title, [(r.name, r) for r in cmp.results])
    if plots_dir is not None:
        text += "\nfigures: " + ", ".join(str(p) for p in plot_comparison(cmp, plots_dir))
    return cmp.to_dict(), text


def _sweep_part(rig: Any, model: Any, grid: tuple[str, dict[str, list[Any]]],
                options: dict[str, dict[str, Any]], config: EvalConfig, workers: int,
                plots_dir: Path | None) -> tuple[dict[str, Any], str]:
    name, values = grid
    sw = sweep(rig, name, values, model, options=options.get(name), config=config,
               workers=workers)
    text = format_indices_table(f"sweep of {name}", [(r.label, r) for r in sw.rows])
    if plots_dir is not None:
        text += f"\nfigure: {plot_sweep_indices(sw, plots_dir)}"
    return {"sweep": sw.to_dict()}, text


def register(group: click.Group) -> None:
    """Add ``compensate`` to `group`."""
    group.add_command(compensate_cmd)
