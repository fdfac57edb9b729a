"""``fricq validate``: simulate identified friction models against a recording."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import click

from fricq.cli._common import json_option, map_option, plots_option, rig_option, write_json
from fricq.errors import ExitCode
from fricq.io import read_log
from fricq.rig import FrictionParams, load_rig
from fricq.validate import ValidationResult, load_models, validate_models

__all__ = ["register"]


def _merge(paths: Sequence[Path]) -> dict[str, FrictionParams]:
    """Models of every file, a name repeated across files prefixed by its file's stem."""
    out: dict[str, FrictionParams] = {}
    for path in paths:
        for name, model in load_models(path).items():
            key = name if name not in out else f"{path.name.split('.')[0]}/{name}"
            out[key] = model
    return out


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{1e3 * v:.1f}"


def _num(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _table(results: Sequence[ValidationResult]) -> str:
    # rendering only; belongs in fricq.report once that module exists for validation
    r0 = results[0]
    lines = [f"{r0.source} ({r0.mode} loop, {r0.trajectory.t[-1] - r0.trajectory.t[0]:.1f} s)",
             f"  {'model':14s} {'fit x':>7s} {'fit th':>7s} {'ampl x [mm]':>13s} "
             f"{'period [s]':>11s} {'stick low [mm]':>15s} {'stick high [mm]':>15s} "
             f"{'stuck %':>9s}",
             f"  {'':14s} {'[%]':>7s} {'[%]':>7s} {'real/sim':>13s} {'real/sim':>11s} "
             f"{'real/sim':>15s} {'real/sim':>15s} {'real/sim':>9s}"]
    for r in results:
        amp = f"{_mm(r.amplitude_x.real)}/{_mm(r.amplitude_x.sim)}"
        per = f"{_num(r.period_s.real, '.2f')}/{_num(r.period_s.sim, '.2f')}"
        low = f"{_mm(r.stick_low_x.real)}/{_mm(r.stick_low_x.sim)}"
        high = f"{_mm(r.stick_high_x.real)}/{_mm(r.stick_high_x.sim)}"
        frac = (f"{100 * (r.stick_fraction.real or 0):.0f}/"
                f"{100 * (r.stick_fraction.sim or 0):.0f}")
        lines.append(f"  {r.model:14s} {r.fit_x_pct:7.1f} {_num(r.fit_theta_pct, '7.1f'):>7s} "
                     f"{amp:>13s} {per:>11s} {low:>15s} {high:>15s} {frac:>9s}")
        lines.extend(f"    warning: {w}" for w in r.warnings)
    return "\n".join(lines)


def _figure(results: Sequence[ValidationResult], log: Path, plots: Path) -> Path:
    from fricq.report.plots import plot_validation, save

    tr = results[0].trajectory
    sims = {f"{r.model}: fit x {r.fit_x_pct:.0f} %": (r.trajectory.smoothed_currents()[1],
                                                       r.trajectory.x_sim,
                                                       r.trajectory.theta_sim)
            for r in results}
    fig = plot_validation(tr.t, tr.smoothed_currents()[0], tr.x, tr.theta, sims,
                          title=f"{log.name}: {results[0].mode}-loop re-creation "
                                "(loops: current averaged over 50 ms)")
    return save(fig, plots / f"validate_{log.name.split('.')[0]}.png")


@click.command("validate")
@click.argument("log", type=click.Path(path_type=Path))
@click.option("--model", "model_paths", multiple=True, required=True,
              type=click.Path(dir_okay=False, path_type=Path),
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
    rig = load_rig(rig_path)
    models = _merge(model_paths)
    rec = read_log(log, map_path)
    results = validate_models(rec, rig, models, mode=mode)  # type: ignore[arg-type]
    if json_path != "-":
        click.echo(_table(results))
    if plots_dir is not None:
        path = _figure(results, log, plots_dir)
        click.echo(f"wrote {path}", err=True)
    if json_path is not None:
        write_json({"source": rec.source, "mode": results[0].mode,
                    "models": {r.model: r.to_dict() for r in results}}, json_path)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``validate`` to `group`."""
    group.add_command(validate_cmd)
