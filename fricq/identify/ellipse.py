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

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from fricq.errors import MethodError
from fricq.identify._turns import encoder_step, near_turns, turn_zones
from fricq.identify.base import IdentificationResult, boot_interval, prepare
from fricq.io.recording import Recording
from fricq.physics.cartpole import rod_terms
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

__all__ = ["EllipseFit", "EllipseMethod", "corrected"]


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
    viscous : (float, float) or None
        ``(Fv_pos, Fv_neg)`` [N s/m] to take off the push before the fit (beyond the seed):
        the seed's ellipse assumes Coulomb + static friction only, and a viscous term widens
        the loop by ``Fv v`` where the cart moves fastest, so its ``Fc`` reads high. With
        the regression's ``Fv`` removed the loop is the one the seed's method expects; the
        result is then named ``ellipse_corrected`` (see :func:`corrected`).
    push : {"motor", "friction"}
        What is fitted against ``x``: the motor current (the seed), or the friction force
        the cart equation leaves, ``(beta i + F_rod - (M + M_rod) xdd) / beta`` in amperes
        (the regression's left-hand side): without the inertia and rod forces the sliding
        sides of the loop are the friction law itself.
    sliding_only : bool
        Fit only the SIPO points whose filter window spans no reversal or stop of the raw
        encoder (:mod:`fricq.identify._turns`): smeared stick-slip corners pull the fitted
        ellipse's top above the sliding level.
    cycle_expansion : bool
        Grow the ellipse by the median over periods of each period's largest radius, not
        until it holds every point: a cycle breaks away once per direction, so each period
        measures ``Fs`` once, and one noise spike no longer sets it.
    """

    fs: float = 100.0
    fir_order: int = ELLIPSE_FIR_ORDER
    fir_cutoff: float = ELLIPSE_FIR_CUTOFF
    sipo_fraction: float = 0.05
    segment: tuple[float, float] | None = None
    n_boot: int = 100
    seed: int = 0
    viscous: tuple[float, float] | None = None
    push: Literal["motor", "friction"] = "motor"
    sliding_only: bool = False
    cycle_expansion: bool = False
    name: str = field(default="ellipse", init=False)

    def identify(self, rec: Recording, rig: Rig) -> IdentificationResult:
        """Estimate ``Fc±, Fs±`` from the limit cycle of `rec`."""
        return self.fit(rec, rig).result

    def fit(self, rec: Recording, rig: Rig) -> EllipseFit:
        """Like :meth:`identify`, also returning points and ellipses."""
        p = prepare(rec, fs=self.fs, fir_order=self.fir_order, fir_cutoff=self.fir_cutoff)
        x, i, v = p.x, p.i, p.v
        method = "ellipse"
        if self.push == "friction":
            mech = rig.mechanics
            m_rod, f_rod = rod_terms(mech, p.theta, p.omega, pivot=False)
            i = (mech.beta * i + f_rod - (mech.M + m_rod) * p.a) / mech.beta
        if self.viscous is not None:
            # push minus the viscous force, per direction (Fv v has the sign of v)
            fv = np.where(v > 0, self.viscous[0], self.viscous[1])
            i = i - fv * v / rig.mechanics.beta
            method = "ellipse_corrected"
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
        if self.viscous is not None:
            diag["Fv_removed"] = {"Fv_pos": self.viscous[0], "Fv_neg": self.viscous[1]}
        if not reg.is_regular:
            why = reg.reason or f"regularity r = {reg.r:.3g} <= 1"
            res = IdentificationResult(method=method, status="inconclusive",
                                       reason=f"no regular oscillation: {why}",
                                       diagnostics=diag)
            return EllipseFit(res, x[sel], i[sel], np.zeros(0, bool), None, None)
        xs, is_, vs = x[sel], i[sel], v[sel]
        sipo = sipo_mask(vs, threshold=self.sipo_fraction * float(np.max(np.abs(vs))))
        if self.sliding_only:
            sipo &= ~self._near_turns(rec, p.t)[sel]
        beta = rig.mechanics.beta
        block = (int(round(reg.period_s * self.fs))
                 if self.cycle_expansion and reg.period_s else 0)
        fitted, expanded, scale, params = _estimate(xs, is_, sipo, beta, block=block)
        lo, hi = fitted.intercepts_at_x(fitted.xc)
        intervals, se, bias = self._bootstrap(xs, is_, sipo, beta, reg.period_s, fitted,
                                              params)
        warnings = [f"{k}: the bootstrap replicates sit to one side of the estimate (median "
                    f"{b:+.3g} N from it): the resampling measures a bias, the interval is "
                    "their spread about the estimate" for k, b in bias.items()]
        if hi <= 0 or lo >= 0:
            warnings.append("the ellipse does not straddle i = 0: the loop is offset, so the "
                            "intercepts measured from i = 0 are not friction levels")
        if bias:
            diag["bootstrap_bias"] = bias
        if self.cycle_expansion:
            # measured (docs/identify.md, benchmarks/bench_identify_coverage.py): the
            # filter rounds each stuck phase's peak push, so Fs reads low by a few per cent
            # that no resampling of the filtered loop can see
            diag["biased"] = {k: "low: the filter rounds the stuck-phase peaks (4-7 % on "
                              "simulated Karnopp limit cycles)" for k in ("Fs_pos", "Fs_neg")}
            # the fitted top of a nearly flat loop is off its level by a fraction of a per
            # cent to 2 % (measured), more than the periods scatter
            diag["biased"] |= {k: "structural: an ellipse's top over a flat-topped loop "
                               "(within 2 % on simulated Karnopp limit cycles)"
                               for k in ("Fc_pos", "Fc_neg")}
            warnings.append("Fs reads a few per cent low (4-7 % on simulated Karnopp limit "
                            "cycles): the filter rounds the stuck-phase peaks; the interval "
                            "is the spread between periods only")
        # the speed where the intercepts are read (the loop's centre line): a viscous term
        # widens the loop there by Fv times it
        centre = sipo & (np.abs(xs - fitted.xc) <= 0.1 * float(np.ptp(xs)))
        speed = float(np.median(np.abs(vs[centre]))) if centre.any() else 0.0
        diag |= {"expansion": float(100.0 * (scale - 1.0)), "n_sipo": int(sipo.sum()),
                 "speed_centre": speed,
                 "ellipse": {"xc": float(fitted.xc), "ic": float(fitted.yc),
                             "a": float(fitted.a), "b": float(fitted.b),
                             "phi": float(fitted.phi)}}
        res = IdentificationResult(method=method, status="ok", params=params,
                                   intervals=intervals, std_errors=se, diagnostics=diag,
                                   warnings=tuple(warnings))
        return EllipseFit(res, xs, is_, sipo, fitted, expanded)

    def _near_turns(self, rec: Recording, t: np.ndarray) -> np.ndarray:
        """Samples on grid `t` whose filter window spans a reversal or a stop of the raw
        encoder (as in :class:`fricq.identify.KarnoppLS`)."""
        count = encoder_step(rec.x)
        if count == 0:
            return np.zeros(t.size, dtype=bool)
        zones = turn_zones(rec.t, rec.x, count=count, min_gap_s=2.0 / self.fs)
        return near_turns(t, zones, half_s=(0.5 * self.fir_order + 0.5) / self.fs)

    def _bootstrap(self, xs: np.ndarray, i: np.ndarray, sipo: np.ndarray, beta: float,
                   period_s: float | None, fitted: Ellipse, params: dict[str, float]
                   ) -> tuple[dict[str, tuple[float, float]], dict[str, float],
                              dict[str, float]]:
        """Block bootstrap over whole oscillation periods (the points of one cycle are not
        independent): refit on cycles drawn with replacement, each from `fitted`. Returns
        the intervals (:func:`boot_interval`), standard errors and, for the parameters
        whose replicates sit to one side of the estimate, the bootstrap bias [N]."""
        if self.n_boot <= 0 or not period_s:
            return {}, {}, {}
        block = max(1, int(round(period_s * self.fs)))
        n_blocks = xs.size // block
        if n_blocks < 3:
            return {}, {}, {}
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
                                       start=fitted, tol=1e-8,
                                       block=block if self.cycle_expansion else 0)[3])
            except MethodError:
                continue  # a resample that is not elliptic says nothing about the spread
        if len(draws) < 10:
            return {}, {}, {}
        intervals, se, bias = {}, {}, {}
        for k in draws[0]:
            b = boot_interval(params[k], np.array([d[k] for d in draws]),
                              n_units=n_blocks)
            intervals[k], se[k] = (b.lo, b.hi), b.se
            if b.one_sided:
                bias[k] = b.bias
        return intervals, se, bias


def _estimate(xs: np.ndarray, i: np.ndarray, sipo: np.ndarray, beta: float, *,
              start: Ellipse | None = None, tol: float = 1e-14, block: int = 0
              ) -> tuple[Ellipse, Ellipse, float, dict[str, float]]:
    """Steps 3-6: fit (from `start` if given, to `tol`), intercepts, expansion; ``Fc±, Fs±``
    [N] from ``beta`` [N/A]. With `block` > 0 samples (one period) the expansion is the
    median over whole periods of each period's largest radius instead of the largest of
    all (at least 1)."""
    fitted = fit_ellipse(xs[sipo], i[sipo], start=start, tol=tol)
    x_lo, x_hi = float(np.min(xs)), float(np.max(xs))
    if not x_lo <= fitted.xc <= x_hi:
        # two nearly straight sides (a flat-topped loop): the best conic can be a far-off
        # ellipse whose centre line misses the loop; its intercepts say nothing
        msg = (f"the loop is not elliptic: the fitted ellipse's centre x = {fitted.xc:.3g} m "
               f"lies outside the loop ({x_lo:.3g} .. {x_hi:.3g} m)")
        raise MethodError(msg)
    n_blocks = xs.size // block if block > 0 else 0
    if n_blocks >= 3:
        radii = fitted.radius(xs[: n_blocks * block], i[: n_blocks * block])
        scale = max(1.0, float(np.median(radii.reshape(n_blocks, block).max(axis=1))))
        expanded = fitted.scaled(scale)
    else:
        expanded, scale = expand_to_contain(fitted, xs, i)
    lo, hi = fitted.intercepts_at_x(fitted.xc)
    lo_s, hi_s = expanded.intercepts_at_x(expanded.xc)
    params = {"Fc_pos": float(beta * abs(hi)), "Fc_neg": float(beta * abs(lo)),
              "Fs_pos": float(beta * abs(hi_s)), "Fs_neg": float(beta * abs(lo_s))}
    return fitted, expanded, scale, params


def corrected(method: EllipseMethod, viscous: tuple[float, float]) -> EllipseMethod:
    """The viscous-corrected variant of `method` (beyond the seed): the ellipse fitted to
    the friction force minus ``Fv v`` (`viscous` = ``(Fv_pos, Fv_neg)`` [N s/m] from the
    regression), on the cleanly sliding points, with the regression's filter (order 20,
    cut-off 0.2 at 100 Hz: the friction force holds an acceleration, which the seed's
    3 Hz filter would round off the stuck-phase peaks, reading ``Fs`` 9-14 % low).

    Measured in ``docs/identify.md``: on Karnopp limit cycles ``Fc`` within 0.2 % and
    ``Fs`` within 5 %, where the seed's form reads ``Fc`` 35-70 % high.
    """
    return replace(method, viscous=viscous, push="friction", sliding_only=True,
                   cycle_expansion=True, fir_order=20, fir_cutoff=0.2)
