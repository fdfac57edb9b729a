"""Karnopp least squares with the velocity-threshold sweep (METHODS.md section 3.3).

From the cart equation with the rod substituted (the corrected seed eq. 3.4)::

    Delta = F_e + F_rod - (M + M_rod) xdd = Fc_d sgn(xdot) + Fv_d xdot    (|xdot| > DV)

with ``F_rod`` and ``M_rod`` from :func:`fricq.physics.rod_terms` (pivot term left out).
``--estimate-mass`` moves ``M xdd`` to the right-hand side as a regressor, ``--offset`` adds
a constant force. The threshold sweep and its two scores are in :mod:`._regression`;
confidence intervals come from a moving-block bootstrap over time blocks (the residuals are
autocorrelated, so the textbook least-squares errors would be too small).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from fricq._typing import BoolArray, FloatArray, IntArray
from fricq.errors import MethodError
from fricq.identify._rate import choose_rate
from fricq.identify._regression import Sweep, _design, block_sums, sweep_thresholds
from fricq.identify._turns import encoder_step, near_turns, turn_zones
from fricq.identify.base import (
    IdentificationResult,
    Prepared,
    _resampled,
    boot_interval,
    prepare,
)
from fricq.io.recording import Recording
from fricq.physics.cartpole import rod_terms
from fricq.rig import Rig
from fricq.signal import derivative, fir_lowpass

__all__ = ["KarnoppFit", "KarnoppLS"]

#: A log shorter than this many bootstrap blocks is cut into this many shorter blocks.
MIN_BLOCKS = 8
#: Shortest block [s] of the intervals' bootstrap: the residual of a swinging joint or a
#: hunting cart stays correlated over a fraction of its period (BAM: 0.75 s).
MIN_BLOCK_S = 0.25


def poorly_identified(name: str, estimate: float, interval: tuple[float, float]) -> str:
    """The warning for a parameter whose 95 % `interval` is wider than its `estimate` is
    large (same unit), or ``""``."""
    lo, hi = interval
    if estimate != 0 and hi - lo > abs(estimate):
        return f"{name} is poorly identified (95 % interval {lo:.4g} .. {hi:.4g})"
    return ""


@dataclass(frozen=True, slots=True, eq=False)
class KarnoppFit:
    """A Karnopp regression with what the plots and the Fs search need."""

    result: IdentificationResult
    sweep: Sweep
    prepared: Prepared
    delta: FloatArray
    used: BoolArray


@dataclass(frozen=True, slots=True)
class KarnoppLS:
    """Karnopp least squares on a closed-loop (or any) log.

    Parameters
    ----------
    fs : float or None
        Analysis rate [Hz] (the seed: 100); None (default) chooses it from the log's rate,
        encoder count and speed (:func:`fricq.identify._rate.choose_rate`).
    fir_order, fir_cutoff : int, float
        Zero-phase FIR low-pass before differentiating (cut-off normalised to Nyquist). The
        default, order 20 at 0.2 (10 Hz at 100 Hz), is measured in ``docs/identify.md``; the
        seed's order 60 at 0.004 smears the stick-slip transitions and biases Fc by 30 %
        on a quantised simulation.
    n_thresholds, Z : int
        ``S`` and ``Z`` of the sweep ``dv(s) = (s / Z) max|v|``; the default reaches 40 %
        of the top speed, where the regression's error has its minimum on the limit-cycle
        logs measured in ``docs/identify.md``.
    estimate_mass : bool
        Estimate the cart (axis) mass ``M`` [kg] as a regressor.
    offset : bool
        Report a constant force term [N] (``Delta = ... + offset``, e.g. a tilted rail or
        a current-sensor offset) beside one symmetric Coulomb level. A constant is
        collinear with direction-dependent Coulomb friction, so this is the same fit
        reparametrised: ``Fc = (Fc_pos + Fc_neg) / 2`` (reported as both ``Fc_pos`` and
        ``Fc_neg``) and ``offset = (Fc_pos - Fc_neg) / 2``.
    gravity : bool
        Estimate the gravity load ``mgl sin(x)`` [N m] of an unbalanced arm on a rotary
        joint (``x`` in rad, 0 hanging down; ``mgl`` reported in N m).
    n_boot : int
        Block-bootstrap replicates for the intervals (0: none).
    block_s : float
        Bootstrap block length [s]; a log of fewer than :data:`MIN_BLOCKS` blocks of it
        (the real servo runs of 4-6 s) is cut into that many shorter blocks, and with
        blocks under :data:`MIN_BLOCK_S` there is no interval (a warning says why).
    seed : int
        Seed of the bootstrap.
    edge_s : float
        Time dropped at each end, where the filter sees padding [s].
    dv : float or None
        A fixed velocity threshold [m/s] instead of the sweep's choice (the seed picked
        ``DV = 0.004`` by eye); ``0`` uses every moving sample, as the EMPS reference
        (IDIM-LS) does.
    guard_turns : bool
        Leave out the samples whose filter window spans a reversal or a stop of the raw
        encoder (:mod:`fricq.identify._turns`): their smeared velocity is no sliding speed.
        Not applied (a warning says so) when the regression fails without them (a
        swinging pendulum or a slow servo logged near its analysis rate is mostly turns).
    parallel : bool
        Parallel filtering of the friction regressors: the Coulomb and viscous columns are
        built sample by sample and low-passed by the same FIR as the force, instead of
        ``sgn`` and ``v`` of the filtered velocity (which the filtered force does not
        follow across a reversal). Off: the seed's regression.
    delay : bool
        Also estimate a delay ``d`` [s] between the logged command and the force: the
        force at ``t`` is ``beta i(t - d)``, about ``beta i(t) - d beta di/dt``, so ``d``
        is the coefficient of the column ``beta di/dt`` (the filtered force's derivative)
        in the final least squares, reported as ``command_delay_s``. A closed loop's
        command follows the state, so an unmodelled delay (a current loop's lag) leaks
        into ``Fv`` and ``Fc``: a command planted 1-4 ms late on the bundled log biases Fv
        by -2 ... -7 %, which this removes (the delay found within 12 %). Off by default:
        on logs without a planted delay it helps on some chains and hurts on others (the
        independent plant's light cart at 1 kHz: Fv- max error 13.5 -> 6.8 %; its
        decimated 2 kHz/4 chain 11.5 -> 15.9 %; EMPS moves 1 % away from the published
        model and predicts its held-out half worse); docs/identify.md, "The independent
        plant's light rig".
    select : {"ise", "mse"}
        How the sweep picks the threshold of the estimate. ``"ise"`` (default): least
        integral squared error of the whole Karnopp model over every sample, the same
        threshold as ``DV``. ``"mse"``: least mean squared error of the regression's own
        samples, which prefers fast, cleanly sliding samples (on noise-free data it
        removes the derivative error at the break-aways; on real data whose friction is
        not exactly Coulomb + viscous it drifts to the fastest samples).
    """

    fs: float | None = None
    fir_order: int = 20
    fir_cutoff: float = 0.2
    n_thresholds: int = 400
    Z: int = 1000
    estimate_mass: bool = False
    offset: bool = False
    gravity: bool = False
    n_boot: int = 300
    block_s: float = 2.0
    seed: int = 0
    edge_s: float = 0.5
    dv: float | None = None
    select: str = "ise"
    guard_turns: bool = True
    parallel: bool = True
    delay: bool = False
    name: str = field(default="karnopp_ls", init=False)

    def identify(self, rec: Recording, rig: Rig) -> IdentificationResult:
        """Estimate ``Fc±, Fv±, DV`` (and ``M``, ``offset``, ``mgl``) from `rec`."""
        return self.fit(rec, rig).result

    def fit(self, rec: Recording, rig: Rig) -> KarnoppFit:
        """Like :meth:`identify`, also returning the sweep and the prepared data."""
        mech = rig.mechanics
        if mech.has_rod and rec.theta is None:
            msg = ("the rig has a rod (m > 0) but the log has no angle; use a rig with "
                   "m = 0 for a plain axis")
            raise MethodError(msg, source=rec.source)
        if self.fs is None:
            choice = choose_rate(rec)
            rate, rule = choice.rate, choice.rule
        else:
            rate, rule = float(self.fs), "given (--rate)"
        p = prepare(rec, fs=rate, fir_order=self.fir_order, fir_cutoff=self.fir_cutoff)
        m_rod, f_rod = rod_terms(mech, p.theta, p.omega, pivot=False)
        force = mech.beta * p.i + f_rod
        shared, names = [], []
        if self.estimate_mass:
            shared.append(p.a)
            names.append("M")
            y = force - m_rod * p.a
        else:
            y = force - (mech.M + m_rod) * p.a
        if self.gravity:
            shared.append(np.sin(p.x))
            names.append("mgl")
        inner = (p.t >= p.t[0] + self.edge_s) & (p.t <= p.t[-1] - self.edge_s)
        near = self._near_turns(rec, p) if self.guard_turns else np.zeros(p.t.size, bool)
        m_eff = (mech.M + m_rod) * p.a
        all_shared = np.column_stack(shared) if shared else None
        guard_note = ""
        keep = inner & ~near
        try:
            sweep = self._sweep(y, p, keep, all_shared, names, m_eff)
        except MethodError as err:
            if not np.any(near):
                raise
            guard_note = (f"the regression failed on the samples away from the turns "
                          f"({err.message}); the turn guard was not applied")
            near = np.zeros(p.t.size, bool)
            keep = inner
            sweep = self._sweep(y, p, keep, all_shared, names, m_eff)
        sh = all_shared[keep] if all_shared is not None else None
        used = _used_mask(p.v[keep], sweep)
        design = None
        parallel = self._parallel(rec, rate, p.v)
        friction = parallel if parallel is not None else (
            _design(p.v, np.zeros((p.v.size, 0))) if self.delay else None)
        delay_s = None
        if friction is not None:
            # the sweep chose the samples and DV; the estimate is the least squares of the
            # force on the shared and the (parallel-filtered) friction columns, and on the
            # force's derivative for the command's delay
            cols = ([] if sh is None else [sh]) + [friction[keep]]
            if self.delay:
                cols.append((mech.beta * derivative(p.i, fs=p.fs))[keep, None])
            design = np.column_stack(cols)
            sweep = _refit(sweep, design, y[keep], used)
            if self.delay:
                delay_s = float(sweep.estimate[-1])
                sweep = replace(sweep, estimate=sweep.estimate[:-1])
        result = self._result(sweep, y[keep], p.v[keep], sh, used, p, design)
        result.diagnostics.update({"rate_hz": p.fs, "rate_rule": rule,
                                   "n_near_turns": int(np.count_nonzero(near)),
                                   "parallel_filtering": parallel is not None})
        if delay_s is not None:
            result.diagnostics["command_delay_s"] = delay_s
        if guard_note:
            result = replace(result, warnings=(*result.warnings, guard_note))
        return KarnoppFit(result=result, sweep=sweep, prepared=p, delta=y, used=keep)

    def _sweep(self, y: FloatArray, p: Prepared, keep: BoolArray, shared: FloatArray | None,
               names: list[str], m_eff: FloatArray) -> Sweep:
        """The threshold sweep on the samples in `keep`, its estimate selected."""
        if self.select not in ("ise", "mse"):
            msg = f"select must be 'ise' or 'mse', got {self.select!r}"
            raise MethodError(msg)
        sh = shared[keep] if shared is not None else None
        sweep = sweep_thresholds(y[keep], p.v[keep], shared=sh, shared_names=tuple(names),
                                 n_thresholds=self.n_thresholds, Z=self.Z,
                                 stick_residual=m_eff[keep], fixed=self.dv)
        return sweep.with_selection(sweep.band) if self.select == "ise" else sweep

    def _parallel(self, rec: Recording, rate: float, p_v: FloatArray
                  ) -> FloatArray | None:
        """The friction columns ``Fc_pos, Fv_pos, Fc_neg, Fv_neg`` (``[1, v]`` per
        direction) built sample by sample on the analysis grid, then low-passed by the FIR
        like the force (parallel filtering), shape (n, 4) [1, m/s]; None without a filter
        or with ``parallel`` off.

        The FIR low-passes the force; its friction part is then the *filtered*
        ``Fc sgn(v) + Fv v``, not that law of the filtered velocity: across a reversal the
        filtered force passes smoothly between ``-Fc`` and ``+Fc`` while ``sgn`` of the
        filtered velocity jumps (parallel filtering, Gautier 1997; the EMPS reference
        decimates its sign column with the force). The other columns (acceleration, the
        rod's terms) are linear in the filtered signals or slow, and stay as they are.
        Stuck phases, where the friction is the holding force that no column follows, are
        left out by the turn guard (a quantised encoder) and the threshold; zeroing them
        on both sides before the filter was tried and lost accuracy on the independent
        plant's undecimated logs.
        """
        if not self.parallel or self.fir_order <= 0:
            return None
        _, g = _resampled(rec, float(rate))  # the grid prepare() filtered (cached)
        v = g["v"]
        pos, still = v > 0, v == 0
        # the filter is linear and passes a constant unchanged, so the negative side
        # follows from the positive one: 1[v<0] = 1 - 1[v>0] - 1[v=0], v 1[v<0] = v - v 1[v>0]
        # (and FIR(v) is the prepared velocity): two or three filtered columns, not four
        cols = [pos * 1.0, v * pos] + ([still * 1.0] if np.any(still) else [])
        filt = fir_lowpass(np.column_stack(cols), order=self.fir_order,
                           cutoff=self.fir_cutoff, axis=0)
        f_still = filt[:, 2] if filt.shape[1] > 2 else 0.0
        f_pos, f_vpos = filt[:, 0], filt[:, 1]
        out = np.column_stack([f_pos, f_vpos, -(1.0 - f_pos - f_still), p_v - f_vpos])
        return np.ascontiguousarray(out, dtype=np.float64)

    def _near_turns(self, rec: Recording, p: Prepared) -> BoolArray:
        """Analysis samples whose filter window spans a reversal or a stop of the raw
        encoder (:mod:`._turns`); none when the position is not quantised."""
        count = encoder_step(rec.x)
        if count == 0:
            return np.zeros(p.t.size, dtype=bool)
        zones = turn_zones(rec.t, rec.x, count=count, min_gap_s=2.0 / p.fs)
        half = (0.5 * self.fir_order + 0.5) / p.fs
        return near_turns(p.t, zones, half_s=half)

    def _result(self, sweep: Sweep, y: FloatArray, v: FloatArray, sh: FloatArray | None,
                used: BoolArray, p: Prepared, design: FloatArray | None = None
                ) -> IdentificationResult:
        names, values = self._public(sweep.names, sweep.estimate)
        est = dict(zip(names, values.tolist(), strict=True))
        warnings: list[str] = []
        for side in ("pos", "neg"):
            for kind in ("Fc", "Fv"):
                if est[f"{kind}_{side}"] < 0:
                    warnings.append(f"{kind}_{side} came out negative "
                                    f"({est[f'{kind}_{side}']:.4g}): not a friction magnitude")
        intervals, se, cond, bias, blocks = self._bootstrap(sweep, y, v, sh, used, p, est,
                                                            design)
        if not intervals and self.n_boot > 0:
            warnings.append(blocks["no_interval"])
        for k, b in bias.items():
            warnings.append(f"{k}: the bootstrap replicates sit to one side of the estimate "
                            f"(median {b:+.3g} from it): the interval is their spread about "
                            "the estimate")
        # DV where the whole Karnopp model (stuck inside the band, sliding outside) fits
        # every sample best; the plateau of the estimates is reported beside it
        est["DV"] = float(min(sweep.thresholds[list(sweep.band)]))
        warnings += [w for k, iv in intervals.items() if (w := poorly_identified(k, est[k], iv))]
        if cond > 1e8:
            warnings.append(f"the regression is ill-conditioned (condition number {cond:.3g})")
        diagnostics = {
            "threshold_pos": float(sweep.thresholds[sweep.selected[0]]),
            "threshold_neg": float(sweep.thresholds[sweep.selected[1]]),
            "n_samples_pos": int(sweep.n[0, sweep.selected[0]]),
            "n_samples_neg": int(sweep.n[1, sweep.selected[1]]),
            "condition_number": cond,
            "plateau_start": plateau_start(sweep, se),
            "fs_hz": p.fs,
            "fir": {"order": self.fir_order, "cutoff": self.fir_cutoff},
            "bootstrap_blocks": {k: blocks[k] for k in ("n", "block_s")},
        }
        return IdentificationResult(method="karnopp_ls", status="ok", params=est,
                                    intervals=intervals, std_errors=se,
                                    diagnostics=diagnostics, warnings=tuple(warnings))

    def _public(self, names: tuple[str, ...], values: FloatArray
                ) -> tuple[tuple[str, ...], FloatArray]:
        """The regression's coefficients (last axis of `values`) as reported: with
        ``offset``, one symmetric Coulomb level and the offset."""
        if not self.offset:
            return names, values
        pos, neg = names.index("Fc_pos"), names.index("Fc_neg")
        out = np.array(values, dtype=float, copy=True)
        fc = 0.5 * (out[..., pos] + out[..., neg])
        off = 0.5 * (out[..., pos] - out[..., neg])
        out[..., pos], out[..., neg] = fc, fc
        return (*names, "offset"), np.concatenate([out, off[..., None]], axis=-1)

    def _bootstrap(self, sweep: Sweep, y: FloatArray, v: FloatArray, sh: FloatArray | None,
                   used: BoolArray, p: Prepared, est: dict[str, float],
                   design: FloatArray | None = None
                   ) -> tuple[dict[str, tuple[float, float]], dict[str, float], float,
                              dict[str, float], dict[str, Any]]:
        # blocks of block_s, or MIN_BLOCKS shorter ones on a short log: a rough interval
        # from 8 blocks beats none (BAM's 6 s runs, DFKI's 3.9 s log had none at 2 s)
        block_s = min(self.block_s, v.size / p.fs / MIN_BLOCKS)
        n_per_block = max(1, int(round(block_s * p.fs)))
        blocks = np.arange(v.size) // n_per_block
        n_blocks = int(blocks[-1]) + 1
        info: dict[str, Any] = {"n": n_blocks, "block_s": round(n_per_block / p.fs, 4),
                                "no_interval": ""}
        if design is None:
            A_b, g_b = block_sums(y, v, sh, used, blocks, n_blocks)
        else:
            A_b, g_b = _design_block_sums(design, y, used, blocks, n_blocks)
        A = A_b.sum(axis=0)
        scale = np.sqrt(np.maximum(np.diag(A), 1e-300))
        cond = float(np.linalg.cond(A / np.outer(scale, scale)))
        if self.n_boot <= 0 or block_s < MIN_BLOCK_S:
            info["no_interval"] = (
                f"no intervals: the regression's {v.size / p.fs:.3g} s of samples make "
                f"blocks of {block_s:.3g} s, shorter than the {MIN_BLOCK_S} s a block "
                "bootstrap needs to keep the residual's correlation")
            return {}, {}, cond, {}, info
        rng = np.random.default_rng(self.seed)
        counts = rng.multinomial(n_blocks, np.full(n_blocks, 1.0 / n_blocks), size=self.n_boot)
        A_s = np.einsum("rb,bjk->rjk", counts.astype(float), A_b)
        g_s = counts.astype(float) @ g_b
        ok = np.linalg.cond(A_s) < 1e12
        if np.count_nonzero(ok) < 10:
            # too few solvable resamples (a cart that barely slides): no honest interval
            info["no_interval"] = ("no intervals: too few bootstrap resamples of the "
                                   "regression are solvable (the log hardly slides)")
            return {}, {}, cond, {}, info
        boot = np.linalg.solve(A_s[ok], g_s[ok][..., None])[..., 0]
        # a delay column sits after the named parameters
        names, boot = self._public(sweep.names, boot[:, : len(sweep.names)])
        intervals, se, bias = {}, {}, {}
        for j, k in enumerate(names):
            b = boot_interval(est[k], boot[:, j], n_units=n_blocks)
            intervals[k], se[k] = (b.lo, b.hi), b.se
            if b.one_sided:
                bias[k] = b.bias
        return intervals, se, cond, bias, info


def plateau_start(sweep: Sweep, se: dict[str, float], *, rel_tol: float = 0.01) -> float:
    """Smallest threshold [m/s] from which both directions' Coulomb estimates stay on the
    plateau of the selected estimate (the seed picked ``DV`` from this plateau by eye).

    On the plateau every estimate between the threshold and the selected one lies within
    ``max(2 SE, rel_tol |Fc|)`` of the selected estimate; below ``DV`` stuck samples pull
    the estimates away (seed Fig. 3.8).
    """
    starts = []
    for d, side in enumerate(("pos", "neg")):
        j = sweep.names.index(f"Fc_{side}")
        sel = sweep.selected[d]
        ref = sweep.estimates[sel, j]  # the sweep's own (a parallel refit moves estimate)
        tol = max(2.0 * se.get(f"Fc_{side}", 0.0), rel_tol * abs(ref))
        off = ~(np.abs(sweep.estimates[: sel + 1, j] - ref) <= tol)
        # the plateau begins after the last threshold that is off it
        k = int(np.nonzero(off)[0][-1]) + 1 if np.any(off) else 0
        starts.append(float(sweep.thresholds[min(k, sel)]))
    return max(starts)


def _used_mask(v: FloatArray, sweep: Sweep) -> BoolArray:
    thr_pos = sweep.thresholds[sweep.selected[0]]
    thr_neg = sweep.thresholds[sweep.selected[1]]
    return ((v > 0) & (v > thr_pos)) | ((v < 0) & (-v > thr_neg))


def describe(fit: KarnoppFit) -> dict[str, Any]:
    """Arrays for the sweep figure (estimates and scores against the threshold)."""
    s = fit.sweep
    return {"thresholds": s.thresholds, "estimates": s.estimates, "names": s.names,
            "mse": s.mse, "ise": s.ise}


def _refit(sweep: Sweep, design: FloatArray, y: FloatArray, used: BoolArray) -> Sweep:
    """`sweep` with its estimate replaced by least squares on `design` over `used`."""
    X, b = design[used], y[used]
    scale = np.sqrt(np.maximum(np.sum(X * X, axis=0), 1e-300))
    sol, *_ = np.linalg.lstsq(X / scale, b, rcond=None)
    return replace(sweep, estimate=np.asarray(sol / scale, dtype=np.float64))


def _design_block_sums(design: FloatArray, y: FloatArray, used: BoolArray,
                       blocks: IntArray, n_blocks: int) -> tuple[FloatArray, FloatArray]:
    """Per-block ``sum phi phi^T`` and ``sum phi y`` of the rows of `design` in `used`."""
    X, b, k = design[used], y[used], blocks[used]
    p = X.shape[1]
    A = np.zeros((n_blocks, p, p))
    g = np.zeros((n_blocks, p))
    order = np.argsort(k, kind="stable")  # the blocks are time blocks: already sorted
    X, b, k = X[order], b[order], k[order]
    edges = np.searchsorted(k, np.arange(n_blocks + 1))
    for j in range(n_blocks):  # one small product per block, no (n, p, p) temporary
        lo, hi = edges[j], edges[j + 1]
        if hi > lo:
            A[j] = X[lo:hi].T @ X[lo:hi]
            g[j] = X[lo:hi].T @ b[lo:hi]
    return A, g
