"""``fricq simulate``: write a simulated log and its truth sidecar."""

from __future__ import annotations

from pathlib import Path

import click

from fricq.cli._common import progress_bar, rig_option, write_json
from fricq.errors import ExitCode
from fricq.io._bulk_write import write_output
from fricq.physics.simulate import RampProfile, simulate
from fricq.rig import load_rig

__all__ = ["register"]

_RAMP = RampProfile()


@click.command("simulate")
@rig_option
@click.option("--duration", type=float, required=True, help="Simulated time [s].")
@click.option("--mode", type=click.Choice(["closed", "ramp"]), default="closed",
              show_default=True, help="State-feedback loop, or ramp tests with the rod hanging.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the current noise.")
@click.option("--substeps", type=int, default=8, show_default=True,
              help="Integration sub-steps per controller period.")
@click.option("--log-rate", type=float, default=None,
              help="Log sample rate [Hz] (default: the controller rate).")
@click.option("--ramp-rate", type=float, default=_RAMP.rate, show_default=True,
              help="Ramp mode: current slope [A/s].")
@click.option("--ramp-travel", type=float, default=_RAMP.travel, show_default=True,
              help="Ramp mode: cart travel that ends a ramp [m].")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="Output log, .csv, .parquet or .mcap by extension; the truth goes to the"
                   " same name with .json.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def simulate_cmd(rig_path: Path | None, duration: float, mode: str, seed: int, substeps: int,
                 log_rate: float | None, ramp_rate: float, ramp_travel: float, output: Path,
                 quiet: bool) -> int:
    """Simulate the rig and write a log with columns t,i,x,theta,xdot,thetadot (SI)."""
    rig = load_rig(rig_path)
    ramp = RampProfile(rate=ramp_rate, travel=ramp_travel)
    with progress_bar("simulating", enabled=not quiet and duration >= 30) as progress:
        result = simulate(rig, duration=duration, mode=mode,  # type: ignore[arg-type]
                          seed=seed, n_sub=substeps, ramp=ramp, progress=progress)
    rec = result.to_recording(source=str(output))
    step = 1
    if log_rate is not None:
        if log_rate <= 0:
            msg = "must be > 0"
            raise click.BadParameter(msg, param_hint="--log-rate")
        step = max(1, round(1.0 / (log_rate * rig.controller.sample_time)))
        rec = rec.select(slice(None, None, step))  # type: ignore[arg-type]
    write_output(rec, output)
    truth = result.truth() | {"log_decimation": step, "columns": list(rec.signals())}
    write_json(truth, output.with_suffix(".json"))
    click.echo(f"wrote {output} ({rec.n_samples} rows, {rec.duration:.1f} s) and "
               f"{output.with_suffix('.json')}", err=True)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``simulate`` to `group`."""
    group.add_command(simulate_cmd)
