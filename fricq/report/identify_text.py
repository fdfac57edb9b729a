"""Terminal summary of an identify report (renders, computes nothing)."""

from __future__ import annotations

from typing import Any

__all__ = ["format_identify"]

_UNITS = {"Fc": "N", "Fs": "N", "Fv": "N s/m", "DV": "m/s", "M": "kg", "offset": "N",
          "mgl": "N m"}


def _unit(name: str) -> str:
    return _UNITS.get(name.split("_")[0], "")


def format_identify(report: dict[str, Any]) -> str:
    """One block per method: each parameter with its interval, then the model."""
    lines = [f"{report['source']}"]
    for name, res in report["methods"].items():
        lines.append(f"  {name}: {res['status']}" + (f" ({res['reason']})" if res["reason"]
                                                     else ""))
        ci = res.get("ci", {})
        for key, val in res.items():
            if isinstance(val, float) and (key[:2] in ("Fc", "Fs", "Fv") or key in
                                           ("DV", "M", "offset", "mgl")):
                extra = f"  [{ci[key][0]:.4g}, {ci[key][1]:.4g}]" if key in ci else ""
                lines.append(f"    {key:8s} {val:10.4g} {_unit(key):6s}{extra}")
        for key in ("regularity", "period_s", "expansion"):
            if isinstance(res.get(key), float):
                lines.append(f"    {key:10s} {res[key]:.4g}")
        for w in res.get("warnings", []):
            lines.append(f"    warning: {w}")
    if "model" in report:
        m = report["model"]
        body = ", ".join(f"{k} = {v:.4g}" for k, v in m.items() if k != "model")
        lines.append(f"  model (karnopp): {body}")
    return "\n".join(lines)
