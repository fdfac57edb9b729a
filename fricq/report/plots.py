"""Figures (matplotlib, headless). Each function draws from computed results only."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fricq._typing import FloatArray  # noqa: E402

__all__ = ["plot_friction_curves", "plot_limit_cycle", "save"]


def save(fig: Any, path: str | Path) -> Path:
    """Save `fig` to `path` (format by suffix, PNG by default), close it, return the path.

    Written next to `path` and renamed into place, never over an input of the command
    (:func:`fricq.outputs.atomic_path`): an interrupted save leaves no half figure.
    """
    from fricq.errors import UsageError
    from fricq.outputs import atomic_path, prepare_dir

    p = Path(path)
    prepare_dir(p.parent)
    fmt = p.suffix.lstrip(".").lower() or "png"
    known = fig.canvas.get_supported_filetypes()
    if fmt not in known:
        plt.close(fig)
        msg = f"a figure cannot be written as .{fmt} (known: {', '.join(sorted(known))})"
        raise UsageError(msg, source=str(p))
    try:
        with atomic_path(p) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format=fmt)
    finally:
        plt.close(fig)
    return p


def plot_limit_cycle(t: FloatArray, i: FloatArray, x: FloatArray, theta: FloatArray | None,
                     *, title: str = "") -> Any:
    """x(t), theta(t) and the (i, x) loop, like seed Fig. 3.3. Units: s, A, m, rad."""
    ncols = 3 if theta is not None else 2
    fig, axes = plt.subplots(1, ncols, figsize=(4.2 * ncols, 3.4))
    axes[0].plot(t, x * 1e3, lw=0.8)
    axes[0].set(xlabel="t [s]", ylabel="x [mm]", title="cart position")
    if theta is not None:
        axes[1].plot(t, np.rad2deg(theta), lw=0.8, color="C1")
        axes[1].set(xlabel="t [s]", ylabel="theta [deg]", title="rod angle")
    axes[-1].plot(x * 1e3, i, lw=0.4, color="C2")
    axes[-1].set(xlabel="x [mm]", ylabel="i [A]", title="(i, x) loop")
    for ax in axes:
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_friction_curves(curves: dict[str, tuple[FloatArray, FloatArray]]) -> Any:
    """Force-velocity curves, one panel per model: ``{name: (v [m/s], F [N])}``."""
    n = len(curves)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.0), sharey=True)
    for ax, (name, (v, f)) in zip(np.atleast_1d(axes), curves.items(), strict=True):
        ax.plot(v, f, lw=1.2)
        ax.axhline(0, color="k", lw=0.5)
        ax.axvline(0, color="k", lw=0.5)
        ax.set(title=name, xlabel="v [m/s]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("F [N]")
    fig.tight_layout()
    return fig


def plot_compensation_run(t: FloatArray, x: FloatArray, v: FloatArray, theta: FloatArray,
                          i_f: FloatArray, *, title: str = "") -> Any:
    """Position, velocity, angle and compensation current of one run, like seed Figs.
    4.3-4.6, 4.9 and 4.11. Units: s, m, m/s, rad, A."""
    fig, axes = plt.subplots(4, 1, figsize=(7.0, 7.2), sharex=True)
    panels = [(x * 1e3, "x [mm]", "cart position"), (v, "v [m/s]", "observer velocity"),
              (np.rad2deg(theta), "theta [deg]", "rod angle"),
              (i_f, "i_f [A]", "compensation current")]
    for ax, (y, label, name) in zip(axes, panels, strict=True):
        ax.plot(t, y, lw=0.7)
        ax.set_ylabel(label)
        ax.set_title(name, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_compensation_overview(traces: dict[str, tuple[FloatArray, FloatArray, FloatArray]],
                               *, start: float, stable: dict[str, bool] | None = None) -> Any:
    """Cart position and rod angle of every compensator from `start` [s], one row each:
    ``{name: (t [s], x [m], theta [rad])}``; an unstable run is marked, not drawn."""
    n = len(traces)
    fig, axes = plt.subplots(n, 2, figsize=(10.0, 1.5 * n + 0.6), sharex=True, squeeze=False)
    for row, (name, (t, x, theta)) in zip(axes, traces.items(), strict=True):
        if stable is not None and not stable.get(name, True):
            for ax in row:
                ax.text(0.5, 0.5, "unstable", ha="center", va="center",
                        transform=ax.transAxes, color="C3")
        else:
            sel = t >= start
            row[0].plot(t[sel], x[sel] * 1e3, lw=0.7)
            row[1].plot(t[sel], np.rad2deg(theta[sel]), lw=0.7, color="C1")
        row[0].set_ylabel(f"{name}\nx [mm]")
        row[1].set_ylabel("theta [deg]")
        for ax in row:
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[-1, 1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_sweep(labels: list[str], values: dict[str, list[float | None]], *,
               title: str = "") -> Any:
    """Indices of a parameter sweep, one panel per index: ``{index: [value or None]}``
    per row of `labels`; None (an unstable run) is drawn as a red cross at the axis."""
    n = len(values)
    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 3.0))
    pos = np.arange(len(labels))
    for ax, (name, ys) in zip(np.atleast_1d(axes), values.items(), strict=True):
        ok = np.array([y is not None for y in ys])
        ax.plot(pos[ok], [y for y in ys if y is not None], "o-", ms=4)
        ax.plot(pos[~ok], np.zeros((~ok).sum()), "x", color="C3", ms=8)
        ax.set_xticks(pos, labels, rotation=60, ha="right", fontsize=7)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


__all__ += ["plot_compensation_overview", "plot_compensation_run", "plot_sweep"]


def plot_validation(t: FloatArray, i: FloatArray, x: FloatArray, theta: FloatArray | None,
                    sims: dict[str, tuple[FloatArray, FloatArray, FloatArray | None]], *,
                    title: str = "") -> Any:
    """A recording against simulated models, one column per model (seed Figs. 3.11, 3.12).

    Rows: the (i, x) loop, x(t) and, with a rod, theta(t); real in grey, the model in
    colour. ``sims`` maps a panel title to ``(i_sim, x_sim, theta_sim)`` on the time
    stamps `t`. Units: s, A, m, rad (drawn in mm and degrees).
    """
    rows = 3 if theta is not None else 2
    n = len(sims)
    fig, axes = plt.subplots(rows, n, figsize=(4.0 * n, 2.6 * rows), squeeze=False)
    for col, (label, (i_s, x_s, th_s)) in enumerate(sims.items()):
        ax = axes[0, col]
        ax.plot(x * 1e3, i, lw=0.5, color="0.55", label="recording")
        ax.plot(x_s * 1e3, i_s, lw=0.5, color=f"C{col}", label="simulation")
        ax.set(xlabel="x [mm]", ylabel="i [A]", title=label)
        ax.legend(fontsize=7, loc="best")
        ax = axes[1, col]
        ax.plot(t, x * 1e3, lw=0.7, color="0.55")
        ax.plot(t, x_s * 1e3, lw=0.7, color=f"C{col}")
        ax.set(xlabel="t [s]", ylabel="x [mm]")
        if theta is not None and th_s is not None:
            ax = axes[2, col]
            ax.plot(t, np.rad2deg(theta), lw=0.7, color="0.55")
            ax.plot(t, np.rad2deg(th_s), lw=0.7, color=f"C{col}")
            ax.set(xlabel="t [s]", ylabel="theta [deg]")
    return _finish(fig, axes, title)


def plot_ramp_fits(tests: list[tuple[str, FloatArray, FloatArray, FloatArray, FloatArray]],
                   *, title: str = "") -> Any:
    """Ramp tests and their fitted simulations (seed Fig. 3.2), one panel per test.

    Each entry is ``(label, t [s], i [A], x [m], x_fit [m])``; position on the left axis
    (measured grey, fit coloured), current on the right (dashed).
    """
    n = len(tests)
    ncols = min(n, 4)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.4 * ncols, 2.6 * nrows), squeeze=False)
    for ax, (label, t, i, x, x_fit) in zip(axes.ravel(), tests, strict=False):
        ax.plot(t - t[0], x * 1e3, lw=2.4, color="0.7", label="measured")
        ax.plot(t - t[0], x_fit * 1e3, lw=0.9, ls="--", color="C0", label="fit")
        ax.set(title=label, xlabel="t - t0 [s]", ylabel="x [mm]")
        ax.title.set_fontsize(8)
        ax2 = ax.twinx()
        ax2.plot(t - t[0], i, lw=0.7, ls="--", color="C3")
        ax2.set_ylabel("i [A]", color="C3")
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    return _finish(fig, axes, title)


def plot_ramp_estimates(estimates: dict[str, FloatArray], *,
                        truth: dict[str, float] | None = None, title: str = "") -> Any:
    """Per-test estimates of each ramp parameter with their mean +- one standard deviation
    (seed Table 3.2 as a figure): ``{name: values}``, forces [N], Fv [N s/m]."""
    n = len(estimates)
    fig, axes = plt.subplots(1, n, figsize=(1.9 * n, 3.0), squeeze=False)
    for ax, (name, vals) in zip(axes[0], estimates.items(), strict=True):
        vals = np.asarray(vals, dtype=float)
        jitter = np.linspace(-0.15, 0.15, vals.size) if vals.size > 1 else np.zeros(1)
        ax.plot(jitter, vals, "o", ms=3, alpha=0.6)
        sd = float(vals.std(ddof=1)) if vals.size > 1 else 0.0
        ax.errorbar([0.45], [vals.mean()], yerr=[sd], fmt="s", color="k", capsize=4, ms=4)
        if truth is not None and name in truth:
            ax.axhline(truth[name], color="C3", lw=0.8, ls="--")
        ax.set_xlim(-0.5, 0.8)
        ax.set_xticks([])
        ax.set_title(name, fontsize=9)
    return _finish(fig, axes, title)


def _finish(fig: Any, axes: Any, title: str) -> Any:
    """Grid on every axis, the title, a tight layout: the common end of a figure."""
    for ax in np.ravel(axes):
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


__all__ += ["plot_ramp_estimates", "plot_ramp_fits", "plot_validation"]
