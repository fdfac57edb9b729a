"""Trend figures: each parameter against the log's time with its interval (draws only)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fricq.report.batch import with_unit
from fricq.report.plots import plt

__all__ = ["plot_trends"]


def plot_trends(trends: Sequence[Any]) -> Any:
    """One panel per trend (``fricq.batch.trend.Trend``); a flagged change is marked."""
    n = max(len(trends), 1)
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.2 * n), sharex=True, squeeze=False)
    for ax, tr in zip(axes[:, 0], trends, strict=False):
        x = np.arange(len(tr.values))
        y, lo, hi = (np.asarray(a, dtype=float) for a in (tr.values, tr.lo, tr.hi))
        ax.plot(x, y, "o-", ms=3, lw=0.8)
        ok = np.isfinite(lo) & np.isfinite(hi)
        if np.any(ok):
            ax.fill_between(x, np.where(ok, lo, y), np.where(ok, hi, y), alpha=0.25)
        if tr.change and tr.at in tr.x:
            ax.axvline(tr.x.index(tr.at) - 0.5, color="C3", ls="--",
                       label=f"change {tr.size:+.3g} {tr.unit} (p = {tr.p_value:.3g})")
            ax.legend(fontsize=8)
        ax.set_ylabel(with_unit(tr.field, tr.unit), fontsize=8)
        ax.grid(alpha=0.3)
    labels = list(trends[0].x) if trends else []
    axes[-1, 0].set_xticks(np.arange(len(labels)))
    axes[-1, 0].set_xticklabels([s[:19] for s in labels], rotation=60, fontsize=7, ha="right")
    fig.tight_layout()
    return fig
