"""``fricq rig show`` and ``fricq rig design``."""

from __future__ import annotations

from pathlib import Path

import click

from fricq.cli._common import rig_option
from fricq.errors import ExitCode, UsageError
from fricq.rig import dump_rig, load_rig

__all__ = ["register"]


def _parse_poles(text: str) -> list[complex]:
    try:
        return [complex(p.strip().replace(" ", "")) for p in text.split(",") if p.strip()]
    except ValueError as err:
        msg = f"cannot parse {text!r}; use e.g. '-3.8+0.87j,-3.8-0.87j,-10,-10'"
        raise UsageError(msg, key="--poles") from err


def _parse_floats(text: str, key: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as err:
        msg = f"expected comma-separated numbers, got {text!r}"
        raise UsageError(msg, key=key) from err


@click.group("rig")
def rig_group() -> None:
    """Show a rig file or design its state-feedback gains (see README: The rig file)."""


@rig_group.command("show", short_help="Print the resolved rig as TOML, with its poles.")
@rig_option
def show(rig_path: Path | None) -> int:
    """Print the rig's kind and the resolved rig (defaults filled in) as TOML."""
    from fricq.physics.poles import closed_loop_poles  # no NumPy: rig show starts fast
    from fricq.report.text import format_rig

    rig = load_rig(rig_path)
    click.echo(f"# kind: {rig.kind}: {rig.describe()}")
    if rig.controller.kind == "state_feedback":
        click.echo(format_rig(rig, closed_loop_poles(rig.mechanics, rig.controller.K)),
                   nl=False)
    else:  # no u = -K X: the linearised poles say nothing about this rig
        click.echo(f"# rig: {rig.source}\n{dump_rig(rig)}", nl=False)
    return ExitCode.OK


@rig_group.command("design", short_help="State-feedback gains by pole placement or LQR.")
@rig_option
@click.option("--poles", default=None,
              help="Closed-loop poles, e.g. '-3.8+0.87j,-3.8-0.87j,-10,-10'.")
@click.option("--lqr", is_flag=True, help="Design by LQR instead of pole placement.")
@click.option("--q", "q_text", default="1e4,1e3,1,1", show_default=True,
              help="LQR state weights on x, theta, xdot, thetadot.")
@click.option("--r", "r_weight", default=1.0, show_default=True, help="LQR input weight.")
def design(rig_path: Path | None, poles: str | None, lqr: bool, q_text: str,
           r_weight: float) -> int:
    """Compute K (u = -K X, newtons) from the linearised rig."""
    from fricq.physics.cartpole import closed_loop_poles, lqr_gains, place_gains
    from fricq.report.text import format_gains

    if (poles is None) == (not lqr):
        msg = "give exactly one of --poles or --lqr"
        raise click.UsageError(msg)
    mech = load_rig(rig_path).mechanics
    if lqr:
        K = lqr_gains(mech, Q=_parse_floats(q_text, "--q"), R=r_weight)
    else:
        K = place_gains(mech, _parse_poles(poles or ""))
    click.echo(format_gains(K, closed_loop_poles(mech, K)), nl=False)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add the ``rig`` commands to `group`."""
    group.add_command(rig_group)
