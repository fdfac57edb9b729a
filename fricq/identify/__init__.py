"""Friction identification methods and the ``identify`` pipeline.

Each method is a small frozen options object with ``identify(recording, rig) ->
IdentificationResult``; :data:`METHODS` is the registry. :func:`identify` runs the chosen
methods on one recording and assembles the friction model a rig file can use.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from fricq.choices import DEFAULT_METHODS
from fricq.errors import InputError, MethodError, check_choice
from fricq.identify.base import IdentificationResult, Prepared, prepare
from fricq.identify.breakaway import BreakawayMethod
from fricq.identify.ellipse import EllipseMethod, corrected
from fricq.identify.fs_search import search_static_friction
from fricq.identify.karnopp_ls import KarnoppLS, poorly_identified
from fricq.identify.model import Check, FrictionModel, Parameter, assemble_model
from fricq.identify.ramp import RampMethod, pool_ramp_results
from fricq.identify.refine import REFINE_MODES, Refinement, check_refine, refine_kstep
from fricq.io.recording import Recording
from fricq.parallel import map_jobs
from fricq.physics.plant import force_view
from fricq.rig import FrictionParams, Rig
from fricq.units import LINEAR, AxisUnits, axis_units

__all__ = [
    "METHODS",
    "BreakawayMethod",
    "Check",
    "EllipseMethod",
    "FrictionModel",
    "IdentificationResult",
    "IdentifyReport",
    "KarnoppLS",
    "ManyReport",
    "Parameter",
    "Prepared",
    "REFINE_MODES",
    "Refinement",
    "identify",
    "identify_many",
    "prepare",
    "refine_kstep",
]

#: Registered methods: name -> options class.
METHODS: dict[str, Callable[..., Any]] = {
    "ellipse": EllipseMethod,
    "karnopp_ls": KarnoppLS,
    "breakaway": BreakawayMethod,
    "ramp": RampMethod,
}

#: Units of the per-method diagnostics the JSON reports (beside the old keys), on a
#: linear axis; :func:`diagnostic_units` for a rig's kind.
DIAGNOSTIC_UNITS = {"regularity": "1 (> 1: a regular oscillation; <= 1: inconclusive)",
                    "period_s": "s", "expansion": "%", "speed_centre": "m/s",
                    "segment_s": "s", "threshold_pos": "m/s", "threshold_neg": "m/s",
                    "plateau_start": "m/s", "rate_hz": "Hz", "fs_hz": "Hz", "count_m": "m",
                    "command_delay_s": "s"}


def diagnostic_units(units: AxisUnits = LINEAR) -> dict[str, str]:
    """:data:`DIAGNOSTIC_UNITS` in `units` (a rotary joint's speeds are rad/s)."""
    swap = {"m/s": units.speed, "m": units.position}
    return {k: swap.get(u, u) for k, u in DIAGNOSTIC_UNITS.items()}


@dataclass(frozen=True, slots=True)
class IdentifyReport:
    """Every method's result on one log and the friction model assembled from them.

    Attributes
    ----------
    source : str
        The log.
    rig : str
        The rig file used, or ``"seed default"``.
    methods : dict of str to IdentificationResult
        Per method, in the order run (``ellipse_corrected`` after ``karnopp_ls``).
    answer : FrictionModel
        The answer: every parameter with unit, interval and source, and the checks
        (:func:`fricq.identify.model.assemble_model`); the JSON's ``model``.
    model : FrictionParams or None
        A Karnopp model to *simulate* with (``fricq diagnose``'s baseline, a compensator):
        the answer's values where determined; an undetermined ``Fs`` is stood in for by
        the best static value available (velocity-error search, the ellipse, ``1.2 Fc``),
        as ``model_notes`` says. Not the answer: report ``answer``. None without a
        regression.
    model_notes : tuple of str
        Where each part of `model` came from.
    fits : dict
        Per method, the fit object behind the result (points, ellipses, sweep) for the
        figures; not part of the JSON.
    units : AxisUnits
        The units the values are stated in (a rotary joint's: N m, rad/s, ...); every
        number is SI either way.
    """

    source: str
    methods: dict[str, IdentificationResult]
    answer: FrictionModel
    model: FrictionParams | None = None
    model_notes: tuple[str, ...] = ()
    rig: str = "seed default"
    fits: dict[str, Any] = field(default_factory=dict, compare=False)
    units: AxisUnits = LINEAR

    def require_identified(self) -> IdentifyReport:
        """Return the report if at least one method succeeded; else raise.

        Raises
        ------
        MethodError
            When every method failed or was inconclusive (a log without motion or
            without a limit cycle), naming each method's reason in one line.
        """
        if not any(r.status == "ok" for r in self.methods.values()):
            reasons = "; ".join(f"{k}: {r.reason}" for k, r in self.methods.items())
            msg = f"no method identified friction in this log ({reasons})"
            raise MethodError(msg, source=self.source)
        return self

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of ``fricq identify``: the model and its checks first; every
        method's ``units`` names the unit of each of its numbers."""
        methods = {}
        known = diagnostic_units(self.units)
        for k, r in self.methods.items():
            d = r.to_dict()
            units = {key: self.units.of(key) for key in r.params if self.units.of(key)}
            units.update({key: u for key, u in known.items() if key in d})
            if units:
                d["units"] = units
            methods[k] = d
        return {"source": self.source, "rig": self.rig, "model": self.answer.to_dict(),
                "checks": [c.to_dict() for c in self.answer.checks], "methods": methods}


#: ``Fs = ALPHA_FS Fc`` in the simulatable stand-in when nothing measured static friction
#: (seed alternative b); never in the answer.
ALPHA_FS = 1.2


def _simulatable(results: dict[str, IdentificationResult], answer: FrictionModel
                 ) -> tuple[FrictionParams | None, tuple[str, ...]]:
    """:attr:`IdentifyReport.model`: the answer, with stand-ins for an undetermined Fs."""
    ls = results.get("karnopp_ls")
    if ls is None or ls.status != "ok":
        return None, ()
    notes = (["Fc, Fv from karnopp_ls refined by the k-step prediction error, DV from "
              "karnopp_ls"] if "refine" in ls.diagnostics else ["Fc, Fv, DV from karnopp_ls"])
    search = ls.diagnostics.get("Fs_search")
    el = results.get("ellipse")
    fs: dict[str, float] = {}
    for side in ("pos", "neg"):
        fc = max(ls.params[f"Fc_{side}"], 0.0)
        par = answer.parameters[f"Fs_{side}"]
        if par.value is not None and par.value >= fc:
            fs[side] = par.value
            notes.append(f"Fs_{side} from {par.source}")
        elif search is not None and not search.get(f"Fs_{side}_supported", True):
            # the search's optimum is not told apart from Fs = Fc by the record's few
            # break-aways: a static excess it does not show would only add stick
            lo, hi = search[f"Fs_{side}_interval"]
            fs[side] = fc
            notes.append(f"Fs_{side} stand-in: Fc_{side} (the velocity-error search's 95 % "
                         f"interval {lo:.4g} .. {hi:.4g} includes Fs = Fc)")
        elif search is not None:
            fs[side] = max(search[f"Fs_{side}"], fc)
            notes.append(f"Fs_{side} stand-in: the velocity-error search (undetermined)")
        elif el is not None and el.status == "ok" and el.params[f"Fs_{side}"] >= fc:
            fs[side] = el.params[f"Fs_{side}"]
            notes.append(f"Fs_{side} stand-in: the seed's ellipse (undetermined)")
        else:
            fs[side] = ALPHA_FS * fc
            notes.append(f"Fs_{side} stand-in: {ALPHA_FS} Fc_{side} (undetermined)")
    p = ls.params
    if ls.diagnostics.get("refine", {}).get("model") == "stribeck":
        # the refinement's Stribeck curve predicted the log better than Coulomb + viscous
        # (its Fs - Fc interval excludes 0): its friction at rest replaces every stand-in
        notes = [notes[0], "Fs_pos, Fs_neg, vs: the Stribeck curve of the k-step refinement "
                 "(friction at rest; not a break-away measurement)"]
        model = FrictionParams(
            model="stribeck", Fs_pos=p["Fs_pos"], Fs_neg=p["Fs_neg"], vs=p["vs"],
            Fc_pos=max(p["Fc_pos"], 0.0), Fc_neg=max(p["Fc_neg"], 0.0),
            Fv_pos=max(p["Fv_pos"], 0.0), Fv_neg=max(p["Fv_neg"], 0.0), DV=p["DV"])
        return model, tuple(notes)
    model = FrictionParams(
        model="karnopp", Fs_pos=fs["pos"], Fs_neg=fs["neg"],
        Fc_pos=max(p["Fc_pos"], 0.0), Fc_neg=max(p["Fc_neg"], 0.0),
        Fv_pos=max(p["Fv_pos"], 0.0), Fv_neg=max(p["Fv_neg"], 0.0), DV=p["DV"])
    return model, tuple(notes)


def _run(method: Any, rec: Recording, rig: Rig) -> tuple[IdentificationResult, Any]:
    try:
        if hasattr(method, "fit"):
            fit = method.fit(rec, rig)
            return fit.result, fit
        return method.identify(rec, rig), None
    except MethodError as err:
        name = method.name if getattr(method, "viscous", None) is None else "ellipse_corrected"
        failed = IdentificationResult(method=name, status="failed", reason=err.message)
        return failed, None
    except InputError as err:  # raised below the recording (filters, resampler): name the log
        if err.source is None:
            raise InputError(err.message, source=rec.source) from err
        raise


def identify(
    rec: Recording,
    rig: Rig,
    *,
    methods: Sequence[str] = DEFAULT_METHODS,
    options: dict[str, dict[str, Any]] | None = None,
    fs_search: bool = True,
    rig_source: str = "seed default",
    refine: str = "none",
    refine_horizon_s: float = 0.05,
) -> IdentifyReport:
    """Run `methods` on `rec` and assemble the friction model.

    Parameters
    ----------
    rec : Recording
        Canonical recording (any format, see :func:`fricq.io.read_log`).
    rig : Rig
        Mechanics and ``beta`` of the rig that wrote the log.
    methods : sequence of str
        Names in :data:`METHODS`.
    options : dict, optional
        Per-method keyword options, e.g. ``{"karnopp_ls": {"estimate_mass": True}}``;
        ``ellipse`` options apply to ``ellipse_corrected`` too.
    fs_search : bool
        After a successful regression, search ``Fs±`` by simulation (seed eq. 3.11,
        :func:`fricq.identify.fs_search.search_static_friction`); reported under
        ``karnopp_ls.Fs_search`` (not used by the model: it cannot tell "no static
        excess" from "not observable").
    rig_source : str
        Where `rig` came from (its file, or ``"seed default"``), echoed in the report.
    refine : {"none", "kstep", "kstep_coulomb"}
        ``"kstep"``: after the regression, refine its ``Fc±, Fv±`` (and ``M``, ``mgl`` when
        estimated) by the error of `refine_horizon_s`-ahead position predictions on `rec`
        (:func:`fricq.identify.refine.refine_kstep`), with a Stribeck curve (``Fs±``,
        ``vs``) where the log supports one; the refined values and their intervals
        replace the regression's in ``karnopp_ls``, the regression's are kept under
        ``karnopp_ls.refine.regression``. ``"kstep_coulomb"``: the same without the
        Stribeck curve. Plain axes and rotary joints only.
    refine_horizon_s : float
        Prediction horizon of the refinement [s], finite and > 0.

    Returns
    -------
    IdentifyReport
        A method that cannot work on this log reports ``failed`` or ``inconclusive`` with
        its reason instead of raising. When both ``ellipse`` and ``karnopp_ls`` ran and the
        regression succeeded, ``ellipse_corrected`` (the ellipse on the push minus the
        regression's viscous term) is added beside the seed's form.

    Raises
    ------
    UsageError
        On a method name not in :data:`METHODS`, an unknown `refine` or a horizon that
        is not a finite positive number.
    """
    options = options or {}
    units = axis_units(rig.mechanics.kind)
    check_refine(refine, refine_horizon_s)
    logged, logged_rig = rec, rig
    # a voltage drive or a rotary joint: the methods see the applied force on an axis
    rec, rig = force_view(rec, rig)
    for m in methods:
        check_choice("method", m, METHODS)
    results, fits = {}, {}
    for name in methods:
        results[name], fit = _run(METHODS[name](**options.get(name, {})), rec, rig)
        if fit is not None:
            fits[name] = fit
    ls = results.get("karnopp_ls")
    if ls is not None and ls.status == "ok" and refine != "none":
        ls = results["karnopp_ls"] = _refined(ls, logged, logged_rig, refine_horizon_s,
                                              stribeck=refine == "kstep")
    if ls is not None and ls.status == "ok":
        if fs_search and "karnopp_ls" in fits:
            found = search_static_friction(fits["karnopp_ls"].prepared, rig.mechanics,
                                           ls.params)
            results["karnopp_ls"] = replace(ls, diagnostics={**ls.diagnostics,
                                                             "Fs_search": found})
        if "ellipse" in results:
            method = corrected(EllipseMethod(**options.get("ellipse", {})),
                               (ls.params["Fv_pos"], ls.params["Fv_neg"]))
            res, fit = _run(method, rec, rig)
            results["ellipse_corrected"] = res
            if fit is not None:
                fits["ellipse_corrected"] = fit
    if logged_rig.mechanics.kind == "rotary" and "karnopp_ls" in results:
        results["karnopp_ls"] = _whole_gravity(results["karnopp_ls"], logged_rig.mechanics.mgl)
    answer = assemble_model(results, units=units)
    model, notes = _simulatable(results, answer)
    return IdentifyReport(source=rec.source, methods=results, answer=answer, model=model,
                          model_notes=notes, rig=rig_source, fits=fits, units=units)


def _whole_gravity(ls: IdentificationResult, known: float) -> IdentificationResult:
    """`ls` with its ``mgl`` [N m] the joint's whole gravity load: the methods (and the
    refinement) saw the rig file's `known` load removed (:func:`force_view`) and estimate
    what it lacks, which reads as a negative load where the file overstates it."""
    if "mgl" not in ls.params or known == 0.0:
        return ls
    params = {**ls.params, "mgl": ls.params["mgl"] + known}
    intervals = dict(ls.intervals)
    warnings = ls.warnings
    if "mgl" in intervals:
        lo, hi = intervals["mgl"]
        intervals["mgl"] = (lo + known, hi + known)
        # the method judged (and quoted) the interval of the missing part; say it of the
        # load reported (a BAM log's warning gave -0.244 .. 0.121 beside 0.382 [0.237, 0.601])
        before = poorly_identified("mgl", ls.params["mgl"], (lo, hi))
        after = poorly_identified("mgl", params["mgl"], intervals["mgl"])
        warnings = tuple(after if w == before else w for w in warnings
                         if w != before or after)
        if after and before not in ls.warnings:
            warnings += (after,)
    diagnostics = {**ls.diagnostics, "mgl_rig_file": known}
    return replace(ls, params=params, intervals=intervals, diagnostics=diagnostics,
                   warnings=warnings)


def _refined(ls: IdentificationResult, rec: Recording, rig: Rig, horizon_s: float, *,
             stribeck: bool) -> IdentificationResult:
    """`ls` with its parameters refined by the k-step prediction error (or, when the
    refinement cannot run, unchanged with a warning saying why)."""
    try:
        ref = refine_kstep(rec, rig, ls.params, horizon_s=horizon_s, stribeck=stribeck)
    except MethodError as err:
        return replace(ls, warnings=(*ls.warnings, f"not refined: {err.message}"))
    diag = {**ref.to_dict(),
            "regression": {n: ls.params[n] for n in ref.free if n in ls.params},
            "position_unit": axis_units(rig.mechanics.kind).position}
    warnings = list(ls.warnings)
    if not ref.converged:
        warnings.append(f"the k-step refinement stopped after {ref.n_evaluations} "
                        "simulations without converging")
    for n, (lo, hi) in ref.intervals.items():
        if ref.params[n] != 0 and hi - lo > abs(ref.params[n]):
            warnings.append(f"{n} is poorly identified by the k-step refinement (95 % "
                            f"interval {lo:.4g} .. {hi:.4g})")
    return replace(ls, params={**ls.params, **ref.params},
                   intervals={**ls.intervals, **ref.intervals},
                   std_errors={**ls.std_errors, **ref.std_errors},
                   diagnostics={**ls.diagnostics, "refine": diag}, warnings=tuple(warnings))


@dataclass(frozen=True, slots=True)
class ManyReport:
    """:func:`identify` over several logs, with the ramp tests pooled.

    Attributes
    ----------
    reports : tuple of IdentifyReport
        One per log, in the order given.
    pooled : IdentificationResult or None
        Every ramp test of every log (seed Table 3.2); None unless two or more logs ran
        ``ramp``.
    """

    reports: tuple[IdentifyReport, ...]
    pooled: IdentificationResult | None = None

    def require_identified(self) -> ManyReport:
        """Return the reports if each log, or the pooled ramp tests, identified friction;
        else raise (:meth:`IdentifyReport.require_identified`): logs that each ramp one
        way only are identified together.

        Raises
        ------
        MethodError
            Naming the first log no method identified, with every method's reason.
        """
        if self.pooled is None or self.pooled.status != "ok":
            for report in self.reports:
                report.require_identified()
        return self

    def to_dict(self) -> dict[str, Any]:
        """One log: its report. Several: ``{"logs": [...], "pooled": {...}}``."""
        out: dict[str, Any] = (self.reports[0].to_dict() if len(self.reports) == 1
                               else {"logs": [r.to_dict() for r in self.reports]})
        if self.pooled is not None:
            out["pooled"] = {"methods": {"ramp": self.pooled.to_dict()}}
        return out


def _one(args: tuple[Path | str, Path | str | None, Rig, dict[str, Any]]) -> IdentifyReport:
    from fricq.io import read_log

    path, map_path, rig, kwargs = args
    return identify(read_log(path, map_path), rig, **kwargs)


def identify_many(
    logs: Sequence[Path | str],
    rig: Rig,
    *,
    map_path: Path | str | None = None,
    methods: Sequence[str] = DEFAULT_METHODS,
    options: dict[str, dict[str, Any]] | None = None,
    rig_source: str = "seed default",
    jobs: int = 1,
    refine: str = "none",
    refine_horizon_s: float = 0.05,
) -> ManyReport:
    """Read and identify every log, pooling their ramp tests.

    Parameters
    ----------
    logs : sequence of path
        Log files (any format :func:`fricq.io.read_log` reads).
    rig : Rig
        The rig that wrote them.
    map_path : path, optional
        Mapping TOML for the logs' columns and units.
    methods, options, rig_source, refine, refine_horizon_s
        As for :func:`identify`.
    jobs : int
        Logs identified at once, each in its own process (1: in this process).

    Raises
    ------
    InputError, RigError
        On a log that cannot be read (the first in the given order).
    UsageError
        On an unknown method or refinement, or a bad horizon, before any log is read.
    """
    for m in methods:
        check_choice("method", m, METHODS)
    check_refine(refine, refine_horizon_s)
    kwargs = {"methods": tuple(methods), "options": options, "rig_source": rig_source,
              "refine": refine, "refine_horizon_s": refine_horizon_s}
    args = [(p, map_path, rig, kwargs) for p in logs]
    reports = tuple(map_jobs(_one, args, jobs=max(1, min(jobs, len(args)))))
    ramps = [r.methods["ramp"] for r in reports if "ramp" in r.methods]
    pooled = pool_ramp_results(ramps) if len(ramps) > 1 else None
    return ManyReport(reports=reports, pooled=pooled)
