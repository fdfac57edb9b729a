"""One friction model from several methods, and the checks between them.

Every parameter of the answer names the method it came from. The rule (docs/identify.md,
"The model"):

* ``Fc±, Fv±, DV`` (and ``M``, ``offset``, ``mgl`` when estimated) from ``karnopp_ls``;
  without it ``Fc±`` from the seed's ``ellipse`` (which assumes no viscous friction) and
  ``Fv±`` undetermined;
* ``Fs±`` from ``breakaway`` when it is conclusive; else from ``ellipse_corrected`` (the
  seed's ellipse on the push minus the regression's viscous term) when its ``Fc`` agrees
  with the regression's; else **undetermined**, with the reasons and the range the log
  does bound: ``Fs >= Fc`` below, the largest push the loop held (the seed's expanded
  ellipse) above. A value is never copied from another parameter.

A check compares two methods' estimates of one parameter. They agree when the difference
is within the two intervals' half-widths added in quadrature (or 2 % of the value, the
tolerance of a good closed-loop estimate, when a method has no interval); otherwise the
finding names the assumption that explains the gap and the estimate to trust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from fricq.identify.base import IdentificationResult
from fricq.units import LINEAR, AxisUnits

__all__ = ["Check", "FrictionModel", "Parameter", "assemble_model", "UNITS"]

#: Unit of each parameter family (the name before ``_pos``/``_neg``) on a linear axis
#: (a rotary joint's: :data:`fricq.units.ANGULAR`).
UNITS = {k: LINEAR.of(k) for k in ("Fc", "Fs", "Fv", "DV", "M", "offset", "mgl")}

SIDES = ("pos", "neg")
#: Relative agreement assumed for an estimate without an interval.
REL_TOL = 0.02


def unit_of(name: str, units: AxisUnits = LINEAR) -> str:
    """Unit of parameter `name` (``Fc_pos`` -> ``N``; ``N m`` on a rotary joint)."""
    return units.of(name)


@dataclass(frozen=True, slots=True)
class Parameter:
    """One parameter of the answer.

    Attributes
    ----------
    name : str
        ``Fc_pos``, ``Fs_neg``, ...
    value : float or None
        Estimate in SI (`unit`); None when undetermined.
    lo, hi : float or None
        95 % interval; for an undetermined parameter the range the log bounds it to (either
        may be None).
    unit : str
        ``N``, ``N s/m``, ``m/s``, ``kg``, ``N m`` (a rotary joint's: ``N m``,
        ``N m s/rad``, ``rad/s``, ``kg m^2``).
    source : str
        The method it came from, or ``undetermined``.
    reason : str
        For an undetermined parameter why; else a note (empty when none).
    bias : str
        A bias its source states and its interval does not hold (empty when none).
    """

    name: str
    value: float | None
    lo: float | None
    hi: float | None
    unit: str
    source: str
    reason: str = ""
    bias: str = ""

    @property
    def determined(self) -> bool:
        """True when the log gave a value."""
        return self.value is not None

    def to_dict(self) -> dict[str, Any]:
        """``{value, lo, hi, unit, source}`` plus ``reason`` when there is one."""
        out: dict[str, Any] = {"value": self.value, "lo": self.lo, "hi": self.hi,
                               "unit": self.unit, "source": self.source}
        if self.reason:
            out["reason"] = self.reason
        if self.bias:
            out["bias"] = self.bias
        return out


@dataclass(frozen=True, slots=True)
class Check:
    """Two methods' estimates of one parameter, compared.

    Attributes
    ----------
    parameter : str
        The parameter compared.
    methods : (str, str)
        The two methods.
    values : (float, float)
        Their estimates, unit of the parameter.
    agree : bool
        Whether the difference is within the intervals (see the module notes).
    finding : str
        One or two sentences: the gap, the violated assumption and its evidence.
    trust : str
        The method whose estimate to use (both when they agree: the first).
    unit : str
        Unit of `values`.
    """

    parameter: str
    methods: tuple[str, str]
    values: tuple[float, float]
    agree: bool
    finding: str
    trust: str
    unit: str = "N"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"parameter": self.parameter, "methods": list(self.methods),
                "values": list(self.values), "unit": self.unit,
                "agree": self.agree, "trust": self.trust, "finding": self.finding}


@dataclass(frozen=True, slots=True)
class FrictionModel:
    """The answer: every parameter with its source, and the checks behind the choice.

    Attributes
    ----------
    parameters : dict of str to Parameter
        ``Fs±, Fc±, Fv±, DV`` and any extra regressor, in that order.
    checks : tuple of Check
        Every cross-method comparison made.
    warnings : tuple of str
        About the model as a whole (negative terms, ...).
    """

    parameters: dict[str, Parameter]
    checks: tuple[Check, ...] = ()
    warnings: tuple[str, ...] = field(default=())

    def value(self, name: str) -> float | None:
        """Value of parameter `name` or None."""
        p = self.parameters.get(name)
        return None if p is None else p.value

    @property
    def complete(self) -> bool:
        """True when every Karnopp parameter is determined (a rig's friction table)."""
        return all(self.value(k) is not None for k in
                   ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV"))

    def distrusted(self) -> set[tuple[str, str]]:
        """``(method, parameter)`` pairs a failed check says not to use. An ellipse
        distrusted on ``Fc`` of a direction is distrusted on its ``Fs`` too: both are read
        off the same fitted loop, ``Fs`` as ``Fc`` times the expansion."""
        out: set[tuple[str, str]] = set()
        for c in self.checks:
            if not c.agree:
                out.update((m, c.parameter) for m in c.methods if m != c.trust)
        out |= {(m, "Fs" + p[2:]) for m, p in out
                if m.startswith("ellipse") and p.startswith("Fc_")}
        return out

    def to_dict(self) -> dict[str, Any]:
        """``model`` of the JSON: the flat determined values (``model: karnopp``,
        ``Fc_pos``, ...) as before, and ``parameters``."""
        out: dict[str, Any] = {"model": "karnopp"}
        out.update({k: p.value for k, p in self.parameters.items() if p.value is not None})
        out["complete"] = self.complete
        out["parameters"] = {k: p.to_dict() for k, p in self.parameters.items()}
        if self.warnings:
            out["warnings"] = list(self.warnings)
        return out


def _ok(results: dict[str, IdentificationResult], name: str) -> IdentificationResult | None:
    r = results.get(name)
    return r if r is not None and r.status == "ok" else None


def _from(res: IdentificationResult, name: str, u: AxisUnits, note: str = "") -> Parameter:
    lo, hi = res.intervals.get(name, (None, None))
    bias = str(res.diagnostics.get("biased", {}).get(name, ""))
    return Parameter(name=name, value=res.params[name], lo=lo, hi=hi, unit=u.of(name),
                     source=res.method, reason=note, bias=bias)


def _half_width(res: IdentificationResult, name: str) -> float:
    if name in res.intervals:
        lo, hi = res.intervals[name]
        return 0.5 * (hi - lo)
    return REL_TOL * abs(res.params[name])


def _agree(a: IdentificationResult, b: IdentificationResult, name: str) -> bool:
    gap = abs(a.params[name] - b.params[name])
    return gap <= math.hypot(_half_width(a, name), _half_width(b, name))


def _check_fc(el: IdentificationResult, ls: IdentificationResult, side: str, u: AxisUnits
              ) -> Check:
    """The seed's ellipse against the regression on ``Fc``."""
    name = f"Fc_{side}"
    ve, vl = el.params[name], ls.params[name]
    fv = ls.params.get(f"Fv_{side}", 0.0)
    speed = float(el.diagnostics.get("speed_centre", 0.0))
    if _agree(el, ls, name):
        return Check(name, (el.method, ls.method), (ve, vl), True,
                     f"{el.method} {ve:.4g} {u.force} and {ls.method} {vl:.4g} {u.force} "
                     "agree", ls.method, u.force)
    if el.method == "ellipse" and fv > 0 and ve > vl:
        finding = (f"{el.method} {ve:.4g} {u.force} vs {ls.method} {vl:.4g} {u.force}: the "
                   f"seed's ellipse assumes no viscous friction, but {ls.method} finds "
                   f"Fv_{side} {fv:.3g} {u.damping}, which widens the loop by about Fv v = "
                   f"{fv * speed:.3g} {u.force} at its centre-line speed {speed:.3g} "
                   f"{u.speed}; trust {ls.method}")
    else:
        finding = (f"{el.method} {ve:.4g} {u.force} vs {ls.method} {vl:.4g} {u.force} differ "
                   "by more than "
                   f"their intervals: the ellipse's loop is not the Coulomb + static shape "
                   f"it assumes (filtering, SIPO threshold, a model term it lacks); trust "
                   f"{ls.method}")
    return Check(name, (el.method, ls.method), (ve, vl), False, finding, ls.method, u.force)


def _check_seed_fs(el: IdentificationResult, ec: IdentificationResult, side: str,
                   u: AxisUnits) -> Check:
    """The seed's ellipse against its viscous-corrected variant on ``Fs``."""
    name = f"Fs_{side}"
    ve, vc = el.params[name], ec.params[name]
    if _agree(el, ec, name):
        return Check(name, (el.method, ec.method), (ve, vc), True,
                     f"{el.method} {ve:.4g} {u.force} and {ec.method} {vc:.4g} {u.force} "
                     "agree", ec.method, u.force)
    fv = ec.diagnostics.get("Fv_removed", {}).get(f"Fv_{side}", 0.0)
    finding = (f"{el.method} {ve:.4g} {u.force} vs {ec.method} {vc:.4g} {u.force}: the seed's "
               f"expansion grows a loop widened by the viscous force (Fv_{side} {fv:.3g} "
               f"{u.damping} removed in {ec.method}) until it holds the single most extreme "
               f"point; trust {ec.method}")
    return Check(name, (el.method, ec.method), (ve, vc), False, finding, ec.method, u.force)


def _check_fs(br: IdentificationResult, ec: IdentificationResult, side: str, u: AxisUnits
              ) -> Check:
    name = f"Fs_{side}"
    vb, ve = br.params[name], ec.params[name]
    if _agree(br, ec, name):
        return Check(name, (br.method, ec.method), (vb, ve), True,
                     f"{br.method} {vb:.4g} {u.force} and {ec.method} {ve:.4g} {u.force} "
                     "agree", br.method, u.force)
    finding = (f"{br.method} {vb:.4g} {u.force} vs {ec.method} {ve:.4g} {u.force}: the "
               "ellipse's expansion "
               "is set by the single most extreme point of the filtered loop, the "
               "break-aways by the pushes that started each slide; trust "
               f"{br.method}")
    return Check(name, (br.method, ec.method), (vb, ve), False, finding, br.method, u.force)


def _static(side: str, results: dict[str, IdentificationResult], fc: Parameter | None,
            checks: list[Check], u: AxisUnits) -> Parameter:
    name = f"Fs_{side}"
    br = _ok(results, "breakaway")
    ec = _ok(results, "ellipse_corrected")
    ls = _ok(results, "karnopp_ls")
    if br is not None:
        return _from(br, name, u)
    why = []
    if ec is not None and ls is not None:
        fc_check = next((c for c in checks if c.parameter == f"Fc_{side}"
                         and c.methods[0] == "ellipse_corrected"), None)
        if fc_check is not None and fc_check.agree and ec.params[name] >= ls.params[
                f"Fc_{side}"]:
            notes = []
            if "breakaway" in results:
                notes.append(f"breakaway {results['breakaway'].status}: "
                             f"{results['breakaway'].reason}")
            return _from(ec, name, u, "; ".join(notes))
        why.append("the viscous-corrected ellipse's Fc disagrees with the regression's")
    bad = results.get("breakaway")
    if bad is not None:
        why.insert(0, f"breakaway {bad.status}: {bad.reason}")
    elif not why:
        why.append("no static-friction method was run (breakaway, ellipse)")
    # Fs >= Fc bounds Fs only where Fc is a magnitude (a negative Fc is flagged apart)
    lo = fc.value if fc is not None and fc.value is not None and fc.value > 0 else None
    refined = ls.diagnostics.get("refine", {}) if ls is not None else {}
    if ls is not None and refined.get("model") == "stribeck" and name in ls.params:
        # the refinement's curve is the friction at rest while it slides, not a
        # break-away; below Fc it contradicts the bound "at least Fc"
        at_rest = ls.params[name]
        why.append(f"karnopp_ls's k-step Stribeck curve puts the friction at rest at "
                   f"{at_rest:.4g} {u.force}")
        if lo is not None and at_rest < lo:
            lo = None
    el = _ok(results, "ellipse")
    hi = el.params[name] if el is not None else None
    if hi is not None and lo is not None and hi < lo:
        hi = None
    return Parameter(name=name, value=None, lo=lo, hi=hi, unit=u.force, source="undetermined",
                     reason="; ".join(why))


def _negative_warnings(params: dict[str, Parameter]) -> list[str]:
    out = []
    for k in ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg"):
        p = params.get(k)
        if p is not None and p.value is not None and p.value < 0:
            out.append(f"{k} = {p.value:.4g} {p.unit} is negative: a friction magnitude "
                       "cannot be, so the model is missing something (a delay, a "
                       "position-dependent force, a different friction law); run "
                       "`fricq diagnose` on this log")
    return out


def assemble_model(results: dict[str, IdentificationResult], *, units: AxisUnits = LINEAR
                   ) -> FrictionModel:
    """The friction model and the checks from every method's result (module notes).

    `units` names the units the values are in (:func:`fricq.units.axis_units` of the rig
    kind: a rotary joint's friction is a torque); the numbers are SI either way.
    """
    u = units
    ls, el = _ok(results, "karnopp_ls"), _ok(results, "ellipse")
    ec, br = _ok(results, "ellipse_corrected"), _ok(results, "breakaway")
    checks: list[Check] = []
    for side in SIDES:
        if ls is not None:
            for other in (el, ec):
                if other is not None:
                    checks.append(_check_fc(other, ls, side, u))
        if el is not None and ec is not None:
            checks.append(_check_seed_fs(el, ec, side, u))
        if br is not None and ec is not None:
            checks.append(_check_fs(br, ec, side, u))
    params: dict[str, Parameter] = {}
    fcs: dict[str, Parameter | None] = {}
    for side in SIDES:
        if ls is not None:
            fcs[side] = _from(ls, f"Fc_{side}", u)
        elif el is not None:
            fcs[side] = _from(el, f"Fc_{side}", u, "the seed's ellipse: assumes no viscous "
                              "friction (karnopp_ls did not run or failed)")
        else:
            fcs[side] = None
    for side in SIDES:
        params[f"Fs_{side}"] = _static(side, results, fcs[side], checks, u)
    for side in SIDES:
        fc = fcs[side]
        params[f"Fc_{side}"] = fc or Parameter(f"Fc_{side}", None, None, None, u.force,
                                               "undetermined", "no Coulomb-level method "
                                               "succeeded")
    for side in SIDES:
        name = f"Fv_{side}"
        params[name] = (_from(ls, name, u) if ls is not None else Parameter(
            name, None, None, None, u.damping, "undetermined",
            "needs karnopp_ls (the ellipse assumes no viscous friction)"))
    if ls is not None:
        params["DV"] = Parameter("DV", ls.params["DV"], None, None, u.speed, "karnopp_ls",
                                 "the band where the whole Karnopp model fits best; "
                                 "filtered, quantised data smear it")
        for extra in ("M", "offset", "mgl"):
            if extra in ls.params:
                params[extra] = _from(ls, extra, u)
    else:
        params["DV"] = Parameter("DV", None, None, None, u.speed, "undetermined",
                                 "needs karnopp_ls")
    search = ls.diagnostics.get("Fs_search") if ls is not None else None
    warnings = _negative_warnings(params)
    if search is not None and ls is not None:
        for side in SIDES:
            if (not params[f"Fs_{side}"].determined
                    and search[f"Fs_{side}"] <= 1.01 * max(ls.params[f"Fc_{side}"], 0.0)):
                warnings.append(f"the velocity-error search (seed eq. 3.11) put Fs_{side} "
                                f"at Fc_{side}: it found no static excess to fit, which "
                                "is not a measurement of Fs")
    return FrictionModel(parameters=params, checks=tuple(checks), warnings=tuple(warnings))


