"""``fricq compensate`` results: index tables and figures of a comparison or sweep
(renders only)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fricq.compensate.evaluate import INDICES

if TYPE_CHECKING:
    from fricq.compensate.evaluate import Comparison, Indices, SweepResult

__all__ = ["format_indices_table", "plot_comparison", "plot_sweep_indices"]

_HEAD = ("angle IAE", "angle var", "pos IAE", "pos var", "ctrl norm")


def _row(label: str, r: Indices, width: int) -> str:
    """One run's indices, or ``unstable``, after `label` padded to `width` characters."""
    if not r.stable:
        return f"{label:{width}s}  {'unstable':>10s}"
    vals = [r.angle_iae, r.angle_var, r.position_iae, r.position_var, r.control_norm]
    # an index the rig does not have (the angle of a rod-less rig) is None: "-", not 0
    return f"{label:{width}s}" + "".join(f"  {'-':>10s}" if v is None else f"  {v:10.4g}"
                                         for v in vals)


def format_indices_table(title: str, rows: Sequence[tuple[str, Indices]]) -> str:
    """The seed's performance indices (Table 4.4 layout), one labelled row per run.

    Parameters
    ----------
    title : str
        The first line.
    rows : sequence of (str, Indices)
        Each row's label and the run's indices.

    Returns
    -------
    str
        The title, a header and a units line, then per row the angle IAE [deg s] and
        variance [deg^2], the position IAE [mm s] and variance [mm^2] and the control
        norm [A] (``unstable`` for a diverged run). A driven axis or rotary joint shows
        its rows' ``units`` (tracking error in mm or deg, the command in A, V or duty) and
        "-" for the angle it does not have. Labels are padded to the longest, at least 12
        characters; no trailing newline.
    """
    width = max(12, *(len(label) for label, _ in rows))
    have = rows[0][1].units if rows else INDICES
    units = "".join(f"  {'[' + have[k] + ']' if k in have else '-':>10s}" for k in INDICES)
    lines = [title, f"{'':{width}s}" + "".join(f"  {h:>10s}" for h in _HEAD),
             f"{'':{width}s}" + units]
    lines += [_row(label, r, width) for label, r in rows]
    return "\n".join(lines)


def plot_comparison(cmp: Comparison, folder: str | Path) -> list[Path]:
    """Write one figure per compensator of a comparison and an overview of them all.

    Parameters
    ----------
    cmp : Comparison
        The compensators' runs on one rig.
    folder : str or Path
        Where to write ``compensation_<name>.png`` and ``compensation_overview.png``
        (created if missing).

    Returns
    -------
    list of Path
        The figures written, the overview last. A run's figure shows 4 s of position [mm],
        velocity [m/s], angle [deg] and compensation current [A]: the start of the scored
        window, or for an unstable run the seconds before it left the limits.
    """
    from fricq.report.plots import plot_compensation_overview, plot_compensation_run, save

    out = []
    t0 = cmp.config.duration - cmp.config.window
    for name, res in cmp.runs.items():
        start = t0
        inside = ((np.abs(res.theta_true) < cmp.config.theta_limit)
                  & (np.abs(res.x_true) < cmp.config.x_limit))
        gone = np.nonzero(~inside)[0]
        if gone.size:  # an unstable run: the seconds before it left the limits
            start = max(0.0, res.t[gone[0]] - 3.9)
        sel = (res.t >= start) & (res.t < start + 4.0)
        fig = plot_compensation_run(res.t[sel], res.x[sel], res.xdot[sel], res.theta[sel],
                                    res.u_f[sel] / res.rig.mechanics.beta, title=name)
        out.append(save(fig, Path(folder) / f"compensation_{name}.png"))
    traces = {n: (r.t, r.x, r.theta) for n, r in cmp.runs.items()}
    fig = plot_compensation_overview(traces, start=t0, stable={r.name: r.stable
                                                               for r in cmp.results})
    out.append(save(fig, Path(folder) / "compensation_overview.png"))
    return out


def plot_sweep_indices(sw: SweepResult, folder: str | Path) -> Path:
    """Write the indices of a parameter sweep against its grid points, one panel each.

    Parameters
    ----------
    sw : SweepResult
        The sweep of one compensator.
    folder : str or Path
        Where to write ``compensation_sweep_<name>_<parameters>.png`` (created if
        missing).

    Returns
    -------
    Path
        The figure written; units of the indices as in :func:`format_indices_table`, an
        unstable point marked by a red cross.
    """
    from fricq.report.plots import plot_sweep, save

    fig = plot_sweep([r.label for r in sw.rows],
                     {k: [getattr(r, k) for r in sw.rows] for k in INDICES},
                     title=f"sweep of {sw.name}")
    return save(fig, Path(folder) / f"compensation_sweep_{sw.name}_{'_'.join(sw.parameters)}"
                ".png")
