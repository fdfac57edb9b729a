"""Terminal summary of an identify report (renders, computes nothing).

The answer first: the friction model, each parameter with its unit, interval and source;
then the checks between methods and the model's warnings; then each method's details.
Every line fits in :data:`WIDTH` columns.
"""

from __future__ import annotations

import textwrap
from typing import Any

from fricq.units import LINEAR

__all__ = ["WIDTH", "format_identify", "markdown_view"]

WIDTH = 99
"""Longest line [columns]."""

_PARAM_KEYS = ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV", "vs", "M",
               "offset", "mgl")


def _unit(name: str, res: dict[str, Any]) -> str:
    # the report states each number's unit (a rotary joint's friction is in N m); an
    # older report without them is in a linear axis's
    return res.get("units", {}).get(name) or LINEAR.of(name)


def _wrap(text: str, indent: str, *, first: str | None = None) -> list[str]:
    return textwrap.wrap(text, width=WIDTH, initial_indent=first if first is not None
                         else indent, subsequent_indent=indent + "  ",
                         break_on_hyphens=False)


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _param_line(name: str, p: dict[str, Any]) -> list[str]:
    if p["value"] is None:
        lo, hi, unit = p["lo"], p["hi"], p["unit"]
        rng = ""
        if lo is not None and hi is not None:
            rng = f"between {lo:.4g} and {hi:.4g} {unit}; "
        elif lo is not None:
            rng = f"at least {lo:.4g} {unit}; "
        elif hi is not None:
            rng = f"at most {hi:.4g} {unit}; "
        return _wrap(f"undetermined: {rng}{p.get('reason', '')}", "      ",
                     first=f"    {name:8s} ")
    ci = f"[{_num(p['lo'])}, {_num(p['hi'])}]" if p["lo"] is not None else ""
    line = [f"    {name:8s} {p['value']:10.4g} {p['unit']:9s} {ci:19s} {p['source']}"]
    if p.get("bias"):
        line += _wrap(f"reads {p['bias']}", "      ", first="      ")
    return line


def _model_block(model: dict[str, Any]) -> list[str]:
    lines = ["  friction model (Karnopp; 95 % intervals; source = the method it came from)"]
    for name, p in model["parameters"].items():
        lines += _param_line(name, p)
    if not model.get("complete", True):
        lines += _wrap("not a complete [friction] table: a parameter above is undetermined "
                       "(static friction: run an open-loop ramp test, --method ramp)", "    ")
    return lines


def _method_block(name: str, res: dict[str, Any]) -> list[str]:
    head = f"    {name}: {res['status']}"
    lines = _wrap(f"{head} ({res['reason']})", "      ", first="") if res["reason"] else [head]
    ci = res.get("ci", {})
    for key in _PARAM_KEYS:
        val = res.get(key)
        if isinstance(val, float):
            extra = f"  [{ci[key][0]:.4g}, {ci[key][1]:.4g}]" if key in ci else ""
            unit = _unit(key, res)
            lines.append(f"      {key:8s} {val:10.4g} {unit:{max(6, len(unit))}s}{extra}")
    if isinstance(res.get("regularity"), float):
        lines.append(f"      regularity {res['regularity']:.4g} (> 1: a regular oscillation; "
                     "<= 1: inconclusive)")
    if isinstance(res.get("period_s"), float):
        lines.append(f"      period     {res['period_s']:.4g} s")
    if isinstance(res.get("expansion"), float):
        lines.append(f"      expansion  {res['expansion']:.3g} % (radii grown to the loop's "
                     "extreme points: gives Fs)")
    if isinstance(res.get("rate_hz"), float):
        lines += _wrap(f"analysis rate {res['rate_hz']:.4g} Hz: {res.get('rate_rule', '')}",
                       "      ")
    ref = res.get("refine")
    if isinstance(ref, dict):
        unit = ref.get("position_unit", "m")
        was = ", ".join(f"{k} {v:.4g}" for k, v in ref.get("regression", {}).items())
        lines += _wrap(f"refined by the {ref['horizon_s']:.3g} s prediction error over "
                       f"{ref['n_windows']} windows: RMS {ref['kstep_rmse_before']:.4g} -> "
                       f"{ref['kstep_rmse_after']:.4g} {unit} on this log (the regression "
                       f"gave {was})", "      ")
    for w in res.get("warnings", []):
        lines += _wrap(f"warning: {w}", "      ")
    return lines


def format_identify(report: dict[str, Any]) -> str:
    """The model, the checks, then one block per method; lines within :data:`WIDTH`."""
    rig = report.get("rig")
    lines = [report["source"]] + (_wrap(f"rig: {rig}", "  ") if rig else [])
    model = report.get("model")
    if model is not None and "parameters" in model:
        lines += _model_block(model)
    checks = report.get("checks", [])
    if checks:
        lines.append("  checks between methods")
        for c in checks:
            mark = "agree" if c["agree"] else "DISAGREE"
            lines += _wrap(f"{c['parameter']} {mark}: {c['finding']}", "      ",
                           first="    ")
    for w in (model or {}).get("warnings", []):
        lines += _wrap(f"warning: {w}", "    ", first="  ")
    if report.get("methods"):
        lines.append("  per method")
        for name, res in report["methods"].items():
            lines += _method_block(name, res)
    return "\n".join(ln.rstrip() for ln in lines)


def markdown_view(report: dict[str, Any]) -> dict[str, Any]:
    """`report` with its ``model`` as the flat ``[friction]`` values the Markdown report
    renders, and one note per parameter saying where it came from."""
    model = report.get("model")
    if model is None or "parameters" not in model:
        return report
    flat = {k: v for k, v in model.items()
            if k not in ("parameters", "complete", "warnings")}
    notes = []
    for name, p in model["parameters"].items():
        if p["value"] is None:
            notes.append(f"{name}: undetermined ({p.get('reason', '')})")
        else:
            notes.append(f"{name} = {p['value']:.4g} {p['unit']} from {p['source']}")
    notes += [f"check {c['parameter']}: {c['finding']}" for c in report.get("checks", [])]
    return {**report, "model": flat, "model_notes": notes}
