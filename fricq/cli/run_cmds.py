"""``fricq run`` and ``fricq fake-driver``: the real-time runner and its companion driver.

``fricq compensate --driver ...`` runs the same runner; it uses :func:`driver_options`
(the runner's options) and :func:`run_on_driver` from here.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import click

from fricq.choices import COMPENSATORS
from fricq.cli._common import Command, json_option, parse_options, rig_option, write_json
from fricq.errors import ExitCode, UsageError
from fricq.rig import FrictionParams, Rig, load_rig
from fricq.rt.safety import WATCHDOG_MS, SafetyLimits

# the one set of safety defaults (fricq.rt.safety), shown in --help
_LIMITS = SafetyLimits()

#: Old spellings of the runner's options (for ``cls=Command``).
RENAMED = {"--log": "--output"}

__all__ = ["DriverArgs", "driver_options", "register", "run_on_driver"]


@dataclass(frozen=True, slots=True)
class DriverArgs:
    """The runner's command-line options (see :func:`driver_options` for their meaning)."""

    driver: str | None
    compensator: str | None
    rate: float | None
    log_path: Path | None
    clock: str
    rt: bool
    cpu: int | None
    arm: bool
    clear_fault: bool
    current_limit: float | None
    theta_max: float
    x_soft: float
    max_misses: int
    max_late_ratio: float
    sensor_timeout_ms: float
    wd_ms: int
    read_budget_us: float | None
    spin_us: float | None
    theta0: float | None
    quiet: bool


def _list_drivers(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if not value or ctx.resilient_parsing:
        return
    from fricq.rt.driver import DRIVERS

    for name, spec in DRIVERS.items():
        ok, reason = spec.available()
        click.echo(f"{name:8s} {'available' if ok else 'unavailable'}  {spec.description}"
                   + ("" if ok else f"  ({reason})"))
    ctx.exit(0)


_DRIVER_OPTIONS = [
    click.option("--driver", default=None, metavar="sim|udp://HOST:PORT|quanser",
                 help="Cart driver to run on (list them: --list-drivers)."),
    click.option("--list-drivers", is_flag=True, expose_value=False, is_eager=True,
                 callback=_list_drivers, help="List the drivers and whether they load here."),
    click.option("--compensator", default=None,
                 type=click.Choice(list(COMPENSATORS)), help="Compensator on the cart."),
    click.option("--rate", type=float, default=None,
                 help="Tick rate [Hz] (default: 1 / the rig's controller.sample_time)."),
    click.option("-o", "--output", "log_path",
                 type=click.Path(dir_okay=False, path_type=Path), default=None,
                 help="Tick log to write (.frqlog; fricq identify reads it)."),
    click.option("--clock", type=click.Choice(["auto", "virtual", "wall"]), default="auto",
                 show_default=True,
                 help="virtual: lock-step simulated time (sim only); auto: virtual for sim."),
    click.option("--rt", is_flag=True,
                 help="Real-time tuning: SCHED_FIFO, mlockall, frozen GC (reported if refused)."),
    click.option("--cpu", type=int, default=None, help="Pin the loop to this CPU."),
    click.option("--arm", is_flag=True, help="Confirm arming a driver that is not simulated."),
    click.option("--clear-fault", is_flag=True,
                 help="Clear a latched driver fault (watchdog trip) before arming."),
    click.option("--current-limit", type=float, default=None,
                 help="Command clamp [A] (default: the rig's, else the driver's)."),
    click.option("--theta-max", type=float, default=_LIMITS.theta_max, show_default=True,
                 help="Rod-angle kill [rad]."),
    click.option("--x-soft", type=float, default=_LIMITS.x_soft, show_default=True,
                 help="Rail soft limit [m]."),
    click.option("--max-misses", type=int, default=_LIMITS.max_consecutive_misses,
                 show_default=True,
                 help="Safe stop after this many consecutive missed ticks."),
    click.option("--max-late-ratio", type=float, default=_LIMITS.max_late_ratio,
                 show_default=True,
                 help="Safe stop above this fraction of skipped ticks in one second."),
    click.option("--sensor-timeout-ms", type=float, default=1e3 * _LIMITS.sensor_timeout_s,
                 show_default=True,
                 help="Safe stop after this long without a fresh sample [ms]."),
    click.option("--wd-ms", type=int, default=WATCHDOG_MS, show_default=True,
                 help="Driver command watchdog to request [ms]."),
    click.option("--read-budget-us", type=float, default=None,
                 help="Wait for the driver's answer up to this long after a deadline [us] "
                 "(default: 40 % of the period)."),
    click.option("--spin-us", type=float, default=None,
                 help="Spin before each deadline [us] (default: min(100, period/5))."),
    click.option("--theta0", type=float, default=None,
                 help="Initial rod lean of the simulated cart [rad] (default 0.1 deg)."),
    click.option("--quiet", is_flag=True, help="No live status line."),
]
_DRIVER_PARAMS = tuple(f.name for f in fields(DriverArgs))


def driver_options(func: Callable[..., Any]) -> Callable[..., Any]:
    """Add the runner's options to a click command; it receives them as ``runner``.

    The decorated function gets one keyword argument ``runner: DriverArgs`` instead of
    the individual options (``runner.driver is None`` when ``--driver`` was not given).
    """
    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        runner = DriverArgs(**{name: kwargs.pop(name) for name in _DRIVER_PARAMS})
        return func(*args, runner=runner, **kwargs)

    for option in reversed(_DRIVER_OPTIONS):
        wrapper = option(wrapper)
    return wrapper


def _status_line(stream: Any) -> Callable[[Any], None]:
    tty = stream.isatty()

    def show(s: Any) -> None:
        text = (f"t {s.t_s:7.2f} s  rate {s.rate_hz:6.0f} Hz  late max "
                f"{1e3 * s.lateness_max_s:6.3f} ms  skipped {s.late_ticks}  stale "
                f"{s.stale_ticks}  x {1e3 * s.x:+7.2f} mm  theta {math.degrees(s.theta):+6.2f} "
                f"deg  i {s.i:+6.3f} A")
        stream.write(("\r" + text) if tty else text + "\n")
        stream.flush()

    return show


def _run_config(runner: DriverArgs, *, rig: Rig, model: FrictionParams | None,
                compensator: str, options: Mapping[str, Any], duration: float) -> Any:
    from fricq.rt import RunConfig

    x0 = None
    if runner.theta0 is not None:
        x0 = (0.0, float(runner.theta0), 0.0, 0.0)
    limits = dataclasses.replace(
        _LIMITS, current_limit=runner.current_limit, theta_max=runner.theta_max,
        x_soft=runner.x_soft, max_consecutive_misses=runner.max_misses,
        max_late_ratio=runner.max_late_ratio, sensor_timeout_s=runner.sensor_timeout_ms * 1e-3)
    return RunConfig(
        driver=runner.driver or "sim", rig=rig, compensator=compensator, model=model,
        compensator_options=dict(options), rate_hz=runner.rate, duration_s=duration,
        log_path=runner.log_path, clock=runner.clock, x0=x0, limits=limits, rt=runner.rt,
        cpu=runner.cpu,
        spin_s=runner.spin_us * 1e-6 if runner.spin_us is not None else None,
        read_budget_s=runner.read_budget_us * 1e-6 if runner.read_budget_us is not None
        else None,
        wd_ms=runner.wd_ms, clear_fault=runner.clear_fault, arm=runner.arm)


def run_on_driver(runner: DriverArgs, *, rig: Rig, model: FrictionParams | None,
                  options: Mapping[str, Any] | None = None, duration: float = 30.0,
                  json_path: str | None = None, default_compensator: str | None = None) -> int:
    """Run the compensator on ``runner.driver``, print the statistics, return the exit code.

    Parameters
    ----------
    runner : DriverArgs
        The runner's options (from :func:`driver_options`).
    rig : Rig
        The rig (gains, sensors; the simulated plant).
    model : FrictionParams or None
        The compensator's model (None: the rig's friction).
    options : mapping, optional
        Keyword options of the compensator.
    duration : float
        Run length [s].
    json_path : str, optional
        Write the statistics as JSON here (``-``: stdout, and no text summary).
    default_compensator : str, optional
        Compensator when ``--compensator`` is not given (None: it is required).

    Returns
    -------
    int
        0, 4 on a safety stop (the reason also on stderr), 130 after SIGINT/SIGTERM.
    """
    from fricq.rt import run

    name = runner.compensator or default_compensator
    if name is None:
        msg = f"needed with --driver (known: {', '.join(COMPENSATORS)})"
        raise UsageError(msg, key="--compensator")
    config = _run_config(runner, rig=rig, model=model, compensator=name,
                         options=options or {}, duration=duration)
    err = sys.stderr
    stats = run(config, on_status=None if runner.quiet else _status_line(err))
    if not runner.quiet and err.isatty():
        err.write("\n")
    if json_path != "-":
        from fricq.report.runner_text import format_runner_stats

        click.echo(format_runner_stats(stats))
    if json_path is not None:
        write_json(stats.to_dict(), json_path)
    if stats.tripped:
        detail = f" ({stats.detail})" if stats.detail else ""
        click.echo(f"error: safety stop: {stats.stop_reason}{detail}", err=True)
    elif stats.exit_code == ExitCode.INTERRUPTED:
        click.echo(f"error: interrupted ({stats.stop_reason.upper()}); current zeroed",
                   err=True)
    return int(stats.exit_code)


def _compensator_options(items: tuple[str, ...], name: str) -> dict[str, Any]:
    """``NAME.OPTION=VALUE`` items (NAME the run's compensator) as ``{OPTION: value}``."""
    parsed = parse_options(items, names=COMPENSATORS, kind="compensator", default_name=name)
    for other in parsed:
        if other != name:
            msg = f"{other}.* options are not for the {name} compensator of this run"
            raise UsageError(msg, key="--option")
    return parsed.get(name, {})


@click.command("run", cls=Command, renamed=RENAMED)
@rig_option
@click.option("--model", "model_path", default=None,
              help="The compensator's model: fricq identify --json output, a rig TOML, or "
              "'seed'; default: the rig's own friction.")
@click.option("--option", "option_items", multiple=True, metavar="NAME.KEY=VALUE",
              help="A compensator option, e.g. cr.direction=delta (NAME: --compensator).")
@click.option("--duration", type=float, default=30.0, show_default=True,
              help="Run length [s].")
@json_option("the statistics")
@driver_options
def run_cmd(rig_path: Path | None, model_path: str | None, option_items: tuple[str, ...],
            duration: float, json_path: str | None, runner: DriverArgs) -> int:
    """Run state feedback u = -K X (+ a compensator) on a cart driver, every tick, safely.

    Default: the simulated cart in lock-step virtual time. Ends with latency statistics;
    exit code 4 on a safety stop, 130 after Ctrl-C or SIGTERM (the current is zeroed on
    every path).
    """
    from fricq.compensate import load_model  # scipy, numba: when the command runs

    rig = load_rig(rig_path)
    model = load_model(model_path) if model_path is not None else None
    name = runner.compensator or "none"
    return run_on_driver(runner, rig=rig, model=model,
                         options=_compensator_options(option_items, name), duration=duration,
                         json_path=json_path, default_compensator="none")


@click.command("fake-driver", cls=Command, renamed={"--i-max": "--current-limit"})
@click.option("--udp", "address", default="127.0.0.1:0", show_default=True,
              metavar="HOST:PORT", help="Address to serve (port 0: a free one, printed).")
@rig_option
@click.option("--rate", type=float, default=None,
              help="Plant rate [Hz] (one period per command; default: the rig's).")
@click.option("--wd-ms", type=int, default=WATCHDOG_MS, show_default=True,
              help="Default command watchdog [ms] (ARM may request 5-1000).")
@click.option("--theta0", type=float, default=None,
              help="Initial rod lean [rad] (default 0.1 deg).")
@click.option("--current-limit", type=float, default=None,
              help="Driver current limit [A] (default: the rig's, else 5).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the faults.")
@click.option("--drop-prob", type=float, default=0.0, help="Lose each datagram with this "
              "probability.")
@click.option("--delay-us", type=float, default=0.0, help="Delay every answer [us].")
@click.option("--jitter-us", type=float, default=0.0, help="Add U(0, J) to the delay [us].")
@click.option("--dup-prob", type=float, default=0.0, help="Send an answer twice.")
@click.option("--corrupt-prob", type=float, default=0.0, help="Flip a byte of an answer.")
@click.option("--freeze-after", "freeze_after_s", type=float, default=None,
              help="Frozen sensors from this plant time after ARM [s].")
@click.option("--nan-after", "nan_after_s", type=float, default=None,
              help="Sensors without a reading (NaN) from this time [s].")
@click.option("--stall-after", "stall_after_s", type=float, default=None,
              help="Stop answering from this time [s].")
@click.option("--fault-after", "fault_after_s", type=float, default=None,
              help="Latch a driver fault at this time [s].")
@click.option("--silence-exit", type=float, default=60.0, show_default=True,
              help="Exit after this long without a datagram [s] (0: never).")
@click.option("--stay", is_flag=True, help="Serve the next session after BYE.")
def fake_driver_cmd(address: str, rig_path: Path | None, rate: float | None, wd_ms: int,
                    theta0: float | None, current_limit: float | None, silence_exit: float,
                    stay: bool, **faults: Any) -> int:
    """Serve the simulated cart over FRQ1/UDP with a latching watchdog and seeded faults.

    Prints JSON lines on stdout: first {"event": "listening", "port": ...}, then its own
    view of the run (armed, watchdog, disarm, fault, exit) with monotonic times t_ns.
    """
    from fricq.rt.fake_driver import FakeCart, FaultConfig, serve_udp
    from fricq.rt.udp import parse_address

    host, port = parse_address(address)
    rig = load_rig(rig_path)
    x0 = None if theta0 is None else (0.0, theta0, 0.0, 0.0)

    def emit(event: dict[str, Any]) -> None:
        sys.stdout.write(json.dumps(event) + "\n")
        sys.stdout.flush()

    cart = FakeCart(rig, rate_hz=rate, wd_ms=wd_ms, faults=FaultConfig(**faults), x0=x0,
                    i_max_hw=current_limit, on_event=emit)

    def ready(h: str, p: int) -> None:
        emit({"event": "listening", "url": f"udp://{h}:{p}", "port": p,
              "rate_hz": 1e9 / cart.period_ns, "wd_ms": cart.wd_ms,
              "truth": rig.friction.to_dict()})

    serve_udp(cart, host, port, on_ready=ready, silence_exit_s=silence_exit,
              exit_on_bye=not stay)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``run`` and ``fake-driver`` to `group`."""
    group.add_command(run_cmd)
    group.add_command(fake_driver_cmd)
