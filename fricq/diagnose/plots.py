"""Figures of a diagnosis: residual maps and k-step overlays, before and after.

Kept beside the diagnosis instead of in :mod:`fricq.report` because this change may touch
only ``fricq/diagnose/``; matplotlib is imported lazily.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fricq.diagnose.pipeline import DiagnosisResult
from fricq.diagnose.select import cart_model, slide_segments
from fricq.diagnose.shooting import kstep_errors

__all__ = ["axis_labels", "plot_diagnosis"]


def axis_labels(result: DiagnosisResult) -> tuple[str, str, str, str]:
    """What the residual is of ("cart", "axis" or "joint") and the units of its force, speed
    and position: a rotary joint's residual is a torque [N m] over an angle [rad]."""
    u = result.baseline.get("units", {})
    kind = str(result.baseline.get("rig_kind", "cart")).split("/")[0]  # "rotary/voltage/pid"
    return ({"rotary": "joint", "axis": "axis"}.get(kind, "cart"), u.get("force", "N"),
            u.get("velocity", "m/s"), u.get("position", "m"))


def plot_diagnosis(result: DiagnosisResult, folder: str | Path, *, prefix: str = "diagnose"
                   ) -> list[Path]:
    """Write the residual map and the prediction overlay; return the file paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    m = result.maps
    wd, before, after = m["wd"], m["eq_before"], m["eq_after"]
    centre = wd.starts + wd.width // 2
    rows = before.cart_rows
    r0 = before.cart_y - before.cart_X @ before.base_coef("cart")
    r1 = after.cart_y - after.cart_X @ after.base_coef("cart")
    norm = float(np.sum(wd.phi))
    what, force, speed, pos = axis_labels(result)
    fig, axes = plt.subplots(3, 1, figsize=(8, 8))
    for ax, key, label in ((axes[0], wd.t[centre], "t [s]"),
                           (axes[1], wd.v[centre], f"v [{speed}]"),
                           (axes[2], wd.x[centre], f"x [{pos}]")):
        ax.plot(key[rows], r0[rows] / norm, ".", ms=2, alpha=0.5, label="baseline")
        ax.plot(key[after.cart_rows], r1[after.cart_rows] / norm, ".", ms=2, alpha=0.5,
                label="with findings")
        ax.set_xlabel(label)
        ax.set_ylabel(f"{what} residual [{force}]")
    axes[0].legend(loc="upper right")
    axes[0].set_title(f"{Path(result.source).name}: weak-form {what} residual "
                      "(clean-slide windows)", fontsize=10)
    fig.tight_layout()
    p1 = folder / f"{prefix}_residual_map.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)
    # k-step overlay on held-out sliding segments
    n = int(round(0.1 / wd.dt))
    starts = slide_segments(wd, n, t0=m["t_sel"], t1=float(wd.t[-1]))[:6]
    fig, axes = plt.subplots(2, 3, figsize=(10, 5))
    if starts.size:
        y, y0 = kstep_errors(wd, before.ctx.mech, cart_model(before, wd, Fs=m["Fs"]), starts, n)
        _, y1 = kstep_errors(wd, after.ctx.mech, cart_model(after, wd, Fs=m["Fs"]), starts, n)
        tt = np.arange(n) * wd.dt * 1e3
        for ax, a, b, c in zip(axes.ravel(), y, y0, y1, strict=False):
            ax.plot(tt, (a - a[0]) * 1e3, "k.", ms=2, label="measured")
            ax.plot(tt, (b - a[0]) * 1e3, label="baseline")
            ax.plot(tt, (c - a[0]) * 1e3, "--", label="with findings")
            ax.set_xlabel("ms")
            ax.set_ylabel(f"x - x(0) [m{pos}]")
        axes[0, 0].legend(fontsize=7)
    for ax in axes.ravel()[min(starts.size, axes.size):]:
        ax.set_visible(False)  # fewer held-out segments than panels
    fig.suptitle("100 ms predictions on held-out segments (free initial state)")
    fig.tight_layout()
    p2 = folder / f"{prefix}_kstep_overlay.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    return [p1, p2]
