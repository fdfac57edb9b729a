"""``fricq validate`` results as a terminal table and an overlay figure (renders only)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from fricq.report import plots
from fricq.report.text import format_optional
from fricq.units import LINEAR, AxisUnits

if TYPE_CHECKING:
    from fricq.validate import ValidationResult

__all__ = ["format_validation", "plot_validation"]


def _mm(x: float | None) -> str:
    """A position [m] in millimetres, one decimal; ``-`` where it does not exist."""
    return format_optional(x, ".1f", scale=1e3)


def format_validation(results: Sequence[ValidationResult], units: AxisUnits = LINEAR) -> str:
    """One row per friction model: fits and the measures of recording and simulation.

    Parameters
    ----------
    results : sequence of ValidationResult
        The models' comparisons with one recording (at least one; the first gives the
        source, the mode and the duration).
    units : AxisUnits
        The rig's units (:func:`fricq.units.axis_units`): positions are shown in mm, or in
        mrad on a rotary joint.

    Returns
    -------
    str
        A title line (source, loop mode, duration [s]), two header lines, then per model:
        the position and angle fits [%], and as ``real/sim`` the position amplitude [mm],
        the period [s], the low and high stick positions [mm] and the stuck time [%];
        each warning on a line of its own; then per model with a position RMSE, that and
        the k-step prediction RMSE (the measures of ``docs/realdata.md``). No trailing
        newline.
    """
    r0 = results[0]
    milli = "m" + units.position
    w = max(15, len(f"stick high [{milli}]"))  # the stick columns hold their heading
    lines = [f"{r0.source} ({r0.mode} loop, {r0.trajectory.t[-1] - r0.trajectory.t[0]:.1f} s)",
             f"  {'model':14s} {'fit x':>7s} {'fit th':>7s} {f'ampl x [{milli}]':>13s} "
             f"{'period [s]':>11s} {f'stick low [{milli}]':>{w}s} "
             f"{f'stick high [{milli}]':>{w}s} "
             f"{'stuck %':>9s}",
             f"  {'':14s} {'[%]':>7s} {'[%]':>7s} {'real/sim':>13s} {'real/sim':>11s} "
             f"{'real/sim':>{w}s} {'real/sim':>{w}s} {'real/sim':>9s}"]
    for r in results:
        amp = f"{_mm(r.amplitude_x.real)}/{_mm(r.amplitude_x.sim)}"
        per = (f"{format_optional(r.period_s.real, '.2f')}/"
               f"{format_optional(r.period_s.sim, '.2f')}")
        low = f"{_mm(r.stick_low_x.real)}/{_mm(r.stick_low_x.sim)}"
        high = f"{_mm(r.stick_high_x.real)}/{_mm(r.stick_high_x.sim)}"
        frac = (f"{100 * (r.stick_fraction.real or 0):.0f}/"
                f"{100 * (r.stick_fraction.sim or 0):.0f}")
        lines.append(f"  {r.model:14s} {r.fit_x_pct:7.1f} "
                     f"{format_optional(r.fit_theta_pct, '7.1f'):>7s} "
                     f"{amp:>13s} {per:>11s} {low:>{w}s} {high:>{w}s} {frac:>9s}")
        lines.extend(f"    warning: {w}" for w in r.warnings)
    for r in results:
        if r.rmse_x is None:
            continue
        kstep = ("-" if r.kstep_rmse_x is None else
                 f"{r.kstep_rmse_x:.4g} {units.position} over {r.kstep_s:.3g} s")
        lines.append(f"  {r.model}: position RMSE {r.rmse_x:.4g} {units.position}, "
                     f"k-step prediction RMSE {kstep}")
    return "\n".join(lines)


def plot_validation(results: Sequence[ValidationResult], log: str | Path,
                    folder: str | Path) -> Path:
    """Write the recording overlaid with every model's simulation, one column per model.

    Parameters
    ----------
    results : sequence of ValidationResult
        The models' comparisons with one recording (at least one).
    log : str or Path
        The recording's file; its name titles the figure and its stem names the file.
    folder : str or Path
        Where to write ``validate_<stem>.png`` (created if missing).

    Returns
    -------
    Path
        The figure written: (i, x) loops with the current [A] averaged over 50 ms,
        x(t) [mm] and, with a rod, theta(t) [deg].
    """
    name = Path(log).name
    tr = results[0].trajectory
    sims = {f"{r.model}: fit x {r.fit_x_pct:.0f} %": (r.trajectory.smoothed_currents()[1],
                                                       r.trajectory.x_sim,
                                                       r.trajectory.theta_sim)
            for r in results}
    fig = plots.plot_validation(tr.t, tr.smoothed_currents()[0], tr.x, tr.theta, sims,
                                title=f"{name}: {results[0].mode}-loop re-creation "
                                "(loops: current averaged over 50 ms)")
    return plots.save(fig, Path(folder) / f"validate_{name.split('.')[0]}.png")
