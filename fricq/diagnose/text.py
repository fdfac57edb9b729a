"""Plain-language and Markdown renderings of a :class:`~fricq.diagnose.DiagnosisResult`."""

from __future__ import annotations

from typing import Any

__all__ = ["format_diagnosis", "in_rig_units", "limit_not_reached", "limits_text",
           "markdown_diagnosis", "rig_unit"]


#: The cart's units (a result without ``baseline.units``: older JSON, a cart rig).
_CART_UNITS = {"force": "N", "position": "m", "velocity": "m/s", "inertia": "kg",
               "viscous": "N s/m", "stiffness": "N/m"}
#: Parameter name -> unit key of :data:`_CART_UNITS` (None: dimensionless or seconds).
_PARAM_UNIT = {"delta_F": "force", "force": "force", "amplitude": "force", "i_max": "force",
               "k": "stiffness", "x0": "position", "x_lo": "position", "x_hi": "position",
               "pitch": "position", "vs": "velocity", "delta_M": "inertia",
               "sigma0": "stiffness", "width": "position", "motor_mass": "inertia"}


def _units(d: dict[str, Any]) -> dict[str, str]:
    return (d.get("baseline") or {}).get("units") or _CART_UNITS


def _is_plant(d: dict[str, Any]) -> bool:
    """A one-coordinate rig (axis, rotary joint): no rod, the drive command as current."""
    return not ((d.get("baseline") or {}).get("rig_kind") or "cart").startswith("cart")


def _params(p: dict[str, float], u: dict[str, str] | None = None) -> str:
    u = u or _CART_UNITS

    def unit(k: str) -> str:
        if k in ("delay", "tau"):
            return " s"
        key = _PARAM_UNIT.get(k)
        return f" {u[key]}" if key else ""

    return ", ".join(f"{k} = {v:.4g}{unit(k)}" for k, v in p.items())


def _milli(unit: str) -> str:
    """The milli-unit a position or speed is printed in (mm, mrad, mm/s, mrad/s)."""
    return "m" + unit


def _where(w: dict[str, Any], u: dict[str, str] | None = None, plant: bool = False) -> str:
    u = u or _CART_UNITS
    eq = w.get("equation", "cart")
    if eq == "cart" and plant:
        eq = "joint" if u["position"] == "rad" else "axis"
    parts = [f"the {eq} equation"]
    if w.get("segment_type") == "stick":
        parts.append("stick segments ending in a break-away")
    if w.get("speed_band_m_s"):
        lo, hi = w["speed_band_m_s"]
        parts.append(f"|v| {1e3 * lo:.0f}-{1e3 * hi:.0f} {_milli(u['velocity'])}")
    if w.get("position_band_m"):
        lo, hi = w["position_band_m"]
        parts.append(f"x {1e3 * lo:.0f} to {1e3 * hi:.0f} {_milli(u['position'])}")
    if w.get("time_windows_s"):
        # pooled logs: each window in its own log's time, and which log (1-based)
        logs = [f" of log {k + 1}" for k in w["records"]] if w.get("records") else None
        parts.append("e.g. t = " + ", ".join(
            f"{a:.1f}-{b:.1f} s" + (logs[j] if logs else "")
            for j, (a, b) in enumerate(w["time_windows_s"][:2])))
    return "; ".join(parts)


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def limit_not_reached(entry: dict[str, Any]) -> bool:
    """A ``minimum_detectable`` entry whose scan never passed (its ``basis`` says "not
    reached", at its start for a linear effect, after the method for a delay or lag): its
    value is a lower bound, not a limit."""
    return "not reached" in str(entry.get("basis", ""))


def limits_text(minimum: dict[str, dict[str, Any]], u: dict[str, str]) -> str:
    """``minimum_detectable`` in one line, units of the rig (`u`); a limit not reached is
    a lower bound (the gates still fail at that size) and reads ``> value (not reached)``;
    a band (a delay passing from the limit ``up_to`` a larger size) reads ``value up to
    value``."""
    sizes = []
    for name, v in minimum.items():
        keys = [k for k in v if k not in ("unit", "at", "basis", "note", "detectable",
                                          "up_to", "fitted", "grid_top", "fitted_at",
                                          "opposite_sign", "by_at")]
        if keys and "unit" in v:
            unit = rig_unit(v["unit"], u)
            over = limit_not_reached(v)
            band = f" up to {v['up_to']:.3g} {unit}" if "up_to" in v else ""
            sizes.append(f"{name} {keys[0]} {'> ' if over else ''}{v[keys[0]]:.3g} "
                         f"{unit}{band}{' (not reached)' if over else ''}".rstrip())
    return "; ".join(sizes)


def format_diagnosis(d: dict[str, Any]) -> str:
    """A short account for the terminal, from :meth:`DiagnosisResult.to_dict`."""
    u, plant = _units(d), _is_plant(d)
    kind = (d.get("baseline") or {}).get("rig_kind")
    lines = [f"{d['source']}: verdict {d['verdict']}"
             + (f" ({kind} rig; forces in {u['force']}, positions in {u['position']})"
                if plant else "")]
    for f in d["findings"]:
        b = f["fit_before"].get("kstep_100ms_pct")
        a = f["fit_after"].get("kstep_100ms_pct")
        fit = (f"adding it changes the held-out 100 ms prediction fit from {b:.2f} % to "
               f"{a:.2f} %" if a is not None and b is not None else "")
        lines.append(f"  The model leaves out {f['effect']} "
                     f"({_params(f['parameters'], u)}); "
                     f"it shows up in {_where(f['where'], u, plant)}; {fit}.")
        cl_b, cl_a = f["fit_before"].get("closed_loop"), f["fit_after"].get("closed_loop")
        usable = cl_b and cl_a and "unavailable" not in cl_b and "unavailable" not in cl_a
        if usable and "position_rmse" in cl_b and "position_rmse" in cl_a:
            # a one-coordinate rig: the run re-created under its controller
            lines.append(
                f"    Closed loop ({cl_b.get('controller', '')}, the run re-created; before "
                f"/ after): position RMSE {1e3 * cl_b['position_rmse']['sim']:.3g} / "
                f"{1e3 * cl_a['position_rmse']['sim']:.3g} {_milli(u['position'])}, fit "
                f"{cl_b['fit_pct']['sim']:.2f} / {cl_a['fit_pct']['sim']:.2f} %"
                + (f" (not simulated: {', '.join(cl_a['not_simulated'])})"
                   if cl_a.get("not_simulated") else "") + ".")
        elif usable and "amplitude_x_m" in cl_b:
            amp = cl_b["amplitude_x_m"]
            per = cl_b["period_s"]
            lines.append(
                f"    Closed loop (recording / before / after): amplitude "
                f"{1e3 * amp['real']:.1f} / {1e3 * amp['sim']:.1f} / "
                f"{1e3 * cl_a['amplitude_x_m']['sim']:.1f} mm, period "
                f"{_num(per['real'])} / {_num(per['sim'])} / "
                f"{_num(cl_a['period_s']['sim'])} s, stuck "
                f"{100 * cl_b['stick_fraction']['real']:.0f} / "
                f"{100 * cl_b['stick_fraction']['sim']:.0f} / "
                f"{100 * cl_a['stick_fraction']['sim']:.0f} %.")
        if f["alternatives"]:
            lines.append(f"    Ambiguous: {', '.join(f['alternatives'])} explain the data "
                         f"equally well; to separate them: {f['experiment']}.")
    ev = d["evidence"]
    sc = d.get("sensor_chain") or {}
    if sc:
        obs = sc.get("observer")
        obs_txt = (f", velocity observer order {obs['order']} at {obs['bandwidth_hz']:.3g} Hz"
                   if obs else "")
        lines.append(f"  Sensor chain: log every {1e3 * sc['log_period_s']:.3g} ms, control "
                     f"every {1e3 * sc['control_period_s']:.3g} ms "
                     f"({sc['sources'].get('control_period', '?')}), encoder "
                     + (f"{1e6 * sc['x_step_m']:.3g} u{u['position']}" if u["position"] == "m"
                        else f"{1e3 * sc['x_step_m']:.3g} m{u['position']}") + obs_txt
                     + (f", current noise {sc['current_noise_a']:.3g} A."
                        if not plant else "."))
    nul = ev.get("null", {})
    if nul:
        lines.append(f"  Null of gate G4: {nul.get('kind')} ({nul.get('reason')}).")
    for flag in ev.get("sanity", {}).get("flags", []):
        lines.append(f"  Sanity: {flag}.")
    if d["verdict"] == "nothing_missing":
        lines.append(f"  Nothing is missing: no catalogue effect passes the gates, the "
                     f"50 ms prediction error is {ev['floor_ratio']:.2f} x the quantisation "
                     f"floor; whiteness: {ev.get('whiteness_test', '')}.")
        lines.append("  Smallest detectable: " + limits_text(d["minimum_detectable"], u))
    elif d["verdict"] == "unexplained":
        where = ev.get("unexplained_where", {})
        lines.append(f"  Unexplained: the prediction error is {ev['floor_ratio']:.2f} x the "
                     "quantisation floor and no catalogue effect passes all gates: "
                     f"{where.get('note', '')}.")
        line = where.get("periodic_in_time")
        if line:
            lines.append(f"    A force periodic in time: {line['frequency_hz']:.3g} Hz, about "
                         f"{line['amplitude_N']:.2g} {u['force']}; {_where(where, u, plant)}.")
    return "\n".join(lines)


def rig_unit(unit: str, u: dict[str, str]) -> str:
    """A cart unit (N, N/m, kg, N s/m, m) in the rig's own units `u` (``baseline.units``:
    N m, N m/rad, kg m^2, N m s/rad, rad on a rotary joint); any other unit unchanged, so
    a unit already the rig's stays as it is."""
    return {"N": u["force"], "N/m": u["stiffness"], "kg": u["inertia"],
            "N s/m": u["viscous"], "m": u["position"]}.get(unit, unit)


def in_rig_units(minimum: dict[str, dict[str, Any]], u: dict[str, str]
                 ) -> dict[str, dict[str, Any]]:
    """``minimum_detectable`` with each ``unit`` in the rig's units (the limits are computed
    in the weak form's, SI of the rig's coordinate, but named by the cart's units)."""
    return {n: ({**v, "unit": rig_unit(v["unit"], u)} if "unit" in v else v)
            for n, v in minimum.items()}


def markdown_diagnosis(d: dict[str, Any], figures: list[str]) -> str:
    """A Markdown report with the findings, the evidence and the figures."""
    out = [f"# Diagnosis of {d['source']}", "", f"**Verdict:** {d['verdict']}", "",
           "## Baseline", "", "| parameter | value |", "|---|---|"]
    out += [f"| {k} | {v} |" for k, v in d["baseline"]["model"].items()]
    out += ["", "Held-out fit of the baseline: " + ", ".join(
        f"{k} = {v}" for k, v in d["baseline"]["fit"].items()), "", "## Findings", ""]
    if not d["findings"]:
        out.append("None.")
    for f in d["findings"]:
        out += [f"### {f['effect']}", "",
                f"- parameters: {_params(f['parameters'], _units(d))}",
                f"- where: {_where(f['where'], _units(d), _is_plant(d))}",
                f"- alternatives: {', '.join(f['alternatives']) or 'none'}",
                f"- held-out fit before: {f['fit_before']}",
                f"- held-out fit after: {f['fit_after']}",
                f"- evidence: {f['evidence']}", ""]
    out += ["## Evidence", "", "```", str(d["evidence"]), "```", ""]
    out += [f"![{p}]({p})" for p in figures]
    return "\n".join(out) + "\n"
