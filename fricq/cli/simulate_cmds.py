"""``fricq simulate``: write a simulated log and its truth sidecar."""

from __future__ import annotations

from pathlib import Path

import click

from fricq import __version__, _aot
from fricq.cli._common import drive_option, map_option, progress_bar, rig_option, write_json
from fricq.errors import ExitCode
from fricq.io import read_log
from fricq.io._bulk_write import write_output
from fricq.physics.simulate import RampProfile, simulate, simulate_to_file
from fricq.rig import Rig, load_rig

__all__ = ["register"]

_RAMP = RampProfile()


def _simulate_plant(rig: Rig, drive: Path, map_path: Path | None, substeps: int,
                    output: Path) -> int:
    from fricq.physics.plant import simulate_recording  # numba: only for plant rigs

    rec = read_log(drive, map_path)
    sim = simulate_recording(rig, rec, n_sub=substeps)
    out = sim.to_recording(source=str(output))
    # the recording's source is the output itself: name the real inputs (re-running a
    # simulation over its previous output is allowed, writing over the drive log is not)
    write_output(out, output, inputs=(drive,))
    truth = {"fricq_version": __version__, "kind": rig.kind, "rig": rig.to_dict(),
             "drive": str(drive), "n_sub": substeps, "columns": list(out.signals())}
    write_json(truth, output.with_suffix(".json"))
    click.echo(f"wrote {output} ({out.n_samples} rows, {out.duration:.1f} s) and "
               f"{output.with_suffix('.json')}", err=True)
    return ExitCode.OK


def _simulate_open(rig: Rig, drive: Path | None, map_path: Path | None, substeps: int,
                   seed: int, output: Path) -> int:
    """A cart rig with ``controller.kind = "none"``: the --drive log's current replayed."""
    if drive is None:
        msg = "a rig without a controller (kind = \"none\") replays a logged current: give --drive"
        raise click.UsageError(msg)
    rec = read_log(drive, map_path)
    result = simulate(rig, duration=rec.duration, mode="open", seed=seed, n_sub=substeps,
                      i_open=(rec.t, rec.i))
    out = result.to_recording(source=str(output))
    write_output(out, output, inputs=(drive,))
    write_json(result.truth() | {"drive": str(drive), "columns": list(out.signals())},
               output.with_suffix(".json"))
    click.echo(f"wrote {output} ({out.n_samples} rows, {out.duration:.1f} s) and "
               f"{output.with_suffix('.json')}", err=True)
    return ExitCode.OK


@click.command("simulate")
@rig_option
@click.option("--duration", type=float, default=None,
              help="Simulated time [s] (a cart rig; a plain axis or rotary joint runs as "
              "long as its --drive log).")
@drive_option
@map_option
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
def simulate_cmd(rig_path: Path | None, duration: float | None, drive: Path | None,
                 map_path: Path | None, mode: str, seed: int, substeps: int,
                 log_rate: float | None, ramp_rate: float, ramp_travel: float, output: Path,
                 quiet: bool) -> int:
    """Simulate the rig and write a log with columns t,i,x,theta,xdot,thetadot (SI).

    A plain-axis or rotary rig with a pid or none controller re-runs a --drive log
    instead (columns t,i,x,xdot[,x_ref])."""
    rig = load_rig(rig_path)
    if rig.mechanics.kind != "cart" and rig.controller.kind != "state_feedback":
        if drive is None:
            msg = f"a {rig.kind} rig is driven by a logged reference or command: give --drive"
            raise click.UsageError(msg)
        return _simulate_plant(rig, drive, map_path, substeps, output)
    if rig.controller.kind == "none":
        return _simulate_open(rig, drive, map_path, substeps, seed, output)
    if duration is None:
        msg = "give --duration [s]"
        raise click.UsageError(msg)
    ramp = RampProfile(rate=ramp_rate, travel=ramp_travel)
    step = 1
    if log_rate is not None:
        if log_rate <= 0:
            msg = "must be > 0"
            raise click.BadParameter(msg, param_hint="--log-rate")
        step = max(1, round(1.0 / (log_rate * rig.controller.sample_time)))
    # later runs load the kernels compiled ahead of time (no numba import): built in the
    # background on first use, see fricq._aot
    _aot.request_build()
    with progress_bar("simulating", enabled=not quiet and duration >= 30) as progress:
        result, rec = simulate_to_file(
            rig, output, duration=duration, mode=mode,  # type: ignore[arg-type]
            seed=seed, n_sub=substeps, ramp=ramp, log_step=step, progress=progress,
            inputs=() if rig_path is None else (rig_path,))
    truth = result.truth() | {"log_decimation": step, "columns": list(rec.signals())}
    write_json(truth, output.with_suffix(".json"))
    click.echo(f"wrote {output} ({rec.n_samples} rows, {rec.duration:.1f} s) and "
               f"{output.with_suffix('.json')}", err=True)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``simulate`` to `group`."""
    group.add_command(simulate_cmd)
