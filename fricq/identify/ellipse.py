"""The ellipse method on the (x, i) limit cycle (METHODS.md section 3.2), as the seed has it.

1. resample to 100 Hz, zero-phase FIR (seed: order 30, cut-off 0.005);
2. the most regular segment by the Thornhill-Huang-Zhang test (``r > 1`` or inconclusive);
3. fit an ellipse to the significant points (SIPO: where the cart moves);
4. the vertical line through the centre meets it at ``i+`` and ``i-``: ``Fc± = beta |i±|``;
5. grow the ellipse until it holds every point: the same intercepts give ``Fs±``.

Its biases (documented in ``docs/identify.md``): the filter rounds the loop's corners, the
SIPO threshold decides which samples shape the ellipse, and the expansion is set by the
single most extreme point, so noise inflates ``Fs``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fricq.errors import MethodError
from fricq.identify.base import IdentificationResult, prepare
from fricq.io.recording import Recording
from fricq.rig import Rig
from fricq.signal import (
    ELLIPSE_FIR_CUTOFF,
    ELLIPSE_FIR_ORDER,
    Ellipse,
    expand_to_contain,
    fit_ellipse,
    most_regular_segment,
    oscillation_regularity,
    sipo_mask,
)

__all__ = ["EllipseMethod", "EllipseFit"]


@dataclass(frozen=True, slots=True, eq=False)
class EllipseFit:
    """The ellipse result with the points and ellipses for the figure."""

    result: IdentificationResult
    x: np.ndarray
    i: np.ndarray
    sipo: np.ndarray
    fitted: Ellipse | None
    expanded: Ellipse | None


@dataclass(frozen=True, slots=True)
class EllipseMethod:
    """Closed-loop ellipse estimate of ``Fc±`` and ``Fs±``.

    Parameters
    ----------
    fs : float
        Analysis rate [Hz].
    fir_order, fir_cutoff : int, float
        The seed's filter (order 30, cut-off 0.005 normalised to Nyquist).
    sipo_fraction : float
        SIPO threshold as a fraction of the segment's top speed.
    segment : (float, float) or None
        ``(t0, t1)`` [s] to use instead of the automatic most regular segment.
    n_boot : int
        Bootstrap replicates (over whole periods) for the intervals; 0: none.
    seed : int
        Seed of the bootstrap.
    """

    fs: float = 100.0
    fir_order: int = ELLIPSE_FIR_ORDER
    fir_cutoff: float = ELLIPSE_FIR_CUTOFF
    sipo_fraction: float = 0.05
    segment: tuple[float, float] | None = None
    n_boot: int = 100
    seed: int = 0
    name: str = field(default="ellipse", init=False)

    def identify(self, rec: Recording, rig: Rig) -> IdentificationResult:
        """Estimate ``Fc±, Fs±`` from the limit cycle of `rec`."""
        return self.fit(rec, rig).result

    def fit(self, rec: Recording, rig: Rig) -> EllipseFit:
        """Like :meth:`identify`, also returning points and ellipses."""
        p = prepare(rec, fs=self.fs, fir_order=self.fir_order, fir_cutoff=self.fir_cutoff)
        x, i, v = p.x, p.i, p.v
        if self.segment is not None:
            sel = (p.t >= self.segment[0]) & (p.t <= self.segment[1])
            if np.count_nonzero(sel) < 10:
                msg = f"segment {self.segment} holds too few samples"
                raise MethodError(msg,
                                  source=rec.source)
            reg = oscillation_regularity(x[sel], fs=self.fs)
        else:
            seg = most_regular_segment(x, fs=self.fs)
            sel = np.zeros(x.size, dtype=bool)
            sel[seg.start: seg.stop] = True
            reg = seg.regularity
        diag: dict[str, Any] = {"regularity": float(reg.r),
                "period_s": None if reg.period_s is None else float(reg.period_s),
                "segment_s": [float(p.t[sel][0]), float(p.t[sel][-1])]}
        if not reg.is_regular:
            why = reg.reason or f"regularity r = {reg.r:.3g} <= 1"
            res = IdentificationResult(method="ellipse", status="inconclusive",
                                       reason=f"no regular oscillation: {why}",
                                       diagnostics=diag)
            return EllipseFit(res, x[sel], i[sel], np.zeros(0, bool), None, None)
        xs, is_, vs = x[sel], i[sel], v[sel]
        sipo = sipo_mask(vs, threshold=self.sipo_fraction * float(np.max(np.abs(vs))))
        beta = rig.mechanics.beta
        fitted, expanded, scale, params = _estimate(xs, is_, sipo, beta)
        lo, hi = fitted.intercepts_at_x(fitted.xc)
        intervals, se = self._bootstrap(xs, is_, sipo, beta, reg.period_s, fitted)
        warnings = []
        if hi <= 0 or lo >= 0:
            warnings.append("the ellipse does not straddle i = 0: the loop is offset, so the "
                            "intercepts measured from i = 0 are not friction levels")
        diag |= {"expansion": float(100.0 * (scale - 1.0)), "n_sipo": int(sipo.sum()),
                 "ellipse": {"xc": float(fitted.xc), "ic": float(fitted.yc),
                             "a": float(fitted.a), "b": float(fitted.b),
                             "phi": float(fitted.phi)}}
        res = IdentificationResult(method="ellipse", status="ok", params=params,
                                   intervals=intervals, std_errors=se, diagnostics=diag,
                                   warnings=tuple(warnings))
        return EllipseFit(res, xs, is_, sipo, fitted, expanded)

    def _bootstrap(self, xs: np.ndarray, i: np.ndarray, sipo: np.ndarray, beta: float,
                   period_s: float | None, fitted: Ellipse
                   ) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
        """Block bootstrap over whole oscillation periods (the points of one cycle are not
        independent): refit on cycles drawn with replacement, each from `fitted`."""
        if self.n_boot <= 0 or not period_s:
            return {}, {}
        block = max(1, int(round(period_s * self.fs)))
        n_blocks = xs.size // block
        if n_blocks < 3:
            return {}, {}
        rng = np.random.default_rng(self.seed)
        # the ellipse of a replicate is fitted to every other SIPO point (the spread is
        # between cycles; within one the filtered points are redundant: the seed's FIR
        # spans 31 samples at 100 Hz), its expansion still sees every point
        every_other = np.arange(n_blocks * block) % 2 == 0
        draws = []
        for _ in range(self.n_boot):
            picks = rng.integers(0, n_blocks, n_blocks)
            idx = (picks[:, None] * block + np.arange(block)).ravel()
            try:
                draws.append(_estimate(xs[idx], i[idx], sipo[idx] & every_other, beta,
                                       start=fitted, tol=1e-8)[3])
            except MethodError:
                continue  # a resample that is not elliptic says nothing about the spread
        if len(draws) < 10:
            return {}, {}
        keys = list(draws[0])
        arr = np.array([[d[k] for k in keys] for d in draws])
        lo, hi = np.percentile(arr, [2.5, 97.5], axis=0)
        sd = arr.std(axis=0, ddof=1)
        return ({k: (float(lo[j]), float(hi[j])) for j, k in enumerate(keys)},
                {k: float(sd[j]) for j, k in enumerate(keys)})


def _estimate(xs: np.ndarray, i: np.ndarray, sipo: np.ndarray, beta: float, *,
              start: Ellipse | None = None, tol: float = 1e-14
              ) -> tuple[Ellipse, Ellipse, float, dict[str, float]]:
    """Steps 3-6: fit (from `start` if given, to `tol`), intercepts, expansion; ``Fc±, Fs±``
    [N] from ``beta`` [N/A]."""
    fitted = fit_ellipse(xs[sipo], i[sipo], start=start, tol=tol)
    expanded, scale = expand_to_contain(fitted, xs, i)
    lo, hi = fitted.intercepts_at_x(fitted.xc)
    lo_s, hi_s = expanded.intercepts_at_x(expanded.xc)
    params = {"Fc_pos": float(beta * abs(hi)), "Fc_neg": float(beta * abs(lo)),
              "Fs_pos": float(beta * abs(hi_s)), "Fs_neg": float(beta * abs(lo_s))}
    return fitted, expanded, scale, params
