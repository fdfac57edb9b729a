"""Friction identification methods and the ``identify`` pipeline.

Each method is a small frozen options object with ``identify(recording, rig) ->
IdentificationResult``; :data:`METHODS` is the registry. :func:`identify` runs the chosen
methods on one recording and assembles the friction model a rig file can use.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from fricq.errors import FricqError, MethodError
from fricq.identify.base import IdentificationResult, Prepared, prepare
from fricq.identify.breakaway import BreakawayMethod
from fricq.identify.ellipse import EllipseMethod
from fricq.identify.fs_search import search_static_friction
from fricq.identify.karnopp_ls import KarnoppLS
from fricq.identify.ramp import RampMethod
from fricq.io.recording import Recording
from fricq.physics.plant import force_view
from fricq.rig import FrictionParams, Rig

__all__ = [
    "METHODS",
    "BreakawayMethod",
    "EllipseMethod",
    "IdentificationResult",
    "IdentifyReport",
    "KarnoppLS",
    "Prepared",
    "identify",
    "prepare",
]

#: Registered methods: name -> options class.
METHODS: dict[str, Callable[..., Any]] = {
    "ellipse": EllipseMethod,
    "karnopp_ls": KarnoppLS,
    "breakaway": BreakawayMethod,
    "ramp": RampMethod,
}

#: Methods run when none are named.
DEFAULT_METHODS = ("ellipse", "karnopp_ls", "breakaway")

#: ``Fs = ALPHA_FS Fc`` when no method measured static friction (seed alternative b).
ALPHA_FS = 1.2


@dataclass(frozen=True, slots=True)
class IdentifyReport:
    """Every method's result on one log, and the assembled Karnopp model.

    Attributes
    ----------
    source : str
        The log.
    methods : dict of str to IdentificationResult
        Per method, in the order run.
    model : FrictionParams or None
        Karnopp model: ``Fc, Fv, DV`` from the regression, ``Fs`` from the best available
        static estimate (see ``model_notes``); None when the regression failed.
    model_notes : tuple of str
        Where each part of the model came from.
    fits : dict
        Per method, the fit object behind the result (points, ellipses, sweep) for the
        figures; not part of the JSON.
    """

    source: str
    methods: dict[str, IdentificationResult]
    model: FrictionParams | None
    model_notes: tuple[str, ...] = field(default=())
    fits: dict[str, Any] = field(default_factory=dict, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of ``fricq identify``."""
        out: dict[str, Any] = {"source": self.source,
                               "methods": {k: r.to_dict() for k, r in self.methods.items()}}
        if self.model is not None:
            m = self.model
            out["model"] = {"model": "karnopp", "Fs_pos": m.Fs_pos, "Fs_neg": m.Fs_neg,
                            "Fc_pos": m.Fc_pos, "Fc_neg": m.Fc_neg, "Fv_pos": m.Fv_pos,
                            "Fv_neg": m.Fv_neg, "DV": m.DV}
            out["model_notes"] = list(self.model_notes)
        return out


def _run(method: Any, rec: Recording, rig: Rig) -> tuple[IdentificationResult, Any]:
    try:
        if hasattr(method, "fit"):
            fit = method.fit(rec, rig)
            return fit.result, fit
        return method.identify(rec, rig), None
    except MethodError as err:
        failed = IdentificationResult(method=method.name, status="failed", reason=err.message)
        return failed, None


def _model(results: dict[str, IdentificationResult]) -> tuple[FrictionParams | None,
                                                              tuple[str, ...]]:
    ls = results.get("karnopp_ls")
    if ls is None or ls.status != "ok":
        return None, ()
    p = ls.params
    notes = ["Fc, Fv, DV from karnopp_ls"]
    fs = {}
    el = results.get("ellipse")
    br = results.get("breakaway")
    search = ls.diagnostics.get("Fs_search")
    for side in ("pos", "neg"):
        fc = max(p[f"Fc_{side}"], 0.0)
        if br is not None and br.status == "ok" and br.params[f"Fs_{side}"] >= fc:
            fs[side] = br.params[f"Fs_{side}"]
            notes.append(f"Fs_{side} from the break-aways")
        elif search is not None:
            fs[side] = max(search[f"Fs_{side}"], fc)
            notes.append(f"Fs_{side} from the Karnopp velocity-error search (seed eq. 3.11)")
        elif el is not None and el.status == "ok" and el.params[f"Fs_{side}"] >= fc:
            fs[side] = el.params[f"Fs_{side}"]
            notes.append(f"Fs_{side} from the ellipse expansion")
        else:
            fs[side] = ALPHA_FS * fc
            notes.append(f"Fs_{side} = {ALPHA_FS} Fc_{side} (no static estimate available)")
    model = FrictionParams(
        model="karnopp", Fs_pos=fs["pos"], Fs_neg=fs["neg"],
        Fc_pos=max(p["Fc_pos"], 0.0), Fc_neg=max(p["Fc_neg"], 0.0),
        Fv_pos=max(p["Fv_pos"], 0.0), Fv_neg=max(p["Fv_neg"], 0.0), DV=p["DV"])
    return model, tuple(notes)


def identify(
    rec: Recording,
    rig: Rig,
    *,
    methods: Sequence[str] = DEFAULT_METHODS,
    options: dict[str, dict[str, Any]] | None = None,
    fs_search: bool = True,
) -> IdentifyReport:
    """Run `methods` on `rec` and assemble the Karnopp model.

    Parameters
    ----------
    rec : Recording
        Canonical recording (any format, see :func:`fricq.io.read_log`).
    rig : Rig
        Mechanics and ``beta`` of the rig that wrote the log.
    methods : sequence of str
        Names in :data:`METHODS`.
    options : dict, optional
        Per-method keyword options, e.g. ``{"karnopp_ls": {"estimate_mass": True}}``.
    fs_search : bool
        After a successful regression, search ``Fs±`` by simulation (seed eq. 3.11,
        :func:`fricq.identify.fs_search.search_static_friction`); reported under
        ``karnopp_ls.Fs_search``.

    Returns
    -------
    IdentifyReport
        A method that cannot work on this log reports ``failed`` or ``inconclusive`` with
        its reason instead of raising.
    """
    options = options or {}
    # a voltage drive or a rotary joint: the methods see the applied force on an axis
    rec, rig = force_view(rec, rig)
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        msg = f"unknown method {unknown[0]!r} (known: {', '.join(METHODS)})"
        raise FricqError(msg)
    results, fits = {}, {}
    for name in methods:
        results[name], fit = _run(METHODS[name](**options.get(name, {})), rec, rig)
        if fit is not None:
            fits[name] = fit
    ls = results.get("karnopp_ls")
    if fs_search and ls is not None and ls.status == "ok" and "karnopp_ls" in fits:
        found = search_static_friction(fits["karnopp_ls"].prepared, rig.mechanics, ls.params)
        results["karnopp_ls"] = replace(ls, diagnostics={**ls.diagnostics, "Fs_search": found})
    model, notes = _model(results)
    return IdentifyReport(source=rec.source, methods=results, model=model, model_notes=notes,
                          fits=fits)
