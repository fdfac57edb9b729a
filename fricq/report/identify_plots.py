"""Figures of ``fricq identify`` like the seed's Figs 3.5-3.6, 3.8-3.10 (draws only)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fricq.report.plots import plt, save
from fricq.units import LINEAR, AxisUnits

__all__ = ["plot_ellipse_fit", "plot_identify", "plot_motion_directions", "plot_sweep"]


def plot_ellipse_fit(fit: Any, beta: float, u: AxisUnits = LINEAR) -> Any:
    """The (x, i) loop, SIPO points, fitted and expanded ellipses and their intercepts
    (positions in mm, or mrad on a rotary joint: `u`)."""
    fig, ax = plt.subplots(figsize=(6.0, 4.8))
    ax.plot(fit.x * 1e3, fit.i, ".", ms=1.5, color="0.7", label="filtered loop")
    ax.plot(fit.x[fit.sipo] * 1e3, fit.i[fit.sipo], ".", ms=1.5, color="C0", label="SIPO")
    for ell, color, name in ((fit.fitted, "C3", "fitted"), (fit.expanded, "C2", "expanded")):
        if ell is None:
            continue
        px, py = ell.points(400)
        ax.plot(px * 1e3, py, color=color, lw=1.4, label=f"{name} ellipse")
        lo, hi = ell.intercepts_at_x(ell.xc)
        ax.plot([ell.xc * 1e3] * 2, [lo, hi], "o--", color=color, ms=4, lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5)
    p = fit.result.params
    if p:
        f = u.force
        ax.set_title(f"Fc+ {p['Fc_pos']:.3g} {f}, Fc- {p['Fc_neg']:.3g} {f}, "
                     f"Fs+ {p['Fs_pos']:.3g} {f}, Fs- {p['Fs_neg']:.3g} {f} "
                     f"(beta {beta:.4g})", fontsize=9)
    ax.set(xlabel=f"x [m{u.position}]", ylabel="i [A]" if u is LINEAR else f"torque [{u.force}]")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    return fig


def plot_sweep(fit: Any, u: AxisUnits = LINEAR) -> Any:
    """Estimates and both threshold scores against the velocity threshold (Figs 3.8-3.9)."""
    s = fit.sweep
    thr = s.thresholds * 1e3
    fig, axes = plt.subplots(2, 2, figsize=(9.0, 6.0), sharex=True)
    for ax, side, d in ((axes[0, 0], "pos", 0), (axes[0, 1], "neg", 1)):
        for kind, color in (("Fc", "C0"), ("Fv", "C1")):
            j = s.names.index(f"{kind}_{side}")
            target = ax if kind == "Fc" else ax.twinx()
            target.plot(thr, s.estimates[:, j], color=color, lw=1.2, label=f"{kind}_{side}")
            target.set_ylabel(f"{kind}_{side} [{u.force if kind == 'Fc' else u.damping}]",
                              color=color)
        ax.axvline(s.thresholds[s.selected[d]] * 1e3, color="k", ls="--", lw=0.8)
        ax.set_title(f"estimates, {side} direction", fontsize=9)
    for ax, d in ((axes[1, 0], 0), (axes[1, 1], 1)):
        ax.semilogy(thr, s.ise[d], color="C2", label="whole-model ISE")
        ax2 = ax.twinx()
        ax2.semilogy(thr, s.mse[d], color="C4", label="regression MSE")
        ax.axvline(s.thresholds[s.selected[d]] * 1e3, color="k", ls="--", lw=0.8)
        ax.set(xlabel=f"threshold dv [m{u.speed}]", ylabel=f"ISE [({u.force})^2]")
        ax2.set_ylabel(f"MSE [({u.force})^2]")
        ax.legend(loc="upper left", fontsize=8)
        ax2.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def plot_motion_directions(fit: Any, u: AxisUnits = LINEAR) -> Any:
    """Time series coloured by motion direction and the estimation error (Fig. 3.10)."""
    p = fit.prepared
    res = fit.result.params
    dv = res["DV"]
    keep = fit.used
    t, v, x, delta = p.t[keep], p.v[keep], p.x[keep], fit.delta[keep]
    pos, neg = v > dv, v < -dv
    model = np.where(pos, res["Fc_pos"] + res["Fv_pos"] * v, -res["Fc_neg"] + res["Fv_neg"] * v)
    fig, axes = plt.subplots(3, 1, figsize=(9.0, 7.0), sharex=True)
    for mask, color, name in ((pos, "C3", "v > DV"), (neg, "C2", "v < -DV"),
                              (~(pos | neg), "C0", "|v| <= DV")):
        axes[0].plot(t[mask], x[mask] * 1e3, ".", ms=1.5, color=color, label=name)
        axes[1].plot(t[mask], v[mask] * 1e3, ".", ms=1.5, color=color)
        if name != "|v| <= DV":
            axes[2].plot(t[mask], (delta - model)[mask], ".", ms=1.5, color=color)
    axes[0].set_ylabel(f"x [m{u.position}]")
    axes[0].legend(fontsize=8, markerscale=5)
    axes[1].set_ylabel(f"v [m{u.speed}]")
    axes[2].set(ylabel=f"Delta - model [{u.force}]", xlabel="t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_identify(report: Any, beta: float, outdir: str | Path) -> list[Path]:
    """Write every figure the report's fits support into `outdir`; return the paths."""
    out = Path(outdir)
    stem = Path(report.source).name.split(".")[0]
    u = getattr(report, "units", LINEAR)
    paths = []
    ell = report.fits.get("ellipse")
    if ell is not None and ell.fitted is not None:
        paths.append(save(plot_ellipse_fit(ell, beta, u), out / f"{stem}_ellipse.png"))
    ls = report.fits.get("karnopp_ls")
    if ls is not None:
        paths.append(save(plot_sweep(ls, u), out / f"{stem}_sweep.png"))
        paths.append(save(plot_motion_directions(ls, u), out / f"{stem}_directions.png"))
    return paths
