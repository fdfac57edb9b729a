"""``diagnose``: baseline, null, selection, evidence, assembly (DIAGNOSE.md 3; issue 13).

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

Calibration (issue 13): the sensor chain is read off the log first
(:mod:`fricq.diagnose.calibrate`); the parametric replicates serve as gate G4's null only
when the replicate plant can hold that chain and its replicates resemble the recording under
the baseline model (residual floor, spectrum, whiteness); otherwise the null is a
moving-block bootstrap of the recording's own baseline residual. Each stage is computed
once: :func:`_baseline`, :func:`_make_null`, :func:`_select`, :func:`_evidence`,
:func:`_assemble`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.stats import chi2

from fricq._typing import FloatArray
from fricq.choices import NULL_KINDS  # where gate G4's null may come from
from fricq.diagnose.calibrate import (
    SensorChain,
    block_bootstrap,
    control_law,
    infer_sensor_chain,
    resemblance,
)
from fricq.diagnose.catalogue import EFFECTS, SHOOTING
from fricq.diagnose.limits import _min_detectable, _Shooting
from fricq.diagnose.residuals import WeakData, pool_pieces, slice_samples, weak_data
from fricq.diagnose.rigs import (
    applied_command,
    check_diagnosable,
    is_plant,
    plant_closed_loop,
    plant_mechanics,
    plant_weak_data,
    units,
    with_known_forces,
    without_rod,
)
from fricq.diagnose.select import (
    MIN_CV_GAIN,
    N_BASE,
    CandidateFit,
    Equations,
    _design,
    _n_eff,
    build_equations,
    cart_model,
    fit_candidate_multi,
    fit_one,
    heldout_sse,
    lsq,
    rod_free_params,
    run_step,
    slide_segments,
    stick_breakaway_segments,
    weak_form,
)
from fricq.diagnose.shooting import fit_percent_kstep, kstep_errors
from fricq.diagnose.text import in_rig_units
from fricq.errors import FricqError, InputError, MethodError, RigError, UsageError
from fricq.identify import identify
from fricq.io.recording import Recording, check_driven, check_recording
from fricq.physics.simulate import simulate_batch
from fricq.rig import FrictionParams, Rig
from fricq.validate.measures import amplitude, oscillation_period, stick_phases

__all__ = ["DiagnosisResult", "Finding", "diagnose", "HORIZONS_S",
           "pool_records"]

#: k-step prediction horizons of the held-out fit [s].
HORIZONS_S = (0.05, 0.1, 0.2)
#: Share of the record used for selection; the rest is the final held-out part.
SELECT_SHARE = 0.75
#: Near-tie: a competitor within this CV gain is an equal explanation.
TIE_GAIN = 0.02
#: "At the measurement floor": k-step cost within this factor of the quantisation floor.
FLOOR_RATIO_OK = 1.25
MAX_TERMS = 3
#: Block-bootstrap replicates of the regression's intervals (the sanity check).
SANITY_BOOT = 49
#: Block length of the weak-row bootstrap [s] (cart; the rod's 1 s windows: longer).
BLOCK_S = 1.0
ROD_BLOCK_S = 3.0
#: Whiteness under the block bootstrap: textbook Ljung-Box level.
WHITE_P = 0.01
#: A residual line in time is significant below this false-alarm probability.
LINE_FAP = 1e-3
#: "explained" needs the accepted model's held-out k-step cost within this factor of the
#: quantisation floor (twice "at the floor": logs decimated from the loop sit at 1.6-1.9
#: with nothing missing, a record whose findings leave it at 5-10x is not explained).
EXPLAINED_FLOOR_RATIO = 2.0 * FLOOR_RATIO_OK
#: Replicates simulated first to judge whether they resemble the recording.
RESEMBLE_N = 6
#: Records pooled into one diagnosis may differ this much in their sample interval [-]
#: (each is resampled onto the median interval; BAM's runs: 5.29-5.33 ms).
POOL_DT_REL = 0.05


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

    def parameters_for(self, effect: str) -> dict[str, float] | None:
        """The parameters [SI] this finding gives `effect`: its own when it is that effect,
        an equal alternative's when it lists it, else None."""
        if effect == self.effect:
            return self.parameters
        if effect in self.alternatives:
            return self.alternative_parameters.get(effect)
        return None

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
    sensor_chain : dict
        What the log told about its sensor chain
        (:meth:`fricq.diagnose.calibrate.SensorChain.to_dict`).
    """

    source: str
    verdict: str
    baseline: dict[str, Any]
    findings: tuple[Finding, ...]
    minimum_detectable: dict[str, dict[str, Any]]
    evidence: dict[str, Any]
    candidates: dict[str, dict[str, Any]] = field(default_factory=dict)
    maps: dict[str, Any] = field(default_factory=dict, repr=False)
    sensor_chain: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of ``fricq diagnose``."""
        return {"source": self.source, "verdict": self.verdict, "baseline": self.baseline,
                "findings": [f.to_dict() for f in self.findings],
                "minimum_detectable": self.minimum_detectable, "evidence": self.evidence,
                "candidates": self.candidates, "sensor_chain": self.sensor_chain}


# --- worker pool ------------------------------------------------------------------------

def _pool_map(fn: Callable[[Any], Any], items: Sequence[Any]) -> list[Any]:
    """``[fn(x) for x in items]`` on threads of the one worker pool (:mod:`fricq.parallel`):
    the simulators' kernels release the GIL, and a closure needs no pickling."""
    from fricq.parallel import default_jobs, in_worker, map_jobs

    jobs = 1 if in_worker() or len(items) <= 1 else min(default_jobs(), len(items))
    return map_jobs(fn, items, jobs=jobs, threads=True)


#: The replicates of the running null step, for forked workers (they inherit it, so the
#: records are not pickled to them); set only around one :func:`_replicate_steps` call.
_STEP_JOB: dict[str, Any] = {}


def _replicate_step(job: int | tuple[WeakData, Equations, float, float, tuple[float, float]]
                    ) -> dict[str, CandidateFit]:
    """One replicate through the identical selection step (a worker's task: module-level,
    by index into :data:`_STEP_JOB` under ``fork``, else the pickled record itself)."""
    if isinstance(job, int):
        wd, eq, until = (_STEP_JOB[k][job] for k in ("reps", "eqs", "until"))
        q, Fs = _STEP_JOB["q"], _STEP_JOB["Fs"]
    else:
        wd, eq, until, q, Fs = job
    return run_step(wd, eq, select_until=until, q=q, Fs=Fs)


def _replicate_steps(reps: list[WeakData], eqs: list[Equations], until: list[float],
                     q: float, Fs: tuple[float, float],
                     progress: Callable[[int, int], Any] | None = None
                     ) -> list[dict[str, CandidateFit]]:
    """:func:`run_step` on every replicate, over worker *processes* of
    :func:`fricq.parallel.map_jobs` (the step is mostly Python and numpy that hold the
    GIL; the replicates are independent). Serial inside a worker and for one replicate."""
    from fricq.parallel import START_METHOD, default_jobs, in_worker, map_jobs

    n = len(reps)
    jobs = 1 if in_worker() or n <= 1 else min(default_jobs(), n)
    if jobs == 1:
        out = []
        for j, (r, e, u) in enumerate(zip(reps, eqs, until, strict=True)):
            out.append(run_step(r, e, select_until=u, q=q, Fs=Fs))
            if progress is not None:
                progress(j + 1, n)
        return out
    items: list[Any]
    if START_METHOD == "fork":
        _STEP_JOB.update(reps=reps, eqs=eqs, until=until, q=q, Fs=Fs)
        items = list(range(n))
    else:
        items = [(r, e, u, q, Fs) for r, e, u in zip(reps, eqs, until, strict=True)]
    try:
        return map_jobs(_replicate_step, items, jobs=jobs, progress=progress)
    finally:
        _STEP_JOB.clear()


# --- baseline ---------------------------------------------------------------------------

@dataclass(frozen=True, slots=True, eq=False)
class _Baseline:
    """Everything the selection shares: computed once per diagnosis."""

    source: str
    wd: WeakData
    mech: Any
    q: float
    Fs: tuple[float, float]
    t_sel: float
    eq: Equations
    model: FrictionParams
    chain: SensorChain
    rig: Rig
    sanity: dict[str, Any]
    fit: dict[str, Any]
    #: the recordings diagnosed together (one, or several of one rig: :func:`_pooled`)
    records: tuple[Recording, ...] = ()
    #: each record's whole weak form (pooled records: the half-rate check rebuilds them)
    record_wds: tuple[WeakData, ...] = ()
    #: per record: its source and whether its Karnopp regression succeeded
    record_info: tuple[dict[str, Any], ...] = ()
    #: each record's rig (pooled records: one rig, each record under its own controller)
    record_rigs: tuple[Rig, ...] = ()


def _identify(rec: Recording, rig: Rig) -> tuple[FrictionParams, dict[str, Any]]:
    """The Karnopp regression of ``identify`` with its block-bootstrap intervals."""
    try:
        rep = identify(rec, rig, methods=("karnopp_ls",),
                       options={"karnopp_ls": {"n_boot": SANITY_BOOT}})
    except FricqError:
        raise
    except (ValueError, IndexError) as err:
        msg = f"the baseline identification failed ({err})"
        raise MethodError(msg, source=rec.source) from err
    res = rep.methods["karnopp_ls"]
    if rep.model is None:
        msg = f"no baseline Karnopp model: {res.reason}"
        raise MethodError(msg, source=rec.source)
    return rep.model, {"params": dict(getattr(res, "params", {}) or {}),
                       "intervals": dict(getattr(res, "intervals", {}) or {})}


def _weak_se(eq: Equations) -> FloatArray:
    """Standard errors of the baseline's weak-form coefficients, on the effective n."""
    X, y, rows = eq.cart_X[eq.cart_rows], eq.cart_y[eq.cart_rows], eq.cart_rows
    coef = eq.base_coef("cart")
    r = y - X @ coef
    n = int(np.count_nonzero(rows))
    inflate = n / _n_eff(r, eq.row_groups(rows))
    sigma2 = float(np.dot(r, r)) / max(n - X.shape[1], 1)
    cov = np.linalg.pinv(X.T @ X) * sigma2 * inflate
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


def _sanity(eq: Equations, reg: dict[str, Any] | None, u: dict[str, str]) -> dict[str, Any]:
    """Sanity before statistics (issue 13, 3): a baseline that is itself implausible.

    A negative viscous coefficient (weak form or regression), or Coulomb levels that differ
    between the weak form and the regression by more than their intervals allow (and by
    more than the effect-size floor of gate G1), say something is missing whatever the
    gates say.
    """
    c, se = eq.base_coef("cart"), _weak_se(eq)
    weak = {"Fc_pos": float(c[0]), "Fc_neg": float(c[1]), "Fv_pos": float(c[2]),
            "Fv_neg": float(c[3])}
    weak_se = dict(zip(weak, (float(v) for v in se[:4]), strict=True))
    flags: list[str] = []
    for k in ("Fv_pos", "Fv_neg"):
        if weak[k] + 2.0 * weak_se[k] < 0:
            flags.append(f"the weak-form baseline's {k} is negative ({weak[k]:.3g} "
                         f"{u['viscous']})")
    comparison = {}
    if reg is not None:
        p, ci = reg["params"], reg["intervals"]
        for k in ("Fv_pos", "Fv_neg"):
            if k in p and p[k] < 0:
                flags.append(f"the regression's {k} is negative ({p[k]:.3g} {u['viscous']})")
        floor = max(0.05, 0.05 * eq.ctx.Fc)
        for k in ("Fc_pos", "Fc_neg"):
            if k not in p:
                continue
            lo, hi = ci.get(k, (p[k], p[k]))
            se_r = (hi - lo) / 3.92
            allow = max(2.0 * float(np.hypot(se_r, weak_se[k])), floor)
            comparison[k] = {"weak_form": round(weak[k], 4), "regression": round(p[k], 4),
                             "allowed": round(allow, 4)}
    flags += _coulomb_flags(comparison, u)
    return {"weak_form": {k: round(v, 5) for k, v in weak.items()},
            "weak_form_se": {k: round(v, 5) for k, v in weak_se.items()},
            "coulomb_comparison": comparison, "flags": flags, "ok": not flags}


def _coulomb_flags(comparison: dict[str, dict[str, float]], u: dict[str, str],
                   gain_uncertainty: float = 0.0) -> list[str]:
    """The Coulomb levels that differ between the weak form and the regression by more
    than allowed, the allowance widened by ``gain_uncertainty`` [-] times the level: both
    read the level off the current (``beta i - M a``), each with its own weighting of the
    samples, so a current whose gain the log does not fix to better than that share
    (:func:`current_sampling`) lets them differ by that share of the level."""
    flags = []
    for k, c in comparison.items():
        w, r = c["weak_form"], c["regression"]
        if abs(r - w) > c["allowed"] + gain_uncertainty * max(abs(w), abs(r)):
            flags.append(f"{k} differs between the weak form ({w:.3g} {u['force']}) and "
                         f"the regression ({r:.3g} {u['force']}) by more than their "
                         "intervals allow")
    return flags


def _sanity_under_sampling(sanity: dict[str, Any], sampling: dict[str, Any],
                           u: dict[str, str]) -> dict[str, Any]:
    """:func:`_sanity` judged again where the current's gain is not identified from the
    log (``current_sampling`` refused the gain): the Coulomb comparison allows the gain's
    measured uncertainty on this log (a 1 kHz loop logged at 200 Hz: the gain moves by
    0.13-0.16, the two Coulomb readings differ by 0.02-0.07 N at levels of 0.45-0.6 N)."""
    if not sampling.get("checked") or not set(CURRENT_GAIN_EFFECTS) <= set(
            sampling.get("not_identified", ())):
        return sanity
    cmp, unc = sanity["coulomb_comparison"], float(sampling["gain_uncertainty"])
    before = _coulomb_flags(cmp, u)
    flags = [f for f in sanity["flags"] if f not in before] + _coulomb_flags(cmp, u, unc)
    longer, own = sampling.get("scale_long_windows"), sampling["scale_log"]
    if (longer is not None and abs(1.0 - longer) > sampling["allowed"]
            and (1.0 - longer) * (1.0 - own) > 0.0):
        # the gain-type effects are not identified, but both bands read a gain off 1 the
        # same way (plant2's 200 Hz log of a 1 kHz loop: 0.99-1.00 on the longer windows
        # with nothing wrong, 0.91 with an 8 % force-constant error, 0.70 on its own):
        # something the current carries is missing, though not which. Off 1 the other
        # way, the two bands contradict each other and say nothing
        flags.append(f"the current's gain reads {longer:.3g} on windows of "
                     f"{sampling['long_window_s']:.3g} s (a force-constant error, a payload "
                     "or a saturation the log cannot tell apart)")
    return {**sanity, "gain_uncertainty": unc, "flags": flags, "ok": not flags}


def _baseline(rec: Recording, rig: Rig, model: FrictionParams | None,
              given: Collection[str] | None) -> _Baseline:
    check_diagnosable(rig)
    chain = infer_sensor_chain(rec, rig, given)
    wd = _record_wd(rec, rig, chain)
    mech = plant_mechanics(rig) if is_plant(rig) else rig.mechanics
    if model is None:
        base_model, reg = _identify(rec, rig)
    else:
        base_model, reg = model, None
    # an ideal encoder in the rig file (0) still has the log's own steps
    q = chain.x_step_m or chain.x_step_log_m or 1e-6
    Fs = (base_model.Fs_pos, base_model.Fs_neg)
    t_sel = float(wd.t[0] + SELECT_SHARE * (wd.t[-1] - wd.t[0]))
    eq = build_equations(wd, mech, [], select_until=t_sel)
    return _Baseline(source=rec.source, wd=wd, mech=mech, q=q, Fs=Fs, t_sel=t_sel, eq=eq,
                     model=base_model, chain=chain, rig=rig, sanity=_sanity(eq, reg, units(rig)),
                     fit=_heldout_fit(wd, eq, Fs, t_sel, q), records=(rec,), record_wds=(wd,),
                     record_rigs=(rig,))


def _record_wd(rec: Recording, rig: Rig, chain: SensorChain, dt: float | None = None
               ) -> WeakData:
    """One record's weak form on the sample interval `dt` [s] (default: its own)."""
    if is_plant(rig):
        # a plain axis or a rotary joint: the drive command as the current, the known
        # back-EMF and gravity beside it, the inertia as the mass (fricq.diagnose.rigs)
        return plant_weak_data(rec, rig, hold=chain.hold_weight, dt=dt)
    law = control_law(rec, rig) if chain.command_from_law else None
    # the noise-free command where the log's own state explains it (see SensorChain),
    # as applied (the rig's stated command timing)
    return weak_data(applied_command(rec if law is None else replace(rec, i=law), rig),
                     hold=chain.hold_weight, dt=dt)


def pool_records(wds: Sequence[WeakData]) -> tuple[WeakData, float]:
    """Whole records' weak forms as one, and the time that ends its selection part.

    Each record is cut at :data:`SELECT_SHARE` of its span; the pooled record holds the
    selection parts of all records first, then their held-out parts, so the selection
    (and its folds, contiguous blocks of the selection rows) sees the first three
    quarters of every record and the held-out check the last quarter of every record,
    as for one record. No window or segment spans two pieces.
    """
    sel, held, origins_sel, origins_held = [], [], [], []
    for k, w in enumerate(wds):
        cut = int(np.searchsorted(w.t, w.t[0] + SELECT_SHARE * (w.t[-1] - w.t[0])))
        sel.append(slice_samples(w, 0, cut))
        held.append(slice_samples(w, cut, w.t.size))
        origins_sel.append((k, float(w.t[0])))
        origins_held.append((k, float(w.t[cut])))
    pooled = pool_pieces([*sel, *held], [*origins_sel, *origins_held])
    assert pooled.pieces is not None
    return pooled, float(pooled.t[pooled.pieces[len(wds)]])


def _record_rigs(recs: Sequence[Recording], rig: Rig | Sequence[Rig]) -> tuple[Rig, ...]:
    """One rig per record: `rig` for every record, or one each (logs of one rig whose
    controller settings differ, a servo run at several gains). The weak form, the windows
    and the baseline are the rig's mechanics, actuator and sensors, so those must agree;
    the controller only re-creates each record (its closed loop) and may differ.

    Raises
    ------
    InputError
        If the number of rigs is neither one nor the number of records.
    RigError
        If the rigs differ in more than their controller, or one is not diagnosable.
    """
    rigs = (rig,) * len(recs) if isinstance(rig, Rig) else tuple(rig)
    if len(rigs) != len(recs):
        msg = (f"{len(rigs)} rigs for {len(recs)} recordings: give one rig, or one per "
               "recording")
        raise InputError(msg, source=recs[0].source)
    for g in rigs:
        check_diagnosable(g)
        for part in ("mechanics", "actuator", "sensors"):
            if getattr(g, part) != getattr(rigs[0], part):
                msg = ("differs from the first record's rig: pooled records are of one "
                       "rig, only its controller may differ")
                raise RigError(msg, key=part, source=g.source)
    return rigs


def _pooled_model(recs: Sequence[Recording], rigs: Sequence[Rig]
                  ) -> tuple[FrictionParams, dict[str, Any], list[dict[str, Any]]]:
    """The Karnopp baseline of records pooled: each record's regression (as for one
    record, under its own rig), the median of each parameter and of each interval bound
    over the records whose regression succeeds (a run that moves one way only has none;
    it still contributes its weak-form rows)."""
    fits, info = [], []
    for r, rig in zip(recs, rigs, strict=True):
        try:
            fits.append(_identify(r, rig))
            # each record's own Coulomb levels: logs whose friction differs show it here,
            # not in the median (BAM's runs at four servo gains: 0.01 to 0.13 N m)
            m = fits[-1][0]
            info.append({"source": r.source, "identified": True,
                         "Fc_pos": round(float(m.Fc_pos), 6), "Fc_neg": round(float(m.Fc_neg), 6)})
        except MethodError as err:
            info.append({"source": r.source, "identified": False, "reason": str(err)})
    if not fits:
        msg = "no baseline Karnopp model on any of the pooled records"
        raise MethodError(msg, source=recs[0].source)
    num = ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV")
    medians: dict[str, Any] = {k: float(np.median([getattr(m, k) for m, _r in fits]))
                               for k in num}
    model = replace(fits[0][0], **medians)
    keys = set.intersection(*(set(r["params"]) for _m, r in fits))
    params = {k: float(np.median([r["params"][k] for _m, r in fits])) for k in keys}
    ikeys = set.intersection(*(set(r["intervals"]) for _m, r in fits))
    intervals = {k: (float(np.median([r["intervals"][k][0] for _m, r in fits])),
                     float(np.median([r["intervals"][k][1] for _m, r in fits])))
                 for k in ikeys}
    return model, {"params": params, "intervals": intervals}, info


def _pooled(recs: Sequence[Recording], rigs: Sequence[Rig], model: FrictionParams | None,
            given: Collection[str] | None) -> _Baseline:
    """The baseline of several records of one rig diagnosed together, each under its own
    rig (:func:`_record_rigs`).

    Every record keeps its own windows, sensor-chain reading and smoothed motion; they
    are resampled onto their median sample interval (refused beyond
    :data:`POOL_DT_REL`) and pooled by :func:`pool_records`. The sensor chain reported
    is the first record's.
    """
    rig = rigs[0]
    dts = [r.sample_time for r in recs]
    dt = float(np.median(dts))
    for r, d in zip(recs, dts, strict=True):
        if abs(d / dt - 1.0) > POOL_DT_REL:
            msg = (f"sample interval {1e3 * d:.4g} ms differs from the pooled records' "
                   f"{1e3 * dt:.4g} ms by more than {100 * POOL_DT_REL:.0f} %: pool records "
                   "of one log rate")
            raise InputError(msg, source=r.source)
    chains = [infer_sensor_chain(r, g, given) for r, g in zip(recs, rigs, strict=True)]
    chain = chains[0]
    wds = tuple(_record_wd(r, g, chain, dt) for r, g in zip(recs, rigs, strict=True))
    wd, t_sel = pool_records(wds)
    mech = plant_mechanics(rig) if is_plant(rig) else rig.mechanics
    if model is None:
        base_model, reg, info = _pooled_model(recs, rigs)
    else:
        base_model, reg = model, None
        info = [{"source": r.source, "identified": None} for r in recs]
    q = chain.x_step_m or chain.x_step_log_m or 1e-6
    Fs = (base_model.Fs_pos, base_model.Fs_neg)
    eq = build_equations(wd, mech, [], select_until=t_sel)
    return _Baseline(source=" + ".join(r.source for r in recs), wd=wd, mech=mech, q=q,
                     Fs=Fs, t_sel=t_sel, eq=eq, model=base_model, chain=chain, rig=rig,
                     sanity=_sanity(eq, reg, units(rig)),
                     fit=_heldout_fit(wd, eq, Fs, t_sel, q), records=tuple(recs),
                     record_wds=wds, record_info=tuple(info), record_rigs=tuple(rigs))


def _null_model(eq: Equations, model: FrictionParams) -> FrictionParams:
    """The Karnopp model the replicates simulate: Coulomb and viscous from the weak form.

    The weak-form fit uses clean-slide windows only; the regression of ``identify`` is
    pulled far off by some concealed effects (a friction patch doubled Fc+), and a null
    simulated from a wrong limit cycle calibrates nothing.
    """
    c = eq.base_coef("cart")
    fc_pos, fc_neg = max(float(c[0]), 0.0), max(float(c[1]), 0.0)
    return FrictionParams(model="karnopp", Fc_pos=fc_pos, Fc_neg=fc_neg,
                          Fv_pos=max(float(c[2]), 0.0), Fv_neg=max(float(c[3]), 0.0),
                          Fs_pos=max(model.Fs_pos, fc_pos), Fs_neg=max(model.Fs_neg, fc_neg),
                          DV=model.DV)


# --- the null: replicates where they resemble the recording, else a block bootstrap ------

@dataclass(slots=True, eq=False)
class _Null:
    """Where gate G4's null comes from, and the replicates of the current step."""

    kind: str  # "replicates" | "block_bootstrap" | "none"
    reason: str
    n_boot: int
    seed: int
    reps: list[WeakData] = field(default_factory=list)
    eq_reps: list[Equations] = field(default_factory=list)
    rep_until: list[float] = field(default_factory=list)
    resemblance: dict[str, Any] = field(default_factory=dict)
    sim_rig: Rig | None = None


def _replicate_rig(base: _Baseline) -> Rig:
    """The rig with the sensor chain calibrated on the log (what the replicates simulate)."""
    ch, rig = base.chain, base.rig
    vf = rig.sensors.velocity_filter_hz
    if ch.observer is not None and ch.observer["order"] == 1:
        vf = float(ch.observer["bandwidth_hz"])
    sensors = replace(rig.sensors, x_resolution=ch.x_step_m, theta_resolution=ch.theta_step_rad,
                      velocity_filter_hz=vf, current_noise=ch.current_noise_a)
    return replace(rig, sensors=sensors,
                   controller=replace(rig.controller, sample_time=ch.control_period_s))


def _plant_null(base: _Baseline, mode: str, n_boot: int, seed: int) -> _Null:
    """Gate G4's null of a one-coordinate rig: the block bootstrap.

    fricq's plant (:mod:`fricq.physics.plant`) re-creates such a run under its controller,
    but it holds no catalogue effect, so it cannot give the later steps' replicates (the
    accepted model through the chain); the block bootstrap of the recording's own
    residual needs no faithful plant.
    """
    if mode == "replicates":
        msg = (f"replicates are for a cart rig; a {base.rig.kind} rig is diagnosed against "
               "the block bootstrap (auto or block_bootstrap)")
        raise UsageError(msg, key="--null")
    return _Null("block_bootstrap", f"rig kind {base.rig.kind}: the replicate plant holds no "
                 "catalogue effect", n_boot, seed)


def _replica_wd(base: _Baseline, t: FloatArray, cols: list[FloatArray], source: str
                ) -> WeakData:
    """A simulated record (``i, x, theta, xdot, thetadot`` at the control rate) read the way
    the recording is: decimated to the log period, the command from the control law when
    the recording's is, the same hold."""
    d = max(1, int(round(base.chain.decimation)))
    i, x, th, xd, thd = (c[::d] for c in cols)
    r = Recording(t=t[::d] - t[0], i=i, x=x, theta=th, xdot=xd, thetadot=thd, source=source)
    if base.chain.command_from_law:
        law = control_law(r, base.rig)
        if law is not None:
            r = replace(r, i=law)
    return weak_data(r, hold=base.chain.hold_weight)


def _replicates(base: _Baseline, rec: Recording, sim_rig: Rig, n_boot: int, seed: int
                ) -> list[WeakData]:
    """Step-0 replicates: the weak-form baseline re-simulated by :func:`simulate_batch`
    through the calibrated chain, decimated to the log period."""
    rng = np.random.default_rng(seed)
    model = _null_model(base.eq, base.model)
    x0 = [(float(rec.x[0]) + rng.uniform(-0.01, 0.01),
           float(np.deg2rad(rng.uniform(-0.2, 0.2))), 0.0, 0.0) for _ in range(n_boot)]
    T = sim_rig.controller.sample_time
    lead = 1.0  # the limit cycle needs a moment to form from rest
    batch = simulate_batch(sim_rig.with_friction(model), [model] * n_boot,
                           duration=rec.duration + lead, x0=x0, seed=seed)
    k0 = int(round(lead / T))
    out = []
    for j in range(n_boot):
        cols = [batch.i[j, k0:], batch.x[j, k0:], batch.theta[j, k0:], batch.xdot[j, k0:],
                batch.thetadot[j, k0:]]
        try:
            out.append(_replica_wd(base, batch.t[k0:], cols, f"<replicate {j}>"))
        except InputError:
            continue
    return out


def _effect_replicates(base: _Baseline, null: _Null, rec: Recording, eq: Equations,
                       effects: list[tuple[str, dict[str, float]]], seed: int
                       ) -> list[WeakData]:
    """Replicates of a model with catalogue effects, which fricq's batched simulator cannot
    hold, from the plant of :mod:`fricq.diagnose.generator`."""
    from fricq.diagnose.generator import simulate_effects

    assert null.sim_rig is not None
    rig = null.sim_rig.with_friction(_null_model(eq, base.model))

    def one(j: int) -> WeakData | None:
        r = simulate_effects(rig, effects, duration=rec.duration, seed=seed + j)
        assert r.xdot is not None and r.thetadot is not None and r.theta is not None
        try:
            return _replica_wd(base, r.t, [r.i, r.x, r.theta, r.xdot, r.thetadot], r.source)
        except InputError:
            return None

    return [w for w in _pool_map(one, list(range(null.n_boot))) if w is not None]


def _residual_stats(eq: Equations) -> dict[str, float]:
    """What the resemblance check compares: residual floor, spectrum and whiteness."""
    stride = max(1, eq.width // max(1, int(eq.starts[1] - eq.starts[0])))
    r = eq.residual("cart")
    rr = r[::stride] - np.mean(r[::stride])
    spec = np.abs(np.fft.rfft(rr)) ** 2
    low = float(np.sum(spec[1:max(2, spec.size // 8)]) / max(np.sum(spec[1:]), 1e-300))
    scale = float(np.sqrt(np.mean(eq.cart_y[eq.cart_rows] ** 2)))
    return {"residual_rms_rel": float(np.sqrt(np.mean(r**2))) / max(scale, 1e-300),
            "low_frequency_share": low,
            "ljung_box_q": ljung_box(rr, lags=10, model_df=eq.cart_X.shape[1])[0]}


def _make_null(base: _Baseline, rec: Recording, n_boot: int, seed: int, mode: str) -> _Null:
    """Replicates when the replicate plant can hold the chain *and* they resemble the
    recording under the baseline; otherwise the block bootstrap (issue 13, 1)."""
    if n_boot == 0:
        return _Null("none", "n_boot = 0", 0, seed)
    if mode == "block_bootstrap":
        return _Null("block_bootstrap", "requested", n_boot, seed)
    if is_plant(base.rig):
        return _plant_null(base, mode, n_boot, seed)
    if len(base.records) > 1:
        if mode == "replicates":
            msg = ("replicates re-create one run; pooled records are diagnosed against the "
                   "block bootstrap (auto or block_bootstrap)")
            raise UsageError(msg, key="--null")
        return _Null("block_bootstrap", "pooled records: the replicate plant re-creates one "
                     "run", n_boot, seed)
    obs = base.chain.observer
    if mode == "auto" and obs is not None and obs["order"] > 1:
        return _Null("block_bootstrap", "the log's velocity observer is of second order, "
                     "which the replicate plant cannot hold", n_boot, seed)
    sim_rig = _replicate_rig(base)

    def batch(n: int, s: int) -> tuple[list[WeakData], list[float], list[Equations]]:
        reps = _replicates(base, rec, sim_rig, n, s)
        until = [float(r.t[0] + SELECT_SHARE * (r.t[-1] - r.t[0])) for r in reps]
        return reps, until, [build_equations(r, base.mech, [], select_until=u)
                             for r, u in zip(reps, until, strict=True)]

    # a few replicates decide whether they resemble the recording; the rest only then
    n0 = min(n_boot, RESEMBLE_N) if mode == "auto" else n_boot
    reps, until, eq_reps = batch(n0, seed)
    ok, detail = resemblance(_residual_stats(base.eq), [_residual_stats(e) for e in eq_reps])
    if (mode == "replicates" or ok) and n0 < n_boot:
        more = batch(n_boot - n0, seed + 7919)
        reps, until, eq_reps = reps + more[0], until + more[1], eq_reps + more[2]
    if mode == "replicates" or ok:
        return _Null("replicates", "the replicates resemble the recording" if ok else
                     "requested", n_boot, seed, reps, eq_reps, until, detail, sim_rig)
    return _Null("block_bootstrap", "the replicates do not resemble the recording under "
                 "the baseline model", n_boot, seed, resemblance=detail)


def _bootstrap_fits(base: _Baseline, eq: Equations, n_boot: int, seed: int, cache: dict
                    ) -> list[dict[str, CandidateFit]]:
    """The identical weak-form step on `n_boot` block-bootstrap replicates of the rows.

    Each replicate keeps the recording's regressors and puts moving blocks of the accepted
    model's own residual back on its fitted part, in the cart and the rod equation alike:
    the null "nothing beyond the accepted model, with the residual's own correlation".
    All replicates share each least-squares solve (:func:`fit_candidate_multi`).
    """
    wd = base.wd
    idx = np.flatnonzero(eq.cart_rows)
    ridx = np.flatnonzero(eq.rod_rows)
    cart_fit = eq.cart_X[idx] @ eq.base_coef("cart")
    rod_fit = eq.rod_X[ridx] @ eq.base_coef("rod")
    stride = max(1, int(eq.starts[1] - eq.starts[0]))
    rod_starts = eq.layout("rod")[1]
    rod_stride = max(1, int(rod_starts[1] - rod_starts[0]))
    Y = np.repeat(eq.cart_y[:, None], n_boot, axis=1)
    Y[idx] = cart_fit[:, None] + block_bootstrap(
        eq.cart_y[idx] - cart_fit, n_boot, int(BLOCK_S / (wd.dt * stride)), seed).T
    Yr = np.repeat(eq.rod_y[:, None], n_boot, axis=1)
    Yr[ridx] = rod_fit[:, None] + block_bootstrap(
        eq.rod_y[ridx] - rod_fit, n_boot, int(ROD_BLOCK_S / (wd.dt * rod_stride)), seed + 1).T
    done = {f.effect for f in eq.accepted}
    out: list[dict[str, CandidateFit]] = [{} for _ in range(n_boot)]
    for name, eff in EFFECTS.items():
        if (not eff.detectable or name in done or name in SHOOTING
                or name in ("presliding", "backlash")):
            continue
        fits = fit_candidate_multi(name, wd, eq, Y if eff.equation == "cart" else Yr, cache)
        for b, f in enumerate(fits):
            out[b][name] = f
    return out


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
                 q: float, *, interpolate: bool = False) -> dict[str, Any]:
    """Held-out k-step fit of `eq`'s model; `interpolate`: the applied command between
    two logged samples taken as their linear interpolation instead of the sample held
    (the interval's mean, ``(i_k + i_k+1) / 2``)."""
    out: dict[str, Any] = {}
    model = cart_model(eq, wd, Fs=Fs)
    if interpolate:
        c = model.current
        model = replace(model, current=0.5 * (c + np.concatenate([c[1:], c[-1:]])))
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


def _closed_loop(rec: Recording, base: _Baseline, friction: FrictionParams,
                 effects: list[tuple[str, dict[str, float]]], seed: int) -> dict[str, Any]:
    """Limit-cycle amplitude, period and stick fraction: recording versus re-simulation.

    The re-simulation runs the closed loop with the model (Karnopp-like base plus the
    accepted effects) in the plant of :mod:`fricq.diagnose.generator`, whose hooks hold
    every catalogue effect, through the sensor chain calibrated on the log; the measures
    are :mod:`fricq.validate.measures`.
    """
    if len(base.records) > 1:
        return _pooled_closed_loop(base, friction, effects, seed)
    if is_plant(base.rig):
        return plant_closed_loop(rec, base.rig, friction, effects, Fc=base.eq.ctx.Fc,
                                 x_step=base.q)
    from fricq.diagnose.generator import simulate_effects

    sim = simulate_effects(_replicate_rig(base).with_friction(friction), effects,
                           duration=rec.duration, seed=seed)
    res = base.q

    def stats(r: Recording) -> tuple[float, float | None, float]:
        return (amplitude(r.x), oscillation_period(r.t, r.x),
                stick_phases(r.t, r.x, x_tol=2 * res).fraction)

    real, model = stats(rec), stats(sim)
    keys = ("amplitude_x_m", "period_s", "stick_fraction")
    return {k: {"real": None if a is None else round(float(a), 5),
                "sim": None if b is None else round(float(b), 5)}
            for k, a, b in zip(keys, real, model, strict=True)}


def _pooled_closed_loop(base: _Baseline, friction: FrictionParams,
                        effects: list[tuple[str, dict[str, float]]], seed: int
                        ) -> dict[str, Any]:
    """The closed-loop check of pooled records: each record re-created on its own
    (``records``) under its own controller; on a one-coordinate rig the position RMSE is
    the rms over the records' samples and the fit % their mean."""
    per = [_closed_loop(r, replace(base, records=(r,), rig=g), friction, effects, seed)
           for r, g in zip(base.records, base.record_rigs, strict=True)]
    out: dict[str, Any] = {"records": per}
    ok = [(r, p) for r, p in zip(base.records, per, strict=True) if "position_rmse" in p]
    if ok:
        n = np.array([r.t.size for r, _p in ok], dtype=float)
        rmse = np.array([p["position_rmse"]["sim"] for _r, p in ok])
        out["position_rmse"] = {"real": ok[0][1]["position_rmse"]["real"],
                                "sim": round(float(np.sqrt(np.sum(n * rmse**2) / n.sum())), 9)}
        out["fit_pct"] = {"real": 100.0, "sim": round(float(np.mean(
            [p["fit_pct"]["sim"] for _r, p in ok])), 4)}
        out["controller"] = ok[0][1].get("controller", "")
        skipped = sorted({s for _r, p in ok for s in p.get("not_simulated", [])})
        if skipped:
            out["not_simulated"] = skipped
    return out


# --- locate ---------------------------------------------------------------------------

def _spans(t: FloatArray, mask: np.ndarray, n: int = 3) -> list[list[float]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    a, b = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    order = np.argsort(-(b - a))[:n]
    return [[round(float(t[a[k]]), 2), round(float(t[b[k] - 1]), 2)] for k in sorted(order)]


def _where(fit: CandidateFit, wd: WeakData, eq: Equations) -> dict[str, Any]:
    eff = EFFECTS[fit.effect]
    if fit.effect in SHOOTING or fit.effect in ("current_saturation", "backlash"):
        cur = eff.design(wd, eq.ctx, fit.nl)[1]
        assert cur is not None  # an input-path effect always gives its current
        contrib = np.abs(wd.project(wd.i - cur))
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


def _local_spans(wd: WeakData, spans: list[list[float]]) -> dict[str, Any]:
    """`spans` of pooled time as each record's own time, and the record of each (pooled
    records); unchanged for one record."""
    if wd.pieces is None or wd.piece_origin is None:
        return {"time_windows_s": spans}
    out, recs = [], []
    for a, b in spans:
        ka, kb = (int(round(v / wd.dt)) for v in (a, b))
        p = int(np.clip(np.searchsorted(wd.pieces, ka, side="right") - 1, 0,
                        len(wd.piece_origin) - 1))
        rec, t0 = wd.piece_origin[p]
        end = min(kb, int(wd.pieces[p + 1]) - 1)
        out.append([round(t0 + (ka - wd.pieces[p]) * wd.dt, 2),
                    round(t0 + (end - wd.pieces[p]) * wd.dt, 2)])
        recs.append(rec)
    return {"time_windows_s": out, "records": recs}


def _stick_where(wd: WeakData) -> dict[str, Any]:
    """Where pre-sliding shows: the stick segments ending in a break-away."""
    starts, horizon = stick_breakaway_segments(wd, t0=float(wd.t[0]), t1=float(wd.t[-1]))
    mask = np.zeros(wd.t.size, dtype=bool)
    for s in starts:
        mask[s:s + horizon] = True
    return {"equation": "cart", "segment_type": "stick",
            **_local_spans(wd, _spans(wd.t, mask) if starts.size else []),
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
            **_local_spans(wd, _spans(wd.t, mask)),
            "speed_band_m_s": band(np.abs(v), order_v),
            "position_band_m": band(x, order_x)}


# --- explain ----------------------------------------------------------------------------

#: Candidates that read the ratio of the current's gain to the inertia: the force constant
#: and the mass (exact alternatives on cart data, ``beta i`` against ``M xdd``), so a
#: misread gain of the logged current misreads either; and saturation, a gain below 1 at
#: the current's peaks (on the 200 Hz log of a 1 kHz loop it was "found" on 2 of 3 nulls
#: once the force constant was refused); and the load-dependent friction, whose column is
#: the current's magnitude (where the drive pushes along the motion, the current itself):
#: on that log it was named on 3 of 3 nulls, mu 0.20-0.26.
CURRENT_GAIN_EFFECTS = ("force_constant_error", "payload_mass", "current_saturation",
                        "load_dependent_friction")
#: Of them, those read with the logged current as the regressor (the force constant, a
#: clip of the current), whose reading shrinks by the share of the current the baseline
#: leaves unexplained (:func:`_gain_bracket`); the payload is read off the motion. Read
#: forward instead (the rest of the equation as the force constant's column) the scale
#: does not shrink, but its residual is then in drive units, right only where the
#: unexplained part is on the current: measured, it lost plant2's light-rig S9 to the
#: payload (CV gain 0.706 against 0.741) and, unrefused, named BAM's kp 100 1 Fc spring
#: a force constant (docs/realdata.md, "The force constant on a joint").
CURRENT_REGRESSOR_EFFECTS = ("force_constant_error", "current_saturation")


def _current_gain(wd: WeakData, mech: Any, until: float, eq: Equations | None = None
                  ) -> float:
    """The force-constant scale the weak form reads off `wd` on top of the baseline [-]:
    the logged current as a regressor, as the ``force_constant_error`` candidate reads it
    (`eq`: the equations of `wd` without findings up to `until`, when already built)."""
    eq = build_equations(wd, mech, [], select_until=until) if eq is None else eq
    rows = eq.cart_rows
    X = np.column_stack([eq.cart_X[rows], wd.project(mech.beta * wd.i)[rows]])
    return float(1.0 - lsq(X, eq.cart_y[rows])[-1])


def _current_gain_forward(wd: WeakData, mech: Any, until: float,
                          eq: Equations | None = None) -> float:
    """The same scale read the other way round [-]: the current (as the weak form holds
    it) as the target, one coefficient on the rest of the cart equation (inertia and
    known forces; friction and timing columns free), the gain its inverse.

    The two least-squares directions bracket the gain: the current-as-regressor reading
    (:func:`_current_gain`) is the forward one times the squared correlation of the
    current and the rest of the equation (both beyond the friction and timing columns),
    the share of the current's variance that the rest explains: an errors-in-variables
    shrinkage. Measured: 0.998-0.9995 of the forward reading on EMPS and plant2's nulls,
    0.80-0.93 on BAM's sinusoidal servo runs (the rigid joint explains 80-93 % of the
    duty), 0.92 on plant2's 200 Hz log of a 1 kHz loop (aliased chatter).
    """
    eq = build_equations(wd, mech, [], select_until=until) if eq is None else eq
    rows = eq.cart_rows
    cur = (1.0 - wd.hold) * wd.i + wd.hold * np.concatenate([wd.i[:1], wd.i[:-1]])
    drive = wd.project(mech.beta * cur)
    X = np.column_stack([eq.cart_X[rows], (drive - eq.cart_y)[rows]])
    coef = float(lsq(X, drive[rows])[-1])
    # a command that never drives (a zero-command log) has no gain to read: infinite
    return 1.0 / coef if coef != 0.0 else math.inf


#: Fewest samples in a weak-form window of the half-rate gain check. The window's bump
#: ``(1 - s^2)^4`` sampled on 9 points (what 100 ms leaves of a 189 Hz log read at half
#: rate) integrates ``phi'' t^2 / 2`` to 0.962 of ``phi`` and ``phi''`` to a non-zero sum:
#: on BAM's smooth runs that alone moved the gain from 0.85 to 0.55, while on windows of 13
#: or more samples (the same duration at both rates) it moved by 0.002-0.02. 15 samples
#: integrate it to 0.996.
HALF_RATE_MIN_WIDTH = 15


def _reread(base: _Baseline, w: WeakData, step: int, ph: int, dt: float | None,
            window_s: float) -> WeakData:
    """`w`'s samples ``ph, ph + step, ...`` read again as a weak form on windows of
    `window_s` [s] (`dt`: the resampling interval [s], or None for the samples' own), the
    hold weight scaled to the new sample interval."""
    kept = Recording(t=w.t[ph::step], i=w.i[ph::step], x=w.x[ph::step],
                     theta=w.theta[ph::step], source=base.source)
    # a joint's re-read weak form keeps its back-EMF and gravity load (without them the
    # drive alone explained BAM's swing at half rate: the gain read -0.26 for 0.85)
    return with_known_forces(weak_data(kept, hold=w.hold / step, dt=dt, window_s=window_s),
                             base.rig)


#: Gain-type candidates that are a force besides the drive (the payload's ``-delta_M a``):
#: :func:`_sampling_refusals` reads the gain with that force in the model at the value the
#: candidate fits. Unmodelled, such a force is read into the gain through its correlation
#: with the drive, by a share that differs between bands: BAM's kp 400 sin_time_square run
#: with a payload of 0.0063 kg m^2 concealed read 0.236 on its own windows, 0.380 and 0.376
#: at half rate (the untouched run 0.848, 0.859, 0.859), and the check refused the payload
#: that explained the motion; held at its fitted value 0.935, 0.909, 0.954. Held, not a
#: free column: on a cart the mass and the gain are exact alternatives, and with both free
#: the gain read 0.22-0.30 on plant2's heavy-2k-dec2 nulls (0.99 without). The load
#: friction is not held: its force is the drive's own magnitude, part of the gain (held,
#: BAM's untouched kp 800 sin_sin read 1.044 on its own windows and 1.009 on longer ones,
#: and its own load friction was refused as a band's misreading).
FORCE_GAIN_EFFECTS = ("payload_mass",)


def _sampling_forms(base: _Baseline) -> tuple[float, list[tuple[WeakData, float]],
                                             tuple[WeakData, float] | None]:
    """The weak forms :func:`current_sampling` reads the gain on: ``(half-rate window
    [s], [own, half-rate even, half-rate odd], windows twice the own or None)``, each with
    the time that ends its selection part [s]. Raises InputError or LinAlgError where a
    half-rate version cannot be read."""
    wd = base.wd
    own = wd.width * wd.dt
    window = max(own, HALF_RATE_MIN_WIDTH * 2.0 * wd.dt)
    forms = [(wd, base.t_sel), _read_form(base, 2, 0, window), _read_form(base, 2, 1, window)]
    try:
        # the same log on windows twice the diagnosis' own: an octave lower band
        longer: tuple[WeakData, float] | None = _read_form(base, 1, 0, 2.0 * own)
    except (InputError, np.linalg.LinAlgError):
        longer = None  # a log too short for the longer windows keeps the half-rate test
    return window, forms, longer


def _read_form(base: _Baseline, step: int, ph: int, win: float) -> tuple[WeakData, float]:
    """The record's weak form read again (:func:`_reread`: every `step`-th sample from
    `ph`, windows of `win` [s]) and the time that ends its selection part [s]; pooled
    records each read again and pooled again."""
    if len(base.record_wds) > 1:
        return pool_records([_reread(base, w, step, ph, step * w.dt, win)
                             for w in base.record_wds])
    return _reread(base, base.wd, step, ph, None, win), base.t_sel


def _gain_on(base: _Baseline, form: tuple[WeakData, float],
             accepted: Sequence[CandidateFit] = (), held: CandidateFit | None = None
             ) -> float:
    """:func:`_current_gain` on one weak form `form` with the `accepted` findings in the
    model and the force of `held` (:data:`FORCE_GAIN_EFFECTS`), each at its fitted
    coefficients (an accepted input-path effect, a delay, as its changed current).

    Held, not free: a free column is refitted on each band its own way, and the gain read
    moves with it. With a planted spring accepted as a free column, BAM's kp 800 pool read
    a gain that moved past G1's floor between the bands and refused the load-dependent
    friction its untouched record holds (0.041 at half rate; the baseline reading, spring
    unmodelled, moved by 0.009); held, by 0.011, as stable as the untouched pool's own
    reading (0.018)."""
    w, until = form
    eq = build_equations(w, base.mech, list(accepted), select_until=until)
    # the accepted cart columns follow the baseline's, in order (build_equations)
    c = np.concatenate([np.zeros(0), *(np.ravel(f.coef) for f in accepted
                                       if EFFECTS[f.effect].equation != "rod")])
    assert c.size == eq.cart_X.shape[1] - N_BASE
    y = eq.cart_y - eq.cart_X[:, N_BASE:] @ c
    if held is not None:
        cols, _cur = _design(held.effect, w, eq.ctx, held.nl)
        y = y - np.column_stack(cols) @ held.coef
    return _current_gain(w, base.mech, until,
                         replace(eq, cart_X=eq.cart_X[:, :N_BASE], cart_y=y))


def _gain_moves(est: Sequence[float], longer: float | None, floor: float
                ) -> tuple[float, float | None, bool]:
    """``(moved, moved_window, unseen)`` of the readings `est` (own windows, the two
    half-rate logs) and `longer` (windows twice the own, or None): the largest half-rate
    move, the longer windows' move, and whether the longer windows see no gain error
    where the own do (within `floor` of 1 or off 1 the other way)."""
    moved = max(abs(e - est[0]) for e in est[1:])
    moved_window = None if longer is None else abs(longer - est[0])
    # a drive's gain error is there in every band, with one sign: one the longer windows
    # do not see (their gain within G1's floor of 1, or off 1 the other way) is the band's
    # misreading, not the drive's (plant2's 500 Hz log of a 2 kHz loop, nothing wrong, 20 s:
    # 0.928 on 100 ms windows, 1.031 on 200 ms). A gain off 1 the same way in both bands
    # stays open (BAM's duty: 1.13 on 100 ms windows, 1.09 on 200 ms)
    unseen = bool(moved_window is not None and longer is not None and moved_window > floor
                  and (abs(1.0 - longer) <= floor or (1.0 - longer) * (1.0 - est[0]) < 0.0))
    return moved, moved_window, unseen


#: The weak forms the sampling check read the gain on (:func:`_sampling_forms` without
#: its window): the own and the two half-rate ones, and the longer windows' or None.
_Forms = tuple[list[tuple[WeakData, float]], tuple[WeakData, float] | None]


def current_sampling(base: _Baseline) -> dict[str, Any]:
    """Does the logged current measure the applied force's gain? (issue 13, 1)

    A log decimated from its control loop keeps one command of several; where the command
    chatters faster than the log's Nyquist rate, the kept samples alias that chatter into
    the band of the weak form, and the current's gain is misread (measured on the
    independent plant: a 1 kHz loop logged at 200 Hz read a force-constant scale of 0.79
    with nothing wrong, and a log of every command read at half its rate 0.54 instead of
    1.00). The check reads the gain again on the log's two half-rate versions (even and odd
    samples); where it moves by more than gate G1's floor (3 %), the gain is not
    identified from this log. The half-rate windows last as long as the diagnosis' own or,
    where that leaves them fewer than :data:`HALF_RATE_MIN_WIDTH` samples, as long as that
    many half-rate samples: a coarser quadrature would move the gain by itself (BAM's
    189 Hz runs: 0.85 -> 0.55 on 9 samples). The reference stays the gain the candidates
    read, on the diagnosis' own windows: a gain that moves with the window length (aliased
    chatter, which short windows pass) is refused as well (plant2's 200 Hz log of a 1 kHz
    loop: 0.80 on its 100 ms windows, 0.93 on 150 ms ones at either rate). The gain is
    also read at the log's own rate on windows twice the diagnosis' own (an octave lower
    band): a drive's gain error is there in every band with one sign, so where those
    windows read a gain within G1's floor of 1 (or off 1 the other way) and the diagnosis'
    own windows do not, the gain is the band's misreading (plant2's 500 Hz log of a 2 kHz
    loop: 0.92 on 100 ms windows, 1.01 on 200 ms ones, with nothing wrong; with the 8 %
    error concealed 0.84 and 0.93).
    The largest of the moves is reported as ``gain_uncertainty``. A log that holds every
    command (decimation 1 with the control period known) is not tested: halving it would
    add an aliasing it does not have.

    This is the reading on the baseline, before any finding; the selection reads it again
    at each step (:func:`_sampling_refusals`), with the step's accepted findings in the
    model and a payload candidate's own force (:data:`FORCE_GAIN_EFFECTS`) at its fitted
    value, and refuses each gain-type candidate on its own reading
    (``not_identified_by_step``, added by :func:`_select`).
    """
    return _sampling_check(base)[0]


def _sampling_check(base: _Baseline) -> tuple[dict[str, Any], _Forms | None]:
    """:func:`current_sampling`, and the weak forms it read the gain on (None where it
    did not read them), which the selection reads again at each step."""
    ch, wd = base.chain, base.wd
    floor = EFFECTS["force_constant_error"].size({"scale": 1.0}, wd, base.eq.ctx)[1]
    bracket, short = _gain_bracket(base, floor)
    if ch.decimation <= 1.01 and ch.sources.get("control_period") != "assumed":
        return {"checked": False, "reason": "the log holds every command", **bracket,
                "not_identified": list(short), "not_identified_bracket": list(short)}, None
    own = wd.width * wd.dt
    try:
        window, forms, long_form = _sampling_forms(base)
        est = [_gain_on(base, f) for f in forms]
    except (InputError, np.linalg.LinAlgError) as err:
        return {"checked": False, "reason": f"the half-rate log cannot be read ({err})",
                **bracket, "not_identified": list(short),
                "not_identified_bracket": list(short)}, None
    try:
        longer: float | None = None if long_form is None else _gain_on(base, long_form)
    except (InputError, np.linalg.LinAlgError):
        longer = None
    moved, moved_window, unseen = _gain_moves(est, longer, floor)
    worst = max(moved, moved_window or 0.0)
    refused = CURRENT_GAIN_EFFECTS if moved > floor or unseen else short
    # where the own windows are refused, the longer windows are read again on windows
    # three times the own: a gain that is one constant of the log reads alike in both
    # (plant2's 200 Hz log of a 1 kHz loop, 60 s, seeds 100-105: 0.985-1.004 and
    # 0.987-1.012 with nothing wrong, 0.907-0.920 and 0.920-0.934 with an 8 % error).
    # Their own half-rate logs are no test: they alias the chatter more (0.93-0.98 there)
    longest = None
    if refused == CURRENT_GAIN_EFFECTS and longer is not None and len(base.record_wds) <= 1:
        try:
            w3, until3 = _read_form(base, 1, 0, 3.0 * own)
            longest = _current_gain(w3, base.mech, until3)
        except (InputError, np.linalg.LinAlgError):
            longest = None
    agree = longest is not None and longer is not None and abs(longest - longer) <= floor
    return {"checked": True, "high_band_share": round(_high_band_share(wd.i, wd.dt), 5),
            "half_rate_window_s": round(window, 4),
            "scale_log": round(est[0], 4),
            "scale_half_rate": [round(e, 4) for e in est[1:]], "moved": round(moved, 4),
            "scale_long_windows": None if longer is None else round(longer, 4),
            "long_window_s": round(2.0 * own, 4),
            "moved_window": None if moved_window is None else round(moved_window, 4),
            "scale_longest_windows": None if longest is None else round(longest, 4),
            "long_windows_fit": bool(agree),
            "gain_uncertainty": round(worst, 4), "longer_windows_see_no_error": unseen,
            "allowed": floor, "stable": bool(moved <= floor),
            "note": "" if not (moved > floor or unseen) else (
                "the current's gain moves when the log is read at half its rate, or the "
                "windows twice as long see no gain error (or one of the other sign): it is "
                "not one constant of this log (aliased chatter where the command has "
                "power near a quarter of the log rate, a gain that depends on the band, or "
                "one the record hardly determines), so neither a force-constant error, a "
                "payload mass, a current saturation nor a load-dependent friction is "
                "identified from it (read on the baseline; the selection reads it again "
                "with each step's findings and a payload candidate's own force in the "
                "model: not_identified_by_step)"),
            **bracket, "not_identified": list(refused),
            "not_identified_bracket": list(short)}, (forms, long_form)


def _sampling_refusals(base: _Baseline, sampling: dict[str, Any], forms: _Forms | None,
                       accepted: Sequence[CandidateFit],
                       fits: dict[str, CandidateFit]) -> tuple[str, ...]:
    """The gain-type candidates of one selection step that gate G6's sampling check
    refuses: :func:`current_sampling`'s rule on the gain read with the step's `accepted`
    findings in the model; a payload candidate only where the gain also moves with its own
    fitted force in the model (:func:`_gain_on`), so a force that explains the motion is
    not refused for being missing from the reading that judges it. The bracket's refusals
    (``not_identified_bracket``) stand. `forms`: :func:`_sampling_forms`' weak forms
    (None where the check did not run: its baseline refusals stand)."""
    if forms is None or not sampling.get("checked"):
        return tuple(sampling.get("not_identified", ()))
    floor = float(sampling["allowed"])
    out = set(sampling.get("not_identified_bracket", ()))

    def moves(held: CandidateFit | None) -> bool:
        # the gain read with the step's model (and `held`'s force) is not one constant
        try:
            est = [_gain_on(base, f, accepted, held) for f in forms[0]]
            longer = None if forms[1] is None else _gain_on(base, forms[1], accepted, held)
        except (InputError, np.linalg.LinAlgError):
            return True  # the reading cannot be made: not identified
        moved, _mw, unseen = _gain_moves(est, longer, floor)
        return moved > floor or unseen

    plain: bool | None = None
    for name in CURRENT_GAIN_EFFECTS:
        if name not in fits or name in out:
            continue
        if plain is None:
            plain = moves(None)
        # a payload is refused only where the gain moves both without its force and with
        # it: a model of either kind that reads one gain across the log's sampling is one
        # the log measures (without it: BAM pools whose planted payload dominates the
        # duty, read 0.06-0.02 in every band; with it: the single runs above)
        if plain and (name not in FORCE_GAIN_EFFECTS or moves(fits[name])):
            out.add(name)
    return tuple(n for n in CURRENT_GAIN_EFFECTS if n in out)


def _long_window_finding(base: _Baseline, null: _Null, rec: Recording, eq: Equations,
                         findings: list[Finding], sampling: dict[str, Any],
                         own_fits: dict[str, CandidateFit], seed: int
                         ) -> tuple[Finding, Equations, dict[str, CandidateFit]] | None:
    """The gain-type candidates (:data:`CURRENT_GAIN_EFFECTS`) fitted and gated on the
    longer windows, where :func:`current_sampling` refused the diagnosis' own but the
    windows twice and three times as long read one gain (``long_windows_fit``).

    The longer windows are an octave lower band, below what a decimated log aliases: on
    plant2's 200 Hz log of a 1 kHz loop (60 s, seeds 100-102) they read a concealed 8 %
    force-constant error at 0.907-0.920, payload 0.154-0.166 kg for 0.15 and a
    load-dependent mu 0.110-0.126 for 0.1, while the own windows read 0.70-0.73, and with
    nothing wrong no gain-type candidate passed G1-G3 there (seeds 100-105). Every gate
    is the usual one, G4 against the block bootstrap of the longer windows' own residual
    (the replicates' weak forms are on the own windows: that null is not rebuilt), the
    bracket (:func:`_gain_bracket`) read on them as well. Returns ``(finding, the accepted
    model on the own windows, the candidates' fits)`` or None.
    """
    if (not sampling.get("long_windows_fit") or null.kind != "block_bootstrap"
            or any(f.effect in CURRENT_GAIN_EFFECTS for f in findings)
            or len(findings) >= MAX_TERMS):
        return None
    wd = base.wd
    try:
        # the weak form current_sampling read its longer windows' gain on
        wl = _reread(base, wd, 1, 0, None, float(sampling["long_window_s"]))
        el = build_equations(wl, base.mech, list(eq.accepted), select_until=base.t_sel,
                             Fc=eq.ctx.Fc)
    except (InputError, np.linalg.LinAlgError):
        return None
    long_base = replace(base, wd=wl, eq=el)
    _, refused = _gain_bracket(long_base, float(sampling["allowed"]))
    cache: dict = {}
    fits = run_step(wl, el, select_until=base.t_sel, q=base.q, Fs=base.Fs, cache=cache)
    gain = {n: f for n, f in fits.items() if n in CURRENT_GAIN_EFFECTS and n not in refused}
    if not any(f.passes() for f in gain.values()):
        return None
    null_max, per, _ = _step_null(long_base, null, el, len(findings), cache)
    ok = [f for f in gain.values() if f.passes() and _g4(f, null_max, per, null.kind)
          and not _confounded(f.effect, findings)]
    if not ok:
        return None
    best = _prefer_nesting(max(ok, key=lambda f: f.gain), ok)
    family = {best.effect, *EFFECTS[best.effect].alternatives}
    if any(family & set(EFFECTS[n].nests)
           and all(v for g, v in f.gates().items() if g != "physics")
           for n, f in own_fits.items()):
        # a candidate that holds it as a special case (backlash: the motor-side mass)
        # explains the own windows past G1-G3, and the longer windows cannot order the
        # two (they hold no shooting segments): plant2's dec5 backlash (S11) read a
        # force-constant scale of 0.85 on them, named until this was checked
        return None
    new_el = build_equations(wl, base.mech, [*el.accepted, best], select_until=base.t_sel,
                             Fc=el.ctx.Fc)
    done = [(f.effect, f.parameters) for f in findings]
    found = _finding(long_base, rec, best, gain, el, new_el, done, null_max, null.n_boot,
                     False, seed)
    found = replace(found, evidence=found.evidence + (
        f" (read on windows of {sampling['long_window_s']:.3g} s: the diagnosis' own "
        "misread the current's gain on this log)"))
    new_eq = build_equations(wd, base.mech, [*eq.accepted, best], select_until=base.t_sel,
                             Fc=eq.ctx.Fc)
    return found, new_eq, gain


def _explained_share(wd: WeakData, mech: Any, until: float) -> tuple[float, float]:
    """``(share, forward scale)``: :func:`_current_gain` over :func:`_current_gain_forward`
    (one set of equations for both readings)."""
    eq = build_equations(wd, mech, [], select_until=until)
    fwd = _current_gain_forward(wd, mech, until, eq)
    return (_current_gain(wd, mech, until, eq) / fwd if fwd != 0 else 0.0), fwd


def _gain_bracket(base: _Baseline, floor: float
                  ) -> tuple[dict[str, Any], tuple[str, ...]]:
    """The current's gain read both ways (:func:`_current_gain_forward`), and the effects
    refused where the current-as-regressor reading falls short of the other by more than
    `floor` (:data:`CURRENT_REGRESSOR_EFFECTS`): their parameters would shrink by that
    ratio, and an untouched record would hold a gain below 1 that any effect correlated
    with the current (a spring under a position loop) raises past the gates.

    A real saturation lowers the share itself (plant2's S8, clipping 5-20 % of the
    samples: 0.55-0.92), so ``current_saturation`` is refused only where no level of its
    grid, clipping the current, brings the share back within `floor` (the best level is
    reported as ``explained_share_clipped``).
    """
    wd, mech, until = base.wd, base.mech, base.t_sel
    try:
        share, fwd = _explained_share(wd, mech, until)
        clipped = share
        if 1.0 - share > floor:
            levels = EFFECTS["current_saturation"].grid(wd, base.eq.ctx)[::5]
            clipped = max(_explained_share(replace(wd, i=np.clip(wd.i, -lv, lv)), mech,
                                           until)[0] for lv in levels)
    except (np.linalg.LinAlgError, ZeroDivisionError):
        return {"explained_share": None}, ()
    refused = tuple(n for n, sh in zip(CURRENT_REGRESSOR_EFFECTS, (share, clipped),
                                       strict=True) if 1.0 - sh > floor)
    return {"explained_share": round(share, 4), "scale_forward": round(fwd, 4),
            "explained_share_clipped": round(clipped, 4),
            "bracket_note": "" if not refused else (
                f"the baseline explains {100 * share:.0f} % of the current's variance (beyond "
                f"friction and timing; {100 * clipped:.0f} % with the current clipped at the "
                "best saturation level): read with the current as regressor, its gain shrinks "
                f"by that share, so {' and '.join(refused)} is not identified from this "
                "record (a payload, read off the motion, is)")}, refused


def _high_band_share(i: FloatArray, dt: float) -> float:
    """Share of the variance of `i` above a quarter of the sample rate ``1 / dt`` [-]: the
    band the half-rate logs fold (aliased chatter spreads evenly up to the Nyquist rate,
    so about half of it lies there). Reported with the check, to tell its two causes."""
    power = np.abs(np.fft.rfft(np.asarray(i, dtype=float) - float(np.mean(i)))) ** 2
    f = np.fft.rfftfreq(np.size(i), dt)
    return float(power[f > 0.25 / dt].sum() / max(float(power.sum()), 1e-300))


def _null_max(steps: list[dict[str, CandidateFit]]) -> tuple[float, dict[str, float]]:
    """The family-wise null statistic and each candidate's own null maximum.

    The replicate's statistic is what the identical selection step would accept: the
    largest gain among its candidates that pass gates G1-G3 and G6 (0 when none does).
    ``rail_tilt`` stays out of the family maximum (see :func:`_g4`).
    """
    per: dict[str, float] = {}
    best = 0.0
    for fits in steps:
        for name, f in fits.items():
            g = f.gain if f.passes() else 0.0
            per[name] = max(per.get(name, 0.0), g)
            if name != "rail_tilt":
                best = max(best, g)
    return best, per


def _alternatives(best: CandidateFit, fits: dict[str, CandidateFit]) -> tuple[str, ...]:
    # rail_tilt's gain is the asymmetric-versus-symmetric Coulomb test, not a competing
    # explanation of the same residual: it is an alternative only as an exact confound
    out = [n for n, f in fits.items() if n not in (best.effect, "rail_tilt") and f.physical
           and f.size >= f.floor and best.gain - f.gain <= TIE_GAIN]
    for alt in EFFECTS[best.effect].alternatives:
        if alt not in EFFECTS and alt not in out:  # exact confounds outside the catalogue
            out.append(alt)
    return tuple(out)


def _evidence_text(f: CandidateFit, null_max: float, n_boot: int) -> str:
    boot = (f"beats the largest gain of any candidate in all {n_boot} bootstrap replicates "
            f"({100 * null_max:.1f} %)") if n_boot else "no bootstrap (n_boot = 0)"
    text = (f"held-out CV gain {100 * f.gain:.1f} % (wins {f.folds_won}/8 folds), "
            f"dBIC {f.dbic:.0f} on n_eff, effect size {f.size:.3g} {f.unit} "
            f"(floor {f.floor:.3g}); {boot}")
    if f.effect == "presliding" and isinstance(f.nl, tuple):
        # which of the two contact laws read the stick segments (sigma0 is that law's)
        law, _sigma0, ratio = f.nl
        text += ("; contact law: elasto-plastic (a damped spring to an anchor while stuck, "
                 f"break-away at >= {ratio:g} Fc)" if law == "anchor"
                 else "; contact law: LuGre bristles")
    return text


# --- selection ---------------------------------------------------------------------------

@dataclass(slots=True, eq=False)
class _Selection:
    """Forward selection's outcome."""

    findings: list[Finding]
    eq: Equations
    first: dict[str, CandidateFit]
    last: dict[str, CandidateFit]
    null_history: list[float | None]
    null_eqs: list[Equations]
    current_sampling: dict[str, Any] = field(default_factory=dict)


def _g4(f: CandidateFit, null_max: float, per: dict[str, float], kind: str) -> bool:
    """Gate G4 against the step's null.

    ``rail_tilt`` is the asymmetric-versus-symmetric Coulomb test, and the baseline is
    already asymmetric: on cart data a constant force *is* an asymmetric Coulomb level
    (DIAGNOSE.md B5), so it is never selected as missing physics (selected, it called the
    light rig's own 0.05 N asymmetry a tilt on a null record) and stays out of everyone
    else's maximum; the offset and its equivalent tilt are reported in
    ``evidence.coulomb_offset``, ambiguous by nature.
    Under the block bootstrap the shooting candidates (no weak rows to resample) need the
    lower 5 % bound of their segment-bootstrapped gain above the CV floor as well.
    """
    if f.effect == "rail_tilt":
        return False
    if kind == "block_bootstrap" and f.ci_low is not None:
        return f.gain > null_max and f.ci_low >= MIN_CV_GAIN
    return f.gain > null_max


#: Exact alternatives on any cart record, closed loop or not: the equation of motion
#: ``(M + m) x'' = beta i - F + ...`` reads a mass error as a gain error of the current
#: (``beta i`` against ``M xdd``, see :data:`CURRENT_GAIN_EFFECTS`), so either one is the
#: other's column up to the friction terms the model already holds; the catalogue's other
#: alternatives are near confounds under a controller (a gain is partly a spring).
EXACT_TWINS = {"payload_mass": ("force_constant_error",),
               "force_constant_error": ("payload_mass",)}


def _kin(name: str) -> set[str]:
    # an effect with the effects it holds as special cases (backlash: payload_mass) and
    # its exact twins, which read its column (not those of a part it nests: a backlash's
    # gap is identified on its own, and a spring may follow it)
    return {name, *EFFECTS[name].nests, *EXACT_TWINS.get(name, ())}


def _confounded(name: str, findings: list[Finding]) -> bool:
    """`name` is a catalogue alternative of an accepted finding (or it of `name`), or
    either holds the other, or its alternative, as a special case.

    Such a pair is nearly confounded on closed-loop cart data (DIAGNOSE.md: the current
    holds K X, so a force-constant error is partly a spring and a mass): once one is
    accepted, the other's gain is largely the first one's misfit (a 0.03 kg mass after a
    force-constant error on plant2's light rig), so it is named as an alternative, never
    as a second finding. A backlash finding holds a motor-side mass, so neither a payload
    mass nor its exact alternative, a force-constant error, follows it.

    Exact twins (:data:`EXACT_TWINS`) stand in for each other here: a rule that keeps the
    force constant from following a finding must keep its twin, the mass, from it too.
    Without it plant2 heavy-500-obs1 S12 named a 0.12-0.18 kg payload after its load
    friction on 10 of 10 seeds (mu 0.3 within 2 %; the plant has no payload), the gain
    error that the load friction's alternative, the force constant, is blocked from (CV
    gain 0.25 against the payload's 0.22, seed 100). Its cause: a current loop the log does
    not state (0.3 ms) smooths the command's chatter, and ``|i|`` of the logged command
    over-reads the load where the drive brakes; the load friction's quadrants read
    0.306 driving and 0.205 braking (0.305, 0.292 without the loop), and half their
    difference, ``0.05 beta i``, is a gain error. The replicates (no current loop) never
    show it (payload gain at most 0.001), so gate G4 cannot refuse it.
    """
    mine = _kin(name)
    for f in findings:
        theirs = _kin(f.effect)
        if mine & theirs:
            return True
        if any(a in theirs for n in mine for a in EFFECTS[n].alternatives):
            return True
        if any(a in mine for n in theirs for a in EFFECTS[n].alternatives):
            return True
    return False


def _unabsorbed(f: CandidateFit, findings: list[Finding], at: list[int],
                step_fits: list[dict[str, CandidateFit]], path: list[Equations]) -> bool:
    """`f` (a candidate of the last step) is not confounded with an accepted finding
    (:func:`_confounded`), or no finding it is confounded with took its share.

    `at`: the step of each finding; `step_fits`, `path`: each step's candidates and the
    accepted model it fitted them on.

    A confound rule keeps a candidate from following a finding because the finding
    explains what it would (its gain after it is the finding's misfit). Whether it did is
    measured on the weak form's own footing: the held-out SSE the candidate removes on
    top of the finding (its CV gain times the accepted model's held-out SSE,
    :func:`fricq.diagnose.select.heldout_sse`) against what the same term
    (:func:`_same_term`) removed in the step the finding was accepted in, and so for its
    exact twins. Where they remove no less after the finding, the finding did not explain
    them and the pair is separable on this record; a near confound that the finding
    absorbs removes less (an exact one nothing). All must be weak-form effects (multiple
    shooting scores segments, not these rows). Measured on BAM's pools with a planted
    2 Fc payload (docs/realdata.md, "Untouched findings a planted record loses"): the
    record's own load-dependent friction, which the unmodelled payload had hidden (CV
    gain 0.05-0.18, 3-7 folds), passed every gate after it (0.57-0.69, mu within 2-9 %
    of the untouched record's) and had been dropped as the alternative of the payload's
    twin.
    """
    k = len(step_fits) - 1
    # an exact twin reads the candidate's column (EXACT_TWINS): what the finding took
    # from the twin it took from the candidate (BAM's pool of all gains with a planted
    # cogging: the force constant's CV gain 0.22-0.28 before the load friction, -0.02
    # after it; the payload's 0.00 before, 0.08-0.15 after, named third: the load
    # friction's misfit, as on plant2 S12)
    kin = (f.effect, *EXACT_TWINS.get(f.effect, ()))
    for F, j in zip(findings, at, strict=True):
        if not _confounded(f.effect, [F]):
            continue
        if F.effect in kin or not weak_form(F.effect):
            return False
        for n in kin:
            before, now = step_fits[j].get(n), step_fits[k].get(n)
            if before is None or now is None or not weak_form(n):
                return False
            equation = EFFECTS[n].equation
            if (not _same_term(before, now)
                    or now.gain * heldout_sse(path[k], equation)
                    < before.gain * heldout_sse(path[j], equation)):
                return False
    return True


def _same_term(a: CandidateFit, b: CandidateFit) -> bool:
    """`a` and `b` fit one term: the same profiled value and coefficients of the same
    signs. Only then does the gain of one against the other's say what a finding took
    from it: BAM's kp-400 sin_time_square run with a planted 1 Fc spring had a patch of
    gain -0.65 before its load friction (the load friction's image) and one of +0.62 on
    another band after it (the spring's), which came before the spring."""
    return (repr(a.nl) == repr(b.nl) and a.coef.shape == b.coef.shape
            and bool(np.all(np.sign(a.coef) == np.sign(b.coef))))


def _prefer_nesting(best: CandidateFit, ok: list[CandidateFit]) -> CandidateFit:
    """`best`, or a candidate that holds it or its exact alternative as a special case and
    is its equal in the weak form (within :data:`TIE_GAIN`) or beats its model held out
    by multiple shooting (:attr:`CandidateFit.beats`).

    A nesting candidate passes its gates only with its extra part identified (backlash:
    its gap wins held out against the motor-side mass alone, by multiple shooting), so it
    explains all that the nested one does and more, which the weak-form gain cannot show
    (it scores the mass column alone). On plant2's backlash the force-constant scale came
    first by 0.3 points of CV gain over that mass on the heavy rig (a closed-loop current
    ``-K X / beta`` lets a gain take up part of the gap's misfit as spring and damping
    terms too) and by 6 points on the light rig, whose command chatters, while the
    scale's own k-step prediction was no better than the baseline's (466 against 462
    counts^2 on light-1k seed 100; the gap's 304): the weak form cannot order them, the
    shooting can.
    """
    family = {best.effect, *EFFECTS[best.effect].alternatives}
    for f in sorted(ok, key=lambda c: -c.gain):
        if (f is not best and family & set(EFFECTS[f.effect].nests)
                and (best.gain - f.gain <= TIE_GAIN or best.effect in f.beats)):
            return f
    return best


def _step_null(base: _Baseline, null: _Null, eq: Equations, step: int, cache: dict,
               progress: Callable[[int, int], Any] | None = None
               ) -> tuple[float, dict[str, float], list[Equations]]:
    if null.kind == "block_bootstrap":
        rep_fits = _bootstrap_fits(base, eq, null.n_boot, null.seed + 1000 * step, cache)
        eqs = []
    elif null.kind == "replicates":
        eqs = null.eq_reps
        rep_fits = _replicate_steps(null.reps, eqs, null.rep_until, base.q, base.Fs,
                                    progress)
    else:
        return 0.0, {}, []
    null_max, per = _null_max(rep_fits)
    return null_max, per, eqs


def _finding(base: _Baseline, rec: Recording, best: CandidateFit,
             fits: dict[str, CandidateFit], eq: Equations, new_eq: Equations,
             done: list[tuple[str, dict[str, float]]], null_max: float, n_null: int,
             closed_loop: bool, seed: int) -> Finding:
    wd, Fs, t_sel, q = base.wd, base.Fs, base.t_sel, base.q
    # the drive gain and the mass are reported off the rod-free cart equation (the
    # counted angle's edges are in the current too: select.rod_free_target)
    params = rod_free_params(best, wd, eq)
    before = _heldout_fit(wd, eq, Fs, t_sel, q)
    after = _heldout_fit(wd, new_eq, Fs, t_sel, q)
    if closed_loop:
        before["closed_loop"] = _closed_loop(rec, base, _null_model(eq, base.model), done,
                                             seed)
        after["closed_loop"] = _closed_loop(rec, base, _null_model(new_eq, base.model),
                                            [*done, (best.effect, params)], seed)
    alts = _alternatives(best, fits)
    gates = {"cv_gain": round(best.gain, 4), "folds_won": best.folds_won,
             "dbic": round(best.dbic, 1), "bootstrap_null_max": round(null_max, 4),
             "n_boot": n_null, "effect_size": best.size, "floor": best.floor}
    if best.ci_low is not None:
        gates["segment_ci_low"] = round(best.ci_low, 4)
    return Finding(
        effect=best.effect, parameters={k: float(v) for k, v in params.items()},
        alternatives=alts, where=_where(best, wd, eq),
        alternative_parameters={a: {k: float(v) for k, v in
                                    rod_free_params(fits[a], wd, eq).items()}
                                for a in alts if a in fits},
        fit_before=before, fit_after=after, evidence=_evidence_text(best, null_max, n_null),
        gates=gates, experiment=EFFECTS[best.effect].experiment)


def _select(base: _Baseline, null: _Null, rec: Recording, *, closed_loop: bool, seed: int,
            report: Callable[[float], None]) -> _Selection:
    """Forward selection: each step fits every candidate once on the recording and on the
    step's null, and accepts the best candidate passing every gate."""
    wd, eq = base.wd, base.eq
    findings: list[Finding] = []
    first: dict[str, CandidateFit] = {}
    fits: dict[str, CandidateFit] = {}
    history: list[float | None] = []
    null_eqs: list[Equations] = []
    cache: dict = {}
    path = [eq]  # the accepted model after 0, 1, ... findings
    sampling, forms = _sampling_check(base)
    by_step: list[list[str]] = []
    pending: list[tuple[str, dict[str, float]]] | None = None
    # each step's candidates and the step of each finding (_unabsorbed)
    step_fits: list[dict[str, CandidateFit]] = []
    at: list[int] = []
    for step in range(MAX_TERMS):
        fits = run_step(wd, eq, select_until=base.t_sel, q=base.q, Fs=base.Fs, cache=cache)
        # gate G6's sampling check, read again with this step's model (_sampling_refusals)
        refused = _sampling_refusals(base, sampling, forms, eq.accepted, fits)
        by_step.append(list(refused))
        if refused:
            fits = {n: replace(f, identified=False) if n in refused else f
                    for n, f in fits.items()}
        step_fits.append(fits)
        if step == 0:
            first = fits
        if not any(f.passes() and f.effect != "rail_tilt" for f in fits.values()):
            # gate G4 can only refuse: with no candidate through the other gates the step
            # accepts nothing whatever its null says, so the null is not run (the same
            # verdict; on a null record the replicate steps were most of the time)
            history.append(None)
            if step == 0 and null.kind == "replicates":
                null_eqs = null.eq_reps
            break
        if pending is not None:
            _next_replicates(base, null, rec, eq, pending, seed + 1000 * step)
            pending = None

        def step_done(done: int, total: int, step: int = step) -> None:
            report(0.3 + 0.6 * (step + done / max(total, 1)) / MAX_TERMS)

        null_max, per, null_eqs = _step_null(base, null, eq, step, cache, step_done)
        report(0.3 + 0.6 * (step + 1) / MAX_TERMS)
        history.append(null_max)
        ok = [f for f in fits.values() if f.passes() and _g4(f, null_max, per, null.kind)
              and _unabsorbed(f, findings, at, step_fits, path)]
        if not ok:
            break
        best = _prefer_nesting(max(ok, key=lambda f: f.gain), ok)
        new_eq = build_equations(wd, base.mech, [*eq.accepted, best], select_until=base.t_sel,
                                 Fc=eq.ctx.Fc)
        done = [(f.effect, f.parameters) for f in findings]
        at.append(step)
        n_null = len(null_eqs) if null.kind == "replicates" else null.n_boot
        # the closed-loop re-simulations are run once per model after the selection
        findings.append(_finding(base, rec, best, fits, eq, new_eq, done, null_max, n_null,
                                 False, seed))
        eq = new_eq
        path.append(eq)
        if null.kind == "replicates" and step + 1 < MAX_TERMS:
            pending = [(f.effect, f.parameters) for f in findings]  # when the next step needs it
    if sampling.get("long_windows_fit"):
        # the gain-type effects the own windows could not read, on the longer ones
        extra = _long_window_finding(base, null, rec, eq, findings, sampling, fits, seed)
        if extra is not None:
            findings.append(extra[0])
            eq = extra[1]
            path.append(eq)
            fits = {**fits, **extra[2]}
    if findings and null.kind == "replicates":
        # the replicates of the accepted model, unless its step never needed them
        null_eqs = null.eq_reps if pending is None else []
    if closed_loop and findings:
        _closed_loops(base, rec, findings, path, seed)
    sampling = {**sampling, "not_identified_by_step": by_step}
    return _Selection(findings, eq, first, fits, history, null_eqs, sampling)


def _closed_loops(base: _Baseline, rec: Recording, findings: list[Finding],
                  path: list[Equations], seed: int) -> None:
    """Each finding's closed loop before and after it (:func:`_closed_loop`), in place.

    The model after finding k is the model before finding k + 1, so each of the
    ``len(findings) + 1`` models is simulated once, all of them at the same time on threads
    (the plant's kernel releases the GIL): they were half of an explained record's time.
    """
    effects = [(f.effect, f.parameters) for f in findings]

    def one(k: int) -> dict[str, Any]:
        model = _null_model(path[k], base.model)
        try:
            return _closed_loop(rec, base, model, effects[:k], seed)
        except (ZeroDivisionError, FloatingPointError, ValueError) as err:
            # a report figure, not the verdict: a model the plant cannot run (no Coulomb
            # level left, say) gets its reason instead of ending the diagnosis
            return {"unavailable": f"the closed loop of this model cannot be simulated "
                                   f"({type(err).__name__}: {err}; Fc+ {model.Fc_pos:.3g} N, "
                                   f"Fc- {model.Fc_neg:.3g} N)"}

    sims = _pool_map(one, list(range(len(findings) + 1)))
    for k, f in enumerate(findings):
        f.fit_before["closed_loop"] = sims[k]
        f.fit_after["closed_loop"] = sims[k + 1]


def _next_replicates(base: _Baseline, null: _Null, rec: Recording, eq: Equations,
                     effects: list[tuple[str, dict[str, float]]], seed: int) -> None:
    """The next step's null, in place: the accepted model (baseline plus the findings)
    re-simulated through the calibrated chain, each replicate then put through the
    identical path (fit the accepted effects in order)."""
    null.reps = _effect_replicates(base, null, rec, eq, effects, seed)
    null.rep_until = [float(r.t[0] + SELECT_SHARE * (r.t[-1] - r.t[0])) for r in null.reps]
    null.eq_reps = [_refit_path(r, base.mech, [e for e, _p in effects], u, base.q, base.Fs)
                    for r, u in zip(null.reps, null.rep_until, strict=True)]


def _refit_path(wd: WeakData, mech: Any, names: list[str], until: float, q: float,
                Fs: tuple[float, float]) -> Equations:
    eq = build_equations(wd, mech, [], select_until=until)
    for name in names:
        fit = fit_one(name, wd, eq, select_until=until, q=q, Fs=Fs)
        eq = build_equations(wd, mech, [*eq.accepted, fit], select_until=until, Fc=eq.ctx.Fc)
    return eq


# --- evidence ----------------------------------------------------------------------------

def residual_line(wd: WeakData, eq: Equations, *, f_lo: float = 0.2, f_hi: float = 8.0
                  ) -> dict[str, Any]:
    """The strongest line of the cart residual's periodogram over *time* (Lomb-Scargle on
    the non-overlapping clean-slide windows) and its false-alarm probability; significant
    when that is below :data:`LINE_FAP` and its amplitude reaches gate G1's force floor.

    A force periodic in time from outside the rig is not in the catalogue; this is how
    its location (its frequency) is given.
    """
    from scipy.signal import lombscargle

    stride = max(1, wd.width // max(1, int(wd.starts[1] - wd.starts[0])))
    rows = np.flatnonzero(eq.cart_rows)
    r = eq.residual("cart")
    keep = np.arange(0, rows.size, stride)
    if keep.size < 20:
        return {}
    t = wd.t[wd.starts[rows[keep]] + wd.width // 2]
    y = r[keep] - np.mean(r[keep])
    span = float(t[-1] - t[0])
    freqs = np.arange(max(f_lo, 2.0 / span), f_hi, 0.25 / span)
    p = lombscargle(t, y, 2 * np.pi * freqs, normalize=True)
    k = int(np.argmax(p))
    z = float(p[k]) * (y.size - 3) / 2.0  # normalised power -> exponential statistic
    n_ind = max(1.0, (f_hi - f_lo) * span)
    fap = float(1.0 - (1.0 - np.exp(-min(z, 700.0))) ** n_ind)
    # amplitude of the line as a force: a sinusoid fitted at the peak, over the weak
    # residual of a unit force (the integral of phi)
    w = 2 * np.pi * freqs[k]
    A = np.column_stack([np.sin(w * t), np.cos(w * t)])
    ab = lsq(A, y)
    amp = float(np.hypot(*ab) / max(float(np.sum(wd.phi)), 1e-300))
    return {"frequency_hz": round(float(freqs[k]), 4), "power": round(float(p[k]), 4),
            "false_alarm_p": fap, "amplitude_N": round(amp, 4),
            "significant": bool(fap < LINE_FAP and amp >= max(0.05, 0.05 * eq.ctx.Fc))}


def _coulomb_offset(base: _Baseline) -> dict[str, Any]:
    """The constant force the asymmetric baseline holds, ``(Fc- - Fc+) / 2`` [N, or N m on
    a joint; the keys keep the cart's names]: on a cart or an axis a rail tilt (or any
    constant force) and an asymmetric Coulomb level are the same; on a joint a constant
    torque (a load off the ``mgl sin x`` the rig states) is."""
    c, se = base.eq.base_coef("cart"), _weak_se(base.eq)
    off = 0.5 * float(c[1] - c[0])
    out: dict[str, Any] = {"force_N": round(off, 5),
                           "se_N": round(0.5 * float(np.hypot(se[0], se[1])), 5)}
    if base.rig.mechanics.kind == "rotary":  # no rail to tilt (base.mech: its axis view)
        return {**out, "note": "ambiguous on a joint: a constant torque (an unbalanced load "
                "or an angle zero off the hanging position, which mgl sin x does not hold) "
                "or direction-dependent Coulomb friction"}
    g = base.mech.g * (base.mech.M + base.mech.m)
    return {**out, "equivalent_tilt_deg": round(float(np.degrees(np.arcsin(
                np.clip(off / g, -1, 1)))), 4),
            "note": "ambiguous on cart data: a rail tilt or direction-dependent Coulomb "
                    "friction (re-level the rail, or a rail-referenced angle zero)"}


def _evidence(base: _Baseline, sel: _Selection, null: _Null) -> tuple[str, dict[str, Any]]:
    wd, eq = base.wd, sel.eq
    stride = max(1, wd.width // max(1, int(wd.starts[1] - wd.starts[0])))
    resid = eq.residual("cart")[::stride]
    lb_q, lb_p = ljung_box(resid, lags=10, model_df=eq.cart_X.shape[1])
    final_fit = _heldout_fit(wd, eq, base.Fs, base.t_sel, base.q)
    floor_ratio = final_fit.get("floor_ratio")
    interpolated = None
    if sel.current_sampling.get("checked") and floor_ratio is not None:
        # a log decimated from its loop (or of an unknown control period) does not say
        # what was applied between its samples: the sample held and the interpolation
        # between samples are both readings of it, and the model is at the floor if it is
        # with either. Measured: plant2's 200 Hz log of a 1 kHz loop, nothing missing,
        # 1.18-1.41x the floor held, 0.92-0.99x interpolated; logs of every command sit
        # closer held (heavy 500 Hz: 0.98 held, 2.1 interpolated)
        interpolated = _heldout_fit(wd, eq, base.Fs, base.t_sel, base.q,
                                    interpolate=True).get("floor_ratio")
        if interpolated is not None:
            floor_ratio = min(floor_ratio, interpolated)
    at_floor = floor_ratio is not None and floor_ratio <= FLOOR_RATIO_OK
    q_limit = None
    rep_q: list[float] = []
    if null.kind == "replicates":
        # quantisation and chatter colour the weak residual even on a perfect model, so
        # the whiteness test is judged against the replicates' own statistics: below
        # their largest Q or their mean + 3 SD (the largest of B alone calls 1 in B + 1
        # white records coloured)
        rep_q = [ljung_box(e.residual("cart")[::stride], lags=10,
                           model_df=e.cart_X.shape[1])[0] for e in sel.null_eqs]
        if len(rep_q) >= 2:
            q_limit = max(max(rep_q), float(np.mean(rep_q) + 3.0 * np.std(rep_q, ddof=1)))
    if q_limit is not None:
        white, how = bool(lb_q <= q_limit), "against the replicates' Ljung-Box Q"
    else:
        # the block bootstrap keeps the residual's colour by design, and no faithful
        # replicate tells how coloured a perfect model's residual is (quantisation colours
        # it): the textbook test is reported, the verdict rests on the gates, the floor,
        # the sanity checks and the residual's line spectrum
        white, how = bool(lb_p >= WHITE_P), (f"textbook Ljung-Box p {lb_p:.3g} (reported, "
                                             "not decisive under the block bootstrap)")
    line = residual_line(wd, eq)
    sanity = _sanity_under_sampling(base.sanity, sel.current_sampling, units(base.rig))
    sanity_ok = sanity["ok"]
    # findings that leave the held-out prediction far above the floor, or a line in time,
    # have not explained the record: an outside force the controller counters is in the
    # current, so a force-constant error absorbs part of it (scale 0.53 on a 1.5 N, 1.7 Hz
    # push, k-step error 11x the floor); such a record is unexplained, findings kept
    short = bool(sel.findings) and ((floor_ratio is not None
                                     and floor_ratio > EXPLAINED_FLOOR_RATIO)
                                    or line.get("significant", False))
    if short:
        # the line is told from the baseline's residual, before a term absorbed part of it;
        # of two significant lines the stronger: a term that absorbs part of an outside
        # push can leave a weaker line of its own (a load-dependent friction on plant2's
        # 1.7 Hz push left one at 1.02 Hz, 0.65-0.81 N, beside the baseline's 1.25 N)
        base_line = residual_line(wd, base.eq)
        if base_line.get("significant", False) and (
                not line.get("significant", False)
                or base_line.get("amplitude_N", 0.0) > line.get("amplitude_N", 0.0)):
            line = base_line
    if sel.findings and not short:
        verdict = "explained"
    elif (at_floor and (white or q_limit is None) and sanity_ok
          and not line.get("significant", False)):
        verdict = "nothing_missing"
    else:
        verdict = "unexplained"
    rejected = [f for f in (sel.last if sel.findings else sel.first).values() if f.physical]
    top = max(rejected, key=lambda f: f.gain) if rejected else None
    evidence: dict[str, Any] = {
        "null": {"kind": null.kind, "reason": null.reason, "resemblance": null.resemblance},
        "floor_ratio": floor_ratio, "floor_ratio_ok": FLOOR_RATIO_OK,
        "floor_ratio_held": final_fit.get("floor_ratio"),
        "floor_ratio_interpolated": interpolated,
        "ljung_box_q": round(lb_q, 2), "ljung_box_p": round(lb_p, 4),
        "ljung_box_q_null_max": round(max(rep_q), 2) if rep_q else None,
        "ljung_box_q_limit": None if q_limit is None else round(q_limit, 2), "white": white,
        "whiteness_test": how, "at_floor": at_floor,
        "n_boot": len(sel.null_eqs) if null.kind == "replicates" and sel.null_eqs
        else null.n_boot,
        "bootstrap_null_max": [None if v is None else round(v, 4) for v in sel.null_history],
        "bootstrap_null_note": "" if None not in sel.null_history else (
            "null: no candidate passed gates G1-G3 and G6 at that step, so its null was not "
            "run (G4 could not change the outcome)"),
        "sanity": sanity, "residual_line": line,
        "current_sampling": sel.current_sampling,
        "coulomb_offset": _coulomb_offset(base),
        "strongest_rejected": None if top is None else {
            "effect": top.effect, "cv_gain": round(top.gain, 4), "gates": top.gates()},
        "selection_until_s": round(base.t_sel, 3), "heldout_from_s": round(base.t_sel, 3),
        "final_fit": final_fit,
    }
    if verdict == "unexplained":
        full = np.zeros(wd.starts.size)
        full[eq.cart_rows] = eq.residual("cart")
        reasons = []
        if short:
            reasons.append("the findings (" + ", ".join(f.effect for f in sel.findings)
                           + ") do not explain the record: the held-out k-step error stays "
                           f"at {floor_ratio}x the measurement floor")
        if not at_floor and not short:
            reasons.append("the k-step prediction error stays above the measurement floor "
                           "on held-out sliding segments")
        if not white and q_limit is not None:
            reasons.append("structure is left in the weak-form residual (" + how + ")")
        if not sanity_ok:
            reasons.append("the baseline itself is implausible: "
                           + "; ".join(sanity["flags"]))
        if line.get("significant"):
            reasons.append(f"the residual holds a line at {line['frequency_hz']:.3g} Hz in "
                           "time (a force periodic in time, from outside the rig?)")
        tail = ("the findings do not account for it" if sel.findings
                else "no catalogue effect passes the gates")
        where = {**_locate(full, eq.cart_rows, wd, "cart"),
                 "note": "; ".join(reasons) + f"; {tail}; the bands hold 80 % of the "
                 "squared weak-form residual"}
        if line.get("significant"):
            where["periodic_in_time"] = line
        evidence["unexplained_where"] = where
    return verdict, evidence


# --- assembly ----------------------------------------------------------------------------

def _sampling_notes(minimum: dict[str, dict[str, Any]], sampling: dict[str, Any]
                    ) -> dict[str, dict[str, Any]]:
    """`minimum` with a note beside each effect gate G6's sampling check refuses at any
    size: the limit judges G1-G3 (on BAM and DFKI 10 of 20 payloads and force-constant
    errors planted at 2x-4x their limit were refused by the untouched record's own check).
    The bracket's refusals (``not_identified_bracket``) are named as such; a payload is
    judged again with its own force in the model (:func:`_sampling_refusals`), so its
    refusal on the untouched record does not hold at every size."""
    out = dict(minimum)
    bracket = set(sampling.get("not_identified_bracket", ()))
    longer = ", unless read on the longer windows" if sampling.get("long_windows_fit") else ""
    for name in sampling.get("not_identified", []):
        if name in out:
            m = out[name]
            if name in bracket:
                why = ("G6: not identified from this record: read with the current as the "
                       "regressor its gain shrinks by the share of the current the baseline "
                       "explains (evidence.current_sampling.bracket_note)")
            else:
                why = "G6: not identified from this log's sampling (evidence.current_sampling)"
            why += longer or (": named only where the gain reads one constant with the "
                              "payload's own force in the model"
                              if name in FORCE_GAIN_EFFECTS and name not in bracket
                              else ": not named at any size")
            out[name] = {**m, "note": why + (f"; {m['note']}" if m.get("note") else "")}
    return out


def _assemble(base: _Baseline, sel: _Selection, null: _Null, verdict: str,
              evidence: dict[str, Any]) -> DiagnosisResult:
    candidates = {n: {"cv_gain": round(f.gain, 4), "folds_won": f.folds_won,
                      "dbic": round(f.dbic, 1), "parameters": f.params,
                      "effect_size": f.size, "floor": f.floor, "gates": f.gates()}
                  for n, f in sel.first.items()}
    c0 = base.eq.base_coef("cart")
    baseline: dict[str, Any] = {
        "model": base.model.to_dict(), "fit": base.fit, "rig_kind": base.rig.kind,
        "units": units(base.rig),
        "weak_form": {"Fc_pos": float(c0[0]), "Fc_neg": float(c0[1]),
                      "Fv_pos": float(c0[2]), "Fv_neg": float(c0[3])}}
    if len(base.records) > 1:
        baseline["records"] = [
            {**info, "duration_s": round(r.duration, 3)}
            for r, info in zip(base.records, base.record_info, strict=True)]
    h0 = sel.null_history[0] if sel.null_history else None
    threshold = max(MIN_CV_GAIN, MIN_CV_GAIN if h0 is None else h0)
    maps = {"wd": base.wd, "eq_before": base.eq, "eq_after": sel.eq, "Fs": base.Fs,
            "t_sel": base.t_sel, "q": base.q, "detect_threshold": threshold}
    shoot = _Shooting(eq_first=base.eq, select_until=base.t_sel, q=base.q, Fs=base.Fs,
                      segment_bound=null.kind == "block_bootstrap")
    maps["shooting"] = shoot
    minimum = _sampling_notes(_min_detectable(base.wd, sel.eq, threshold, shoot),
                              sel.current_sampling)
    if is_plant(base.rig):
        candidates, minimum, evidence = without_rod(
            candidates, minimum, evidence, sel.last if sel.findings else sel.first)
    minimum = in_rig_units(minimum, baseline["units"])
    return DiagnosisResult(source=base.source, verdict=verdict, baseline=baseline,
                           findings=tuple(sel.findings), minimum_detectable=minimum,
                           evidence=evidence, candidates=candidates, maps=maps,
                           sensor_chain={**base.chain.to_dict(),
                                         "command_delay_s": base.rig.sensors.command_delay})


def diagnose(rec: Recording | Sequence[Recording], rig: Rig | Sequence[Rig], *,
             model: FrictionParams | None = None,
             n_boot: int = 19, seed: int = 0, closed_loop: bool = True,
             progress: Callable[[float], None] | None = None,
             given: Collection[str] | None = None, null: str = "auto") -> DiagnosisResult:
    """Find what the friction model leaves out of a closed-loop recording.

    Parameters
    ----------
    rec : Recording or sequence of Recording
        A balancing (closed-loop) log with rod angle; or, for a plain axis or a rotary
        joint (:mod:`fricq.diagnose.rigs`), a log of position and command (and ``x_ref``
        under ``pid``). Several logs of the one rig are diagnosed together
        (:func:`pool_records`): each keeps its own windows and shooting segments, the
        selection sees the first three quarters of every log and the held-out check the
        last quarter; the baseline regression is the median of the logs' own; the null
        is the block bootstrap; the closed loop re-creates each log.
    rig : Rig or sequence of Rig
        Mechanics, sensors and controller of the rig that wrote it (a kind in
        :data:`fricq.diagnose.rigs.DIAGNOSABLE_KINDS`); or one per log of `rec` when the
        logs ran under different controller settings (a servo at several gains): the
        rigs must agree on mechanics, actuator and sensors.
    model : FrictionParams, optional
        The baseline model (default: identified from `rec`).
    n_boot : int
        Null replicates of gate G4 (19: family-wise level 5 %; 0 disables the gate).
    seed : int
        Seed of the replicates.
    closed_loop : bool
        Re-simulate the closed loop before and after each finding (limit-cycle amplitude,
        period, stick fraction).
    progress : callable, optional
        Called with the completed fraction in [0, 1].
    given : collection of str, optional
        The ``"table.key"`` values the rig file states (the rest were defaults and are
        inferred from the log, see :func:`fricq.diagnose.calibrate.infer_sensor_chain`);
        None: every rig value counts as stated.
    null : {"auto", "replicates", "block_bootstrap"}
        Where gate G4's null comes from: ``auto`` uses parametric replicates only when the
        replicate plant can hold the log's sensor chain and they resemble the recording.

    Returns
    -------
    DiagnosisResult

    Raises
    ------
    InputError
        If the log is unusable (no rod, too short, the axis hardly slides) or an option
        is out of range.
    RigError
        For a rig kind the diagnosis does not handle, or per-log rigs that differ in more
        than their controller.
    UsageError
        For ``null="replicates"`` on a plain axis or rotary joint.
    MethodError
        If no baseline model can be identified.
    """
    recs = (rec,) if isinstance(rec, Recording) else tuple(rec)
    if not recs:
        msg = "diagnose needs at least one recording"
        raise InputError(msg)
    for r in recs:
        check_recording(r, min_samples=50)
        # its weak forms and shooting apply the drive to every sample
        check_driven(r, "diagnose models a driven record")
    if n_boot < 0:
        msg = f"n_boot must be >= 0, got {n_boot}"
        raise InputError(msg, source=recs[0].source)
    if null not in NULL_KINDS:
        msg = f"null must be one of {', '.join(NULL_KINDS)}, got {null!r}"
        raise InputError(msg, source=recs[0].source)
    rigs = _record_rigs(recs, rig)
    report = progress or (lambda _f: None)
    base = (_baseline(recs[0], rigs[0], model, given) if len(recs) == 1
            else _pooled(recs, rigs, model, given))
    report(0.1)
    nul = _make_null(base, recs[0], n_boot, seed, null)
    report(0.3)
    sel = _select(base, nul, recs[0], closed_loop=closed_loop, seed=seed, report=report)
    verdict, evidence = _evidence(base, sel, nul)
    report(1.0)
    return _assemble(base, sel, nul, verdict, evidence)
