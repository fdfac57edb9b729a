"""``diagnose``: baseline, locate, explain, show (DIAGNOSE.md 3, the issue's four steps).

1. Baseline: the Karnopp model of :func:`fricq.identify.identify` (or a given one), its
   weak-form residuals and multiple-shooting prediction errors.
2. Explain: forward selection over :data:`fricq.diagnose.EFFECTS` with gates G1 (effect
   size), G2 (hv-block CV), G3 (BIC on n_eff), G6 (physics) and G4, a parametric bootstrap:
   the baseline model is re-simulated ``n_boot`` times through the rig's controller and
   sensor chain by :func:`fricq.physics.simulate_batch`, each replicate goes through the
   identical selection path, and the observed gain must beat the largest gain of *any*
   candidate in *every* replicate (Westfall-Young max statistic, family-wise level
   ``1 / (n_boot + 1)``).
3. Locate: each finding's contribution is mapped onto time, velocity and position.
4. Show: k-step prediction fit % at 50, 100, 200 ms on the last quarter of the record, which
   selection never sees, before and after each finding.

Limitation: the batched simulator holds Karnopp friction and mechanics only, so at the
second and later steps the replicates are still simulated from the *baseline* model (then
put through the same accepted terms); see docs/diagnose.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import chi2

from fricq._typing import FloatArray
from fricq.diagnose.catalogue import EFFECTS, SHOOTING, count_of
from fricq.diagnose.residuals import WeakData, weak_data
from fricq.diagnose.select import (
    MIN_CV_GAIN,
    CandidateFit,
    Equations,
    build_equations,
    cart_model,
    fit_one,
    run_step,
    slide_segments,
    stick_breakaway_segments,
)
from fricq.diagnose.shooting import fit_percent_kstep, kstep_errors
from fricq.errors import FricqError, InputError, MethodError
from fricq.identify import identify
from fricq.io.recording import Recording, check_recording
from fricq.physics.simulate import simulate_batch
from fricq.rig import FrictionParams, Rig
from fricq.validate.measures import amplitude, oscillation_period, stick_phases

__all__ = ["DiagnosisResult", "Finding", "diagnose", "HORIZONS_S"]

#: k-step prediction horizons of the held-out fit [s].
HORIZONS_S = (0.05, 0.1, 0.2)
#: Share of the record used for selection; the rest is the final held-out part.
SELECT_SHARE = 0.75
#: Near-tie: a competitor within this CV gain is an equal explanation.
TIE_GAIN = 0.02
#: "At the measurement floor": k-step cost within this factor of the quantisation floor.
FLOOR_RATIO_OK = 1.25
MAX_TERMS = 3


@dataclass(frozen=True, slots=True)
class Finding:
    """One accepted effect.

    Attributes
    ----------
    effect : str
        Catalogue name.
    parameters : dict
        Fitted parameters [SI].
    alternatives : tuple of str
        Effects that explain the data equally well (near-ties and exact confounds).
    where : dict
        Equation, time windows [s], velocity band [m/s], position band [m].
    fit_before, fit_after : dict
        Held-out k-step fit % per horizon, before and after adding the effect.
    evidence : str
        The gates in words.
    alternative_parameters : dict
        The fitted parameters of each alternative found in the catalogue.
    gates : dict
        Gate values (CV gain, folds won, dBIC, bootstrap null maximum, effect size).
    experiment : str
        The experiment that would separate it from its alternatives.
    """

    effect: str
    parameters: dict[str, float]
    alternatives: tuple[str, ...]
    where: dict[str, Any]
    fit_before: dict[str, Any]
    fit_after: dict[str, Any]
    evidence: str
    alternative_parameters: dict[str, dict[str, float]] = field(default_factory=dict)
    gates: dict[str, Any] = field(default_factory=dict)
    experiment: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of one finding."""
        return {"effect": self.effect, "parameters": dict(self.parameters),
                "alternatives": list(self.alternatives), "where": self.where,
                "fit_before": self.fit_before, "fit_after": self.fit_after,
                "evidence": self.evidence,
                "alternative_parameters": self.alternative_parameters, "gates": self.gates,
                "experiment": self.experiment}


@dataclass(frozen=True, slots=True, eq=False)
class DiagnosisResult:
    """What the model leaves out of one recording.

    Attributes
    ----------
    source : str
        The recording.
    verdict : {"nothing_missing", "explained", "unexplained"}
        The graded answer.
    baseline : dict
        ``{"model": FrictionParams as dict, "fit": {...}}``.
    findings : tuple of Finding
        Ordered by importance (order of acceptance).
    minimum_detectable : dict
        Per effect, the smallest parameter the gates would have accepted.
    evidence : dict
        Floor ratio, Ljung-Box, best rejected candidate, bootstrap size.
    candidates : dict
        Every candidate of the first step with its gate values (for the report).
    maps : dict
        Arrays for the figures (not in the JSON).
    """

    source: str
    verdict: str
    baseline: dict[str, Any]
    findings: tuple[Finding, ...]
    minimum_detectable: dict[str, dict[str, Any]]
    evidence: dict[str, Any]
    candidates: dict[str, dict[str, Any]] = field(default_factory=dict)
    maps: dict[str, Any] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of ``fricq diagnose``."""
        return {"source": self.source, "verdict": self.verdict, "baseline": self.baseline,
                "findings": [f.to_dict() for f in self.findings],
                "minimum_detectable": self.minimum_detectable, "evidence": self.evidence,
                "candidates": self.candidates}


# --- baseline ---------------------------------------------------------------------------

def _baseline_model(rec: Recording, rig: Rig) -> FrictionParams:
    try:
        rep = identify(rec, rig, methods=("karnopp_ls",), options={"karnopp_ls": {"n_boot": 0}})
    except FricqError:
        raise
    except (ValueError, IndexError) as err:
        msg = f"the baseline identification failed ({err})"
        raise MethodError(msg, source=rec.source) from err
    if rep.model is None:
        reason = rep.methods["karnopp_ls"].reason
        msg = f"no baseline Karnopp model: {reason}"
        raise MethodError(msg, source=rec.source)
    return rep.model


def _replicates(rec: Recording, rig: Rig, model: FrictionParams, n_boot: int, seed: int
                ) -> list[WeakData]:
    if n_boot <= 0:
        return []
    rng = np.random.default_rng(seed)
    x0 = [(float(rec.x[0]) + rng.uniform(-0.01, 0.01),
           float(np.deg2rad(rng.uniform(-0.2, 0.2))), 0.0, 0.0) for _ in range(n_boot)]
    T = rig.controller.sample_time
    lead = 1.0  # the limit cycle needs a moment to form from rest
    batch = simulate_batch(rig.with_friction(model), [model] * n_boot,
                           duration=rec.duration + lead, x0=x0, seed=seed)
    k0 = int(round(lead / T))
    out = []
    for j in range(n_boot):
        r = Recording(t=batch.t[k0:] - batch.t[k0], i=batch.i[j, k0:], x=batch.x[j, k0:],
                      theta=batch.theta[j, k0:], source=f"<replicate {j}>")
        try:
            out.append(weak_data(r))
        except InputError:
            continue
    return out


def _null_model(eq: Equations, model: FrictionParams) -> FrictionParams:
    """The Karnopp model the replicates simulate: Coulomb and viscous from the weak form.

    The weak-form fit uses clean-slide windows only; the regression of ``identify`` is
    pulled far off by some concealed effects (a friction patch doubled Fc+), and a null
    simulated from a wrong limit cycle calibrates nothing.
    """
    c = eq.base_coef("cart")
    fc_pos, fc_neg, fv = max(float(c[0]), 0.0), max(float(c[1]), 0.0), max(float(c[2]), 0.0)
    return FrictionParams(model="karnopp", Fc_pos=fc_pos, Fc_neg=fc_neg, Fv_pos=fv, Fv_neg=fv,
                          Fs_pos=max(model.Fs_pos, fc_pos), Fs_neg=max(model.Fs_neg, fc_neg),
                          DV=model.DV)


def _effect_replicates(rec: Recording, rig: Rig, friction: FrictionParams,
                       effects: list[tuple[str, dict[str, float]]], n_boot: int, seed: int
                       ) -> list[WeakData]:
    """Replicates of a model with catalogue effects, which fricq's batched simulator cannot
    hold, from the plant of :mod:`fricq.diagnose.generator` (threads: its kernel is nogil)."""
    from concurrent.futures import ThreadPoolExecutor

    from fricq.diagnose.generator import simulate_effects

    def one(j: int) -> WeakData | None:
        r = simulate_effects(rig.with_friction(friction), effects, duration=rec.duration,
                             seed=seed + j)
        try:
            return weak_data(r)
        except InputError:
            return None

    with ThreadPoolExecutor(max_workers=2) as pool:
        out = list(pool.map(one, range(n_boot)))
    return [w for w in out if w is not None]


def _refit_path(wd: WeakData, mech: Any, names: list[str], until: float, q: float,
                Fs: tuple[float, float]) -> Equations:
    eq = build_equations(wd, mech, [], select_until=until)
    for name in names:
        fit = fit_one(name, wd, eq, select_until=until, q=q, Fs=Fs)
        eq = build_equations(wd, mech, [*eq.accepted, fit], select_until=until, Fc=eq.ctx.Fc)
    return eq


# --- statistics ------------------------------------------------------------------------

def ljung_box(resid: FloatArray, *, lags: int = 10, model_df: int = 0) -> tuple[float, float]:
    """Ljung-Box statistic and p-value of `resid` (numpy, statsmodels' convention)."""
    r = np.asarray(resid, dtype=float) - np.mean(resid)
    n = r.size
    denom = float(np.dot(r, r))
    lags = min(lags, n - 2)
    acf = np.array([np.dot(r[k:], r[:-k]) / denom for k in range(1, lags + 1)])
    q = float(n * (n + 2) * np.sum(acf**2 / (n - np.arange(1, lags + 1))))
    dof = max(1, lags - model_df)
    return q, float(chi2.sf(q, dof))


def _heldout_fit(wd: WeakData, eq: Equations, Fs: tuple[float, float], t0: float,
                 q: float) -> dict[str, Any]:
    out: dict[str, Any] = {}
    model = cart_model(eq, wd, Fs=Fs)
    for h in HORIZONS_S:
        n = max(5, int(round(h / wd.dt)))
        starts = slide_segments(wd, n, t0=t0, t1=float(wd.t[-1]))
        if starts.size < 3:
            out[f"kstep_{int(h * 1000)}ms_pct"] = None
            continue
        y, y_hat = kstep_errors(wd, eq.ctx.mech, model, starts, n)
        out[f"kstep_{int(h * 1000)}ms_pct"] = round(fit_percent_kstep(y, y_hat), 3)
        if h == HORIZONS_S[0]:
            # median over segments: a single slow segment near a stop, where any static
            # friction law is a guess, must not decide whether the model sits at the floor
            cost = np.mean((y - y_hat) ** 2, axis=1) / q**2
            out["floor_ratio"] = round(float(np.median(cost) * 12.0), 3)
    return out


def _closed_loop(rec: Recording, rig: Rig, friction: FrictionParams,
                 effects: list[tuple[str, dict[str, float]]], seed: int) -> dict[str, Any]:
    """Limit-cycle amplitude, period and stick fraction: recording versus re-simulation.

    The re-simulation runs the closed loop with the model (Karnopp-like base plus the
    accepted effects) in the plant of :mod:`fricq.diagnose.generator`, whose hooks hold
    every catalogue effect; the measures are :mod:`fricq.validate.measures`.
    """
    from fricq.diagnose.generator import simulate_effects

    sim = simulate_effects(rig.with_friction(friction), effects, duration=rec.duration,
                           seed=seed)
    res = rig.sensors.x_resolution or 1e-5

    def stats(r: Recording) -> tuple[float, float | None, float]:
        return (amplitude(r.x), oscillation_period(r.t, r.x),
                stick_phases(r.t, r.x, x_tol=2 * res).fraction)

    real, model = stats(rec), stats(sim)
    keys = ("amplitude_x_m", "period_s", "stick_fraction")
    return {k: {"real": None if a is None else round(float(a), 5),
                "sim": None if b is None else round(float(b), 5)}
            for k, a, b in zip(keys, real, model, strict=True)}


# --- locate ---------------------------------------------------------------------------

def _spans(t: FloatArray, mask: np.ndarray, n: int = 3) -> list[list[float]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    a, b = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    order = np.argsort(-(b - a))[:n]
    return [[round(float(t[a[k]]), 2), round(float(t[b[k] - 1]), 2)] for k in sorted(order)]


def _where(fit: CandidateFit, wd: WeakData, eq: Equations) -> dict[str, Any]:
    eff = EFFECTS[fit.effect]
    if fit.effect in SHOOTING or fit.effect == "current_saturation":
        contrib = np.abs(wd.project(wd.i - eff.design(wd, eq.ctx, fit.nl)[1]))
        rows = eq.cart_rows
    elif fit.effect == "rail_tilt":
        contrib = np.abs(wd.project(np.ones_like(wd.x))) * fit.params["force"]
        rows = eq.cart_rows
    elif fit.effect == "presliding":
        return _stick_where(wd)
    else:
        ewd = eq.wd_for(eff.equation, wd)
        sig, _ = eff.design(ewd, eq.ctx, fit.nl)
        kernel = "ddphi" if fit.effect == "payload_mass" else "phi"
        X = np.column_stack([ewd.project(s, kernel) for s in sig])
        contrib = np.abs(X @ fit.coef)
        rows = eq.rod_rows if eff.equation == "rod" else eq.cart_rows
        return _locate(contrib, rows, ewd, eff.equation)
    return _locate(contrib, rows, wd, eff.equation)


def _stick_where(wd: WeakData) -> dict[str, Any]:
    """Where pre-sliding shows: the stick segments ending in a break-away."""
    starts, horizon = stick_breakaway_segments(wd, t0=float(wd.t[0]), t1=float(wd.t[-1]))
    mask = np.zeros(wd.t.size, dtype=bool)
    for s in starts:
        mask[s:s + horizon] = True
    return {"equation": "cart", "segment_type": "stick",
            "time_windows_s": _spans(wd.t, mask) if starts.size else [],
            "n_segments": int(starts.size)}


def _locate(contrib: FloatArray, rows: np.ndarray, wd: WeakData, equation: str
            ) -> dict[str, Any]:
    """Time windows, speed and position bands holding most of ``contrib**2`` on `rows`."""
    centre = wd.starts + wd.width // 2
    w = np.where(rows, contrib, 0.0) ** 2
    if not np.any(w > 0):
        return {"equation": equation}
    strong = w >= np.percentile(w[rows], 80)
    mask = np.zeros(wd.t.size, dtype=bool)
    for s in wd.starts[strong & rows]:
        mask[s:s + wd.width] = True
    v, x = wd.v[centre], wd.x[centre]
    order_v, order_x = np.argsort(np.abs(v)), np.argsort(x)

    def band(vals: FloatArray, order: np.ndarray) -> list[float]:
        cw = np.cumsum(w[order]) / w.sum()
        return [round(float(vals[order][np.searchsorted(cw, 0.1)]), 4),
                round(float(vals[order][min(np.searchsorted(cw, 0.9), cw.size - 1)]), 4)]

    return {"equation": equation, "segment_type": "sliding",
            "time_windows_s": _spans(wd.t, mask),
            "speed_band_m_s": band(np.abs(v), order_v),
            "position_band_m": band(x, order_x)}


# --- explain ----------------------------------------------------------------------------

def _null_max(steps: list[dict[str, CandidateFit]]) -> tuple[float, dict[str, float]]:
    # the replicate's statistic is what the identical selection step would accept: the
    # largest gain among its candidates that pass gates G1-G3 and G6 (0 when none does)
    per: dict[str, float] = {}
    best = 0.0
    for fits in steps:
        for name, f in fits.items():
            g = f.gain if f.passes() else 0.0
            per[name] = max(per.get(name, 0.0), g)
            best = max(best, g)
    return best, per


def _alternatives(best: CandidateFit, fits: dict[str, CandidateFit]) -> tuple[str, ...]:
    out = [n for n, f in fits.items() if n != best.effect and f.physical
           and f.size >= f.floor and best.gain - f.gain <= TIE_GAIN]
    for alt in EFFECTS[best.effect].alternatives:
        if alt not in EFFECTS and alt not in out:  # exact confounds outside the catalogue
            out.append(alt)
    return tuple(out)


def _evidence_text(f: CandidateFit, null_max: float, n_boot: int) -> str:
    boot = (f"beats the largest gain of any candidate in all {n_boot} bootstrap replicates "
            f"({100 * null_max:.1f} %)") if n_boot else "no bootstrap (n_boot = 0)"
    return (f"held-out CV gain {100 * f.gain:.1f} % (wins {f.folds_won}/8 folds), "
            f"dBIC {f.dbic:.0f} on n_eff, effect size {f.size:.3g} {f.unit} "
            f"(floor {f.floor:.3g}); {boot}")


#: What the minimum-detectable coefficient of each linear effect is, and its unit.
_MDE_UNITS = {"stribeck": ("delta_F", "N"), "position_dependent_friction": ("gain", "-"),
              "cable_spring": ("k", "N/m"), "payload_mass": ("delta_M", "kg"),
              "force_constant_error": ("one_minus_scale", "-"),
              "cogging": ("amplitude", "N"), "pivot_friction": ("c", "N m")}


def _min_detectable(wd: WeakData, eq: Equations, threshold: float) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for name, eff in EFFECTS.items():
        if not eff.detectable:
            out[name] = {"detectable": False, "note": "not fitted by this version"}
            continue
        if name in SHOOTING:
            out[name] = {eff.parameters[0]: round(wd.dt, 6), "basis": "one sample (G1)"}
            continue
        if name == "presliding":
            # the largest stiffness whose creep Fc/sigma0 still reaches one count
            out[name] = {"sigma0_max": round(eq.ctx.Fc / max(count_of(wd), 1e-12), 1),
                         "unit": "N/m", "basis": "effect-size floor (G1): Fc/sigma0 >= "
                         "one encoder count", "note": "detectable at or below this value"}
            continue
        if name in ("rail_tilt", "current_saturation") or eff.equation == "rod":
            X0, y0, rows = (eq.cart_X, eq.cart_y, eq.cart_rows) if eff.equation == "cart" \
                else (eq.rod_X, eq.rod_y, eq.rod_rows)
        else:
            X0, y0, rows = eq.cart_X, eq.cart_y, eq.cart_rows
        nl = eff.grid(wd, eq.ctx)[len(eff.grid(wd, eq.ctx)) // 2]
        ewd = eq.wd_for(eff.equation, wd)
        sig, _cur = eff.design(ewd, eq.ctx, nl)
        if not sig:
            out[name] = {"basis": "gate G1 floor", "note": "input-path effect"}
            continue
        kernel = "ddphi" if name == "payload_mass" else "phi"
        col = ewd.project(sig[0], kernel)[rows]
        A = X0[rows]
        perp = col - A @ np.linalg.lstsq(A, col, rcond=None)[0]
        res = y0[rows] - A @ np.linalg.lstsq(A, y0[rows], rcond=None)[0]
        theta = float(np.sqrt(threshold * np.dot(res, res) / max(np.dot(perp, perp), 1e-300)))
        # every size function is linear in the coefficient: scale the G1 floor by it
        unit_size, floor, _u = eff.size(eff.params(np.array([1.0, 0.0]), nl, ewd, eq.ctx),
                                        ewd, eq.ctx)
        theta_floor = floor / unit_size if unit_size > 0 else 0.0
        key, unit = _MDE_UNITS.get(name, ("coefficient", ""))
        basis = (f"CV gain {100 * threshold:.1f} % threshold" if theta >= theta_floor
                 else "effect-size floor (G1)")
        out[name] = {key: round(max(theta, theta_floor), 6), "unit": unit,
                     "at": nl if not isinstance(nl, tuple) else [float(v) for v in nl],
                     "basis": basis}
    return out


def diagnose(rec: Recording, rig: Rig, *, model: FrictionParams | None = None,
             n_boot: int = 19, seed: int = 0, closed_loop: bool = True,
             progress: Callable[[float], None] | None = None) -> DiagnosisResult:
    """Find what the friction model leaves out of a closed-loop recording.

    Parameters
    ----------
    rec : Recording
        A balancing (closed-loop) log with rod angle.
    rig : Rig
        Mechanics, sensors and controller of the rig that wrote it.
    model : FrictionParams, optional
        The baseline model (default: identified from `rec`).
    n_boot : int
        Parametric-bootstrap replicates (19: family-wise level 5 %; 0 disables gate G4).
    seed : int
        Seed of the replicates.
    closed_loop : bool
        Re-simulate the closed loop before and after each finding (limit-cycle amplitude,
        period, stick fraction).
    progress : callable, optional
        Called with the completed fraction in [0, 1].

    Returns
    -------
    DiagnosisResult

    Raises
    ------
    InputError
        If the log is unusable (no rod, too short, the cart hardly slides).
    MethodError
        If no baseline model can be identified.
    """
    check_recording(rec, min_samples=50)
    if n_boot < 0:
        msg = f"n_boot must be >= 0, got {n_boot}"
        raise InputError(msg, source=rec.source)
    report = progress or (lambda _f: None)
    wd = weak_data(rec)
    base_model = model or _baseline_model(rec, rig)
    report(0.05)
    mech, q = rig.mechanics, rig.sensors.x_resolution or 1e-6
    Fs = (base_model.Fs_pos, base_model.Fs_neg)
    t_sel = float(wd.t[0] + SELECT_SHARE * (wd.t[-1] - wd.t[0]))
    eq = build_equations(wd, mech, [], select_until=t_sel)
    reps = _replicates(rec, rig, _null_model(eq, base_model), n_boot, seed)
    report(0.2)
    rep_until = [float(r.t[0] + SELECT_SHARE * (r.t[-1] - r.t[0])) for r in reps]
    eq_reps = [build_equations(r, mech, [], select_until=u) for r, u in zip(reps, rep_until,
                                                                           strict=True)]
    base_fit = _heldout_fit(wd, eq, Fs, t_sel, q)
    findings: list[Finding] = []
    first: dict[str, CandidateFit] = {}
    null_history: list[float] = []
    n_steps = MAX_TERMS
    for step in range(n_steps):
        fits = run_step(wd, eq, select_until=t_sel, q=q, Fs=Fs)
        rep_fits = [run_step(r, e, select_until=u, q=q, Fs=Fs)
                    for r, e, u in zip(reps, eq_reps, rep_until, strict=True)]
        report(0.2 + 0.75 * (step + 1) / n_steps)
        if step == 0:
            first = fits
        null_max, _per = _null_max(rep_fits)
        null_history.append(null_max)
        ok = [f for f in fits.values() if f.passes() and f.gain > null_max]
        if not ok:
            break
        best = max(ok, key=lambda f: f.gain)
        new_eq = build_equations(wd, mech, [*eq.accepted, best], select_until=t_sel,
                                 Fc=eq.ctx.Fc)
        after = _heldout_fit(wd, new_eq, Fs, t_sel, q)
        before = _heldout_fit(wd, eq, Fs, t_sel, q)
        if closed_loop:
            done = [(f.effect, f.parameters) for f in findings]
            before["closed_loop"] = _closed_loop(rec, rig, _null_model(eq, base_model),
                                                 done, seed)
            after["closed_loop"] = _closed_loop(rec, rig, _null_model(new_eq, base_model),
                                                [*done, (best.effect, best.params)], seed)
        eff = EFFECTS[best.effect]
        alts = _alternatives(best, fits)
        findings.append(Finding(
            effect=best.effect, parameters={k: float(v) for k, v in best.params.items()},
            alternatives=alts, where=_where(best, wd, eq),
            alternative_parameters={a: {k: float(v) for k, v in fits[a].params.items()}
                                    for a in alts if a in fits},
            fit_before=before, fit_after=after,
            evidence=_evidence_text(best, null_max, len(reps)),
            gates={"cv_gain": round(best.gain, 4), "folds_won": best.folds_won,
                   "dbic": round(best.dbic, 1), "bootstrap_null_max": round(null_max, 4),
                   "n_boot": len(reps), "effect_size": best.size, "floor": best.floor},
            experiment=eff.experiment))
        eq = new_eq
        if step + 1 < n_steps and reps:
            # the next step's null: the accepted model (baseline plus the findings)
            # re-simulated through the same controller and sensor chain, each replicate
            # then put through the identical path (fit the accepted effects in order)
            reps = _effect_replicates(rec, rig, _null_model(eq, base_model),
                                      [(f.effect, f.parameters) for f in findings],
                                      len(reps), seed + 1000 * (step + 1))
            rep_until = [float(r.t[0] + SELECT_SHARE * (r.t[-1] - r.t[0])) for r in reps]
            eq_reps = [_refit_path(r, mech, [f.effect for f in findings], u, q, Fs)
                       for r, u in zip(reps, rep_until, strict=True)]
    report(0.97)
    # evidence for the verdict, on the accepted model
    stride = max(1, wd.width // max(1, int(wd.starts[1] - wd.starts[0])))
    resid = eq.residual("cart")[::stride]
    lb_q, lb_p = ljung_box(resid, lags=10, model_df=eq.cart_X.shape[1])
    # quantisation and chatter colour the weak residual even on a perfect model, so the
    # whiteness test is judged against the replicates' own statistics
    rep_q = [ljung_box(e.residual("cart")[::stride], lags=10,
                       model_df=e.cart_X.shape[1])[0] for e in eq_reps]
    final_fit = _heldout_fit(wd, eq, Fs, t_sel, q)
    floor_ratio = final_fit.get("floor_ratio")
    rejected = [f for f in (fits if findings else first).values() if f.physical]
    top = max(rejected, key=lambda f: f.gain) if rejected else None
    at_floor = floor_ratio is not None and floor_ratio <= FLOOR_RATIO_OK
    # no worse than the replicates: below their largest Q or their mean + 3 SD (the largest
    # of B alone calls 1 in B + 1 white records coloured: 20 % with the 4 of a quick run)
    q_limit = (max(max(rep_q), float(np.mean(rep_q) + 3.0 * np.std(rep_q, ddof=1)))
               if len(rep_q) >= 2 else None)
    white = bool(lb_q <= q_limit) if q_limit is not None else bool(lb_p >= 0.01)
    if findings:
        verdict = "explained"
    elif at_floor and white:
        verdict = "nothing_missing"
    else:  # above the floor, or at it with structure left in the residual
        verdict = "unexplained"
    threshold = max(MIN_CV_GAIN, null_history[0] if null_history else MIN_CV_GAIN)
    evidence = {
        "floor_ratio": floor_ratio, "floor_ratio_ok": FLOOR_RATIO_OK,
        "ljung_box_q": round(lb_q, 2), "ljung_box_p": round(lb_p, 4),
        "ljung_box_q_null_max": round(max(rep_q), 2) if rep_q else None,
        "ljung_box_q_limit": None if q_limit is None else round(q_limit, 2), "white": white,
        "at_floor": at_floor, "n_boot": len(reps),
        "bootstrap_null_max": [round(v, 4) for v in null_history],
        "strongest_rejected": None if top is None else {
            "effect": top.effect, "cv_gain": round(top.gain, 4),
            "gates": top.gates()},
        "selection_until_s": round(t_sel, 3), "heldout_from_s": round(t_sel, 3),
        "final_fit": final_fit,
    }
    if verdict == "unexplained":
        full = np.zeros(wd.starts.size)
        full[eq.cart_rows] = eq.residual("cart")
        evidence["unexplained_where"] = {
            **_locate(full, eq.cart_rows, wd, "cart"),
            "note": (("the k-step prediction error stays above the measurement floor on "
                      "held-out sliding segments" if not at_floor else
                      "the prediction error is at the measurement floor but the cart "
                      "residual is less white than in every bootstrap replicate")
                     + " and no catalogue effect passes the gates; the bands hold 80 % of "
                     "the squared weak-form cart residual")}
    candidates = {n: {"cv_gain": round(f.gain, 4), "folds_won": f.folds_won,
                      "dbic": round(f.dbic, 1), "parameters": f.params,
                      "effect_size": f.size, "floor": f.floor, "gates": f.gates()}
                  for n, f in first.items()}
    baseline = {"model": base_model.to_dict(), "fit": base_fit,
                "weak_form": {"Fc_pos": float(build_equations(wd, mech, [], select_until=t_sel)
                                              .base_coef("cart")[0]),
                              "Fc_neg": float(build_equations(wd, mech, [], select_until=t_sel)
                                              .base_coef("cart")[1])}}
    maps = {"wd": wd, "eq_before": build_equations(wd, mech, [], select_until=t_sel),
            "eq_after": eq, "Fs": Fs, "t_sel": t_sel, "q": q}
    report(1.0)
    return DiagnosisResult(source=rec.source, verdict=verdict, baseline=baseline,
                           findings=tuple(findings),
                           minimum_detectable=_min_detectable(wd, eq, threshold),
                           evidence=evidence, candidates=candidates, maps=maps)
