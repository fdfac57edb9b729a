"""Plain-language and Markdown renderings of a :class:`~fricq.diagnose.DiagnosisResult`."""

from __future__ import annotations

from typing import Any

__all__ = ["format_diagnosis", "markdown_diagnosis"]


def _params(p: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:.4g}" for k, v in p.items())


def _where(w: dict[str, Any]) -> str:
    parts = [f"the {w.get('equation', 'cart')} equation"]
    if w.get("segment_type") == "stick":
        parts.append("stick segments ending in a break-away")
    if w.get("speed_band_m_s"):
        lo, hi = w["speed_band_m_s"]
        parts.append(f"|v| {1e3 * lo:.0f}-{1e3 * hi:.0f} mm/s")
    if w.get("position_band_m"):
        lo, hi = w["position_band_m"]
        parts.append(f"x {1e3 * lo:.0f} to {1e3 * hi:.0f} mm")
    if w.get("time_windows_s"):
        parts.append("e.g. t = " + ", ".join(f"{a:.1f}-{b:.1f} s"
                                             for a, b in w["time_windows_s"][:2]))
    return "; ".join(parts)


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def format_diagnosis(d: dict[str, Any]) -> str:
    """A short account for the terminal, from :meth:`DiagnosisResult.to_dict`."""
    lines = [f"{d['source']}: verdict {d['verdict']}"]
    for f in d["findings"]:
        b = f["fit_before"].get("kstep_100ms_pct")
        a = f["fit_after"].get("kstep_100ms_pct")
        fit = (f"adding it changes the held-out 100 ms prediction fit from {b:.2f} % to "
               f"{a:.2f} %" if a is not None and b is not None else "")
        lines.append(f"  The model leaves out {f['effect']} ({_params(f['parameters'])}); "
                     f"it shows up in {_where(f['where'])}; {fit}.")
        cl_b, cl_a = f["fit_before"].get("closed_loop"), f["fit_after"].get("closed_loop")
        if cl_b and cl_a and "unavailable" not in cl_b and "unavailable" not in cl_a:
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
                     f"{1e6 * sc['x_step_m']:.3g} um{obs_txt}, current noise "
                     f"{sc['current_noise_a']:.3g} A.")
    nul = ev.get("null", {})
    if nul:
        lines.append(f"  Null of gate G4: {nul.get('kind')} ({nul.get('reason')}).")
    for flag in ev.get("sanity", {}).get("flags", []):
        lines.append(f"  Sanity: {flag}.")
    if d["verdict"] == "nothing_missing":
        lines.append(f"  Nothing is missing: no catalogue effect passes the gates, the "
                     f"50 ms prediction error is {ev['floor_ratio']:.2f} x the quantisation "
                     f"floor; whiteness: {ev.get('whiteness_test', '')}.")
        sizes = []
        for name, v in d["minimum_detectable"].items():
            keys = [k for k in v if k not in ("unit", "at", "basis", "note", "detectable")]
            if keys and "unit" in v:
                sizes.append(f"{name} {keys[0]} {v[keys[0]]:.3g} {v['unit']}".rstrip())
        lines.append("  Smallest detectable: " + "; ".join(sizes))
    elif d["verdict"] == "unexplained":
        where = ev.get("unexplained_where", {})
        lines.append(f"  Unexplained: the prediction error is {ev['floor_ratio']:.2f} x the "
                     "quantisation floor and no catalogue effect passes all gates: "
                     f"{where.get('note', '')}.")
        line = where.get("periodic_in_time")
        if line:
            lines.append(f"    A force periodic in time: {line['frequency_hz']:.3g} Hz, about "
                         f"{line['amplitude_N']:.2g} N; {_where(where)}.")
    return "\n".join(lines)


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
        out += [f"### {f['effect']}", "", f"- parameters: {_params(f['parameters'])}",
                f"- where: {_where(f['where'])}",
                f"- alternatives: {', '.join(f['alternatives']) or 'none'}",
                f"- held-out fit before: {f['fit_before']}",
                f"- held-out fit after: {f['fit_after']}",
                f"- evidence: {f['evidence']}", ""]
    out += ["## Evidence", "", "```", str(d["evidence"]), "```", ""]
    out += [f"![{p}]({p})" for p in figures]
    return "\n".join(out) + "\n"
