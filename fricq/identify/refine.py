"""Output-error refinement of the regression by its k-step prediction error.

The Karnopp regression (:mod:`fricq.identify.karnopp_ls`) is an equation-error fit: it
minimises the force residual of differentiated, filtered positions, sample by sample. When
the friction is not exactly Coulomb + viscous (a real axis), a model that fits the force
best is not the one that predicts the motion best: the force residual weighs every sample
alike, the motion integrates the force error over the window it acts in. The standard step
after an inverse-model least squares (Janot, Gautier et al.: DIDIM, IDIM-OEM) is to refine
the parameters by the output error of a simulation, started from the regression.

Here the output is the position ``k`` samples ahead (:func:`fricq.physics.plant.
k_step_prediction`): from every ``k``-th sample the plant starts at the measured state and
is driven by the logged command (multiple shooting, so the loop's stiffness and one
mistimed stop cannot drown the rest). ``Fc±``, ``Fv±`` (and the inertia and gravity load
when the regression estimated them) minimise the RMS of those errors over the recording
given; ``DV`` stays the regression's. The intervals are cluster-robust sandwich intervals
over blocks of windows (neighbouring windows share the model error, so the textbook
Gauss-Newton errors would be too small).

A second fit then tries the Stribeck curve (``Fs±`` at rest, one ``vs``) and keeps it
where the record supports it (the interval of ``Fs - Fc`` excludes 0): a real contact's
friction need not jump to its sliding level at the first micrometre.

Measured (``docs/identify.md``, ``docs/realdata.md``): on the EMPS record, fitted on one
half and scored on the other, the 50 ms prediction error drops from 14.3 to 13.8 um
(Coulomb + viscous) and to 11.6 um with the Stribeck curve the halves support (friction
at rest 15-17 N, sliding 21-22 N; the published model: 13.8 um).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.optimize
from scipy import stats

from fricq._typing import FloatArray
from fricq.choices import REFINE_MODES  # none; k-step error with or without a Stribeck curve
from fricq.errors import MethodError, UsageError, check_choice
from fricq.io.recording import Recording
from fricq.physics.plant import k_step_prediction, measured_velocity
from fricq.rig import FrictionParams, Rig

__all__ = ["REFINE_MODES", "Refinement", "check_refine", "refine_kstep"]



def check_refine(refine: str, horizon_s: float) -> None:
    """Refuse an unknown refinement or a horizon [s] that is not finite and positive.

    Raises
    ------
    UsageError
        With a one-line message naming the bad value.
    """
    check_choice("refine", refine, REFINE_MODES)
    if not (isinstance(horizon_s, (int, float)) and math.isfinite(horizon_s)
            and horizon_s > 0):
        msg = f"the refine horizon must be a finite number of seconds > 0, got {horizon_s!r}"
        raise UsageError(msg)

# Friction and inertia first, then the extra gravity load; the order of the report.
_FRICTION = ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg")


@dataclass(frozen=True, slots=True)
class Refinement:
    """The regression's parameters refined by the k-step prediction error.

    Attributes
    ----------
    params : dict of str to float
        Refined ``Fc±`` [N or N m], ``Fv±`` [N s/m or N m s/rad], and ``M`` [kg or kg m^2]
        and ``mgl`` [N m] when they were free; the regression's other values unchanged.
    intervals : dict of str to (float, float)
        95 % cluster-robust intervals of the free parameters, same units.
    std_errors : dict of str to float
        Their standard errors.
    free : tuple of str
        The refined parameters.
    horizon_s : float
        Prediction horizon [s] (``k`` samples of the recording).
    k : int
        Samples per window.
    n_windows : int
        Predictions the fit used.
    rmse_before, rmse_after : float
        RMS prediction error [m or rad] of the regression and of the refinement on the
        recording given (in-sample: the held-out score is the caller's).
    n_evaluations : int
        k-step simulations of the whole recording the optimiser ran.
    converged : bool
        The optimiser stopped on its tolerances, not its evaluation budget.
    model : str
        ``"coulomb"`` (Coulomb + viscous, the regression's form) or ``"stribeck"`` (the
        Stribeck curve: ``Fs±`` [N or N m] the friction at rest and ``vs`` [m/s or rad/s]
        are in `params`).
    stribeck : dict or None
        The Stribeck fit when it was tried: whether the record supports it, its RMS error
        and the 95 % intervals of ``Fs - Fc`` per direction [N or N m].
    """

    params: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    std_errors: dict[str, float]
    free: tuple[str, ...]
    horizon_s: float
    k: int
    n_windows: int
    rmse_before: float
    rmse_after: float
    n_evaluations: int
    converged: bool
    model: str = "coulomb"
    stribeck: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready diagnostics (``identify``'s ``karnopp_ls.refine``)."""
        return {"method": "kstep", "horizon_s": self.horizon_s, "k": self.k,
                "n_windows": self.n_windows, "free": list(self.free),
                "kstep_rmse_before": self.rmse_before, "kstep_rmse_after": self.rmse_after,
                "n_evaluations": self.n_evaluations, "converged": self.converged,
                "model": self.model, "stribeck": self.stribeck}


def _model_rig(rig: Rig, theta: Mapping[str, float], base_mgl: float) -> Rig:
    mech = rig.mechanics
    if "M" in theta:
        field = "J" if mech.kind == "rotary" else "M"
        mech = replace(mech, **{field: theta["M"]})  # type: ignore[arg-type]
    if "mgl" in theta:
        mech = replace(mech, mgl=base_mgl + theta["mgl"])
    return replace(rig, mechanics=mech)


def _friction(theta: Mapping[str, float], dv: float) -> FrictionParams:
    fc_p, fc_n = theta["Fc_pos"], theta["Fc_neg"]
    if "dFs_pos" in theta:
        # the Stribeck curve: friction Fs at rest, Fc beyond a few vs (Fs may be below Fc:
        # a contact whose friction grows with speed at first, as on the EMPS ball screw)
        return FrictionParams(model="stribeck", Fc_pos=fc_p, Fc_neg=fc_n,
                              Fs_pos=max(fc_p + theta["dFs_pos"], 0.0),
                              Fs_neg=max(fc_n + theta["dFs_neg"], 0.0),
                              Fv_pos=theta["Fv_pos"], Fv_neg=theta["Fv_neg"], DV=dv,
                              vs=theta["vs"])
    # Coulomb + viscous, the regression's form: no static friction
    return FrictionParams(model="coulomb", Fc_pos=fc_p, Fc_neg=fc_n, Fs_pos=fc_p,
                          Fs_neg=fc_n, Fv_pos=theta["Fv_pos"], Fv_neg=theta["Fv_neg"], DV=dv)


@dataclass(frozen=True, slots=True)
class _Fit:
    """One least-squares fit of the k-step errors: the free parameters' names and values,
    their standard errors, the RMS error before and after [m or rad], the block count."""

    free: tuple[str, ...]
    theta: FloatArray
    cov: FloatArray
    n_blocks: int
    rmse_before: float
    rmse_after: float
    n_windows: int
    n_evaluations: int
    converged: bool

    def se(self, weights: Mapping[str, float]) -> float:
        """Standard error of ``sum(w_n theta_n)`` (NaN when undetermined)."""
        w = np.array([weights.get(n, 0.0) for n in self.free])
        return float(np.sqrt(max(float(w @ self.cov @ w), 0.0)))

    def value(self, weights: Mapping[str, float]) -> float:
        w = np.array([weights.get(n, 0.0) for n in self.free])
        return float(w @ self.theta)

    def interval(self, weights: Mapping[str, float]) -> tuple[float, float]:
        """95 % interval of ``sum(w_n theta_n)`` (Student quantile over the blocks)."""
        q = float(stats.t.ppf(0.975, max(self.n_blocks - 1, 1)))
        v, e = self.value(weights), self.se(weights)
        return (v - q * e, v + q * e)


def _fit(rec: Recording, rig: Rig, start: Mapping[str, float], lower: Mapping[str, float],
         dv: float, k: int, stride: int, *, block_s: float, max_evaluations: int,
         n_sub: int, scale: Mapping[str, float] | None = None) -> _Fit:
    """Least squares of the k-step errors over the parameters of `start` (bounded below
    by `lower`, unbounded where absent; `scale`: the optimiser's scale of a parameter
    that starts at 0, else its start)."""
    free = tuple(start)
    base_mgl = rig.mechanics.mgl
    lo = np.array([lower.get(n, -np.inf) for n in free])
    theta0 = np.maximum(np.array([float(start[n]) for n in free]), lo + 1e-12)

    def residual(theta: FloatArray) -> FloatArray:
        th = dict(zip(free, theta.tolist(), strict=True))
        meas, pred = k_step_prediction(_model_rig(rig, th, base_mgl), rec, k,
                                       friction=_friction(th, dv), n_sub=n_sub,
                                       stride=stride)
        r = pred - meas
        # a diverged window (a far-off trial inertia) is a large error, not a crash
        return np.where(np.isfinite(r), r, 1e3 * float(np.ptp(rec.x)) + 1.0)

    x_scale = np.maximum(np.array([(scale or {}).get(n, abs(v))
                                   for n, v in zip(free, theta0, strict=True)]), 1e-6)
    try:
        r0 = residual(theta0)
        # the optimiser's tolerances are absolute on the gradient: errors of a few um
        # would stop it at the start, so it sees them relative to the regression's
        unit = max(float(np.sqrt(np.mean(r0 ** 2))), 1e-300)
        sol = scipy.optimize.least_squares(lambda th: residual(th) / unit, theta0,
                                           bounds=(lo, np.inf), x_scale=x_scale,
                                           diff_step=1e-3, max_nfev=max_evaluations)
    except MethodError as err:
        msg = f"the k-step refinement failed: {err.message}"
        raise MethodError(msg, source=rec.source) from err
    r = np.asarray(sol.fun, dtype=float) * unit
    jac = np.asarray(sol.jac, dtype=float) * unit
    cov, n_blocks = _sandwich_cov(jac, r, rec, stride, block_s)
    return _Fit(free=free, theta=np.asarray(sol.x, dtype=float), cov=cov, n_blocks=n_blocks,
                rmse_before=float(np.sqrt(np.mean(r0 ** 2))),
                rmse_after=float(np.sqrt(np.mean(r ** 2))), n_windows=int(r.size),
                n_evaluations=int(sol.nfev), converged=bool(sol.status > 0))


def _excess_supported(fit: _Fit) -> bool:
    """The record supports a Stribeck term: the 95 % interval of ``Fs - Fc`` excludes 0
    in at least one direction."""
    for side in ("pos", "neg"):
        lo, hi = fit.interval({f"dFs_{side}": 1.0})
        if np.isfinite(lo) and (lo > 0.0 or hi < 0.0):
            return True
    return False


def refine_kstep(rec: Recording, rig: Rig, params: Mapping[str, float], *,
                 horizon_s: float = 0.05, block_s: float = 2.0, max_evaluations: int = 400,
                 n_sub: int = 8, overlap: int = 1, stribeck: bool = True) -> Refinement:
    """Refine ``Fc±, Fv±`` (and ``M``, ``mgl`` if present) by the k-step prediction error.

    With `stribeck`, a second fit adds the Stribeck curve ``[Fc + (Fs - Fc)
    exp(-(v/vs)^2)] sgn(v) + Fv v`` (``Fs±`` the friction at rest, one ``vs`` [m/s or
    rad/s]); it is kept when the 95 % interval of ``Fs - Fc`` excludes 0 in a direction
    and it predicts the recording better, else the Coulomb + viscous fit is returned.

    Parameters
    ----------
    rec : Recording
        The recording the regression was fitted on, as logged (command in the rig's input
        unit), not the force view.
    rig : Rig
        A plain-axis or rotary rig (its drive, gravity load and controller period).
    params : mapping
        The regression's estimates: ``Fc_pos, Fc_neg, Fv_pos, Fv_neg, DV`` [SI], and
        ``M`` (the axis mass or joint inertia) and ``mgl`` (gravity load beyond the rig's)
        when estimated; those present are refined, the rest kept.
    horizon_s : float
        Prediction horizon [s].
    block_s : float
        Length [s] of the blocks of windows the intervals treat as independent.
    max_evaluations : int
        Budget of k-step simulations of the recording (per fit).
    n_sub : int
        Integration sub-steps per controller period.
    overlap : int
        Windows started per horizon (1: every ``k``-th sample, the windows of
        :func:`fricq.validate.validate`'s score; more use more of the record).
    stribeck : bool
        Also try the Stribeck curve (above).

    Raises
    ------
    MethodError
        On a cart rig (the plant with a rod under state feedback has no k-step model
        here), a recording shorter than three windows, or a failed simulation.
    """
    if rig.mechanics.kind == "cart":
        msg = ("the k-step refinement needs a plain axis or a rotary joint (a cart with a "
               "rod has no k-step plant model)")
        raise MethodError(msg, source=rec.source)
    k = max(1, int(round(horizon_s / rec.sample_time)))
    if rec.t.size < 3 * k + 1:
        msg = (f"the k-step refinement needs at least 3 windows of {horizon_s:g} s "
               f"({rec.duration:.3g} s given)")
        raise MethodError(msg, source=rec.source)
    stride = max(1, k // max(1, overlap))
    free = tuple(n for n in (*_FRICTION, "M", "mgl") if n in params)
    dv = float(params.get("DV", 0.0))
    lower = {n: (1e-9 * max(abs(float(params[n])), 1.0) if n == "M" else 0.0)
             for n in free if n != "mgl"}
    fit = _fit(rec, rig, {n: float(params[n]) for n in free}, lower, dv, k, stride,
               block_s=block_s, max_evaluations=max_evaluations, n_sub=n_sub)
    tried: dict[str, Any] | None = None
    if stribeck:
        start = dict(zip(fit.free, fit.theta.tolist(), strict=True))
        # the curve starts flat (Fs = Fc) with vs a fifth of the typical moving speed
        moving = np.abs(measured_velocity(rec))
        moving = moving[moving > 0]
        vs0 = 0.2 * float(np.median(moving)) if moving.size else 1e-3
        s_lower = {**lower, "vs": 1e-3 * vs0,
                   "dFs_pos": -start["Fc_pos"], "dFs_neg": -start["Fc_neg"]}
        s_fit = _fit(rec, rig, {**start, "dFs_pos": 0.0, "dFs_neg": 0.0, "vs": vs0},
                     s_lower, dv, k, stride, block_s=block_s,
                     max_evaluations=max_evaluations, n_sub=n_sub,
                     scale={"dFs_pos": start["Fc_pos"], "dFs_neg": start["Fc_neg"]})
        supported = _excess_supported(s_fit) and s_fit.rmse_after < fit.rmse_after
        tried = {"supported": supported, "kstep_rmse_after": s_fit.rmse_after,
                 "kstep_rmse_coulomb": fit.rmse_after,
                 **{f"dFs_{s}_interval": list(s_fit.interval({f"dFs_{s}": 1.0}))
                    for s in ("pos", "neg")}}
        if supported:
            fit = replace(s_fit, rmse_before=fit.rmse_before,
                          n_evaluations=fit.n_evaluations + s_fit.n_evaluations)
    # report the Stribeck levels at rest, Fs = Fc + (Fs - Fc), with their own intervals
    names = tuple(n[1:] if n.startswith("dFs_") else n for n in fit.free)
    weights = [{n: 1.0} if not n.startswith("dFs_") else {n: 1.0, f"Fc_{n[4:]}": 1.0}
               for n in fit.free]
    out = {n: float(v) for n, v in params.items()}
    intervals, errors = {}, {}
    for n, w in zip(names, weights, strict=True):
        out[n] = max(fit.value(w), 0.0) if n.startswith("Fs_") else fit.value(w)
        e = fit.se(w)
        if np.isfinite(e):
            errors[n] = e
            intervals[n] = fit.interval(w)
    model = "stribeck" if "vs" in names else "coulomb"
    return Refinement(params=out, intervals=intervals, std_errors=errors, free=names,
                      horizon_s=k * rec.sample_time, k=k, n_windows=fit.n_windows,
                      rmse_before=fit.rmse_before, rmse_after=fit.rmse_after,
                      n_evaluations=fit.n_evaluations, converged=fit.converged,
                      model=model, stribeck=tried)


def _block_index(rec: Recording, stride: int, block_s: float, n: int) -> np.ndarray:
    """Block of each window (windows start every `stride` samples)."""
    per_block = max(1, int(round(block_s / (stride * rec.sample_time))))
    return np.arange(n) // per_block


def _sandwich_cov(jac: FloatArray, r: FloatArray, rec: Recording, stride: int,
                  block_s: float) -> tuple[FloatArray, int]:
    """Cluster-robust covariance of least squares at its optimum, and the number of
    blocks ``G``: ``H^-1 B H^-1`` with ``H = J^T J`` and ``B`` the sum over blocks of
    ``g_b g_b^T``, ``g_b = J_b^T r_b`` (small-sample factor ``G / (G - 1)``); NaN where
    ``H`` is singular or ``G < 3``."""
    blocks = _block_index(rec, stride, block_s, r.size)
    n_b = int(blocks[-1]) + 1
    p = jac.shape[1]
    if n_b < 3:
        return np.full((p, p), np.nan), n_b
    g = np.zeros((n_b, p))
    np.add.at(g, blocks, jac * r[:, None])
    H = jac.T @ jac
    try:
        Hi = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return np.full((p, p), np.nan), n_b
    return Hi @ (g.T @ g) @ Hi * n_b / (n_b - 1), n_b
