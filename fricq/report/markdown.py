"""Markdown renderings (renders, computes nothing)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["identify_markdown"]

_PARAMS = ("Fc_pos", "Fc_neg", "Fs_pos", "Fs_neg", "Fv_pos", "Fv_neg", "DV", "M")


def _cell(res: dict[str, Any], key: str) -> str:
    if key not in res or not isinstance(res[key], float):
        return ""
    ci = res.get("ci", {}).get(key)
    return f"{res[key]:.4g}" + (f" [{ci[0]:.4g}, {ci[1]:.4g}]" if ci else "")


def identify_markdown(report: dict[str, Any], figures: Sequence[Path] = (),
                      base: Path | None = None) -> str:
    """One log's identify report as Markdown: status per method, a parameter table with
    95 % intervals, the model, warnings and the figures (relative to `base`)."""
    lines = [f"# Friction identification: `{report['source']}`", ""]
    methods = report["methods"]
    lines += ["| method | status | " + " | ".join(_PARAMS) + " |",
              "|---|---|" + "---|" * len(_PARAMS)]
    for name, res in methods.items():
        cells = [_cell(res, k) for k in _PARAMS]
        lines.append(f"| {name} | {res['status']} | " + " | ".join(cells) + " |")
    lines.append("")
    units = next((res["units"] for res in methods.values() if "units" in res), {})
    named = [units.get(k) for k in ("Fc_pos", "Fv_pos", "DV", "M")]
    shown = [u for u in named if u] or ["N", "N s/m", "m/s", "kg"]
    lines.append(f"Units: {', '.join(dict.fromkeys(shown))}; intervals are 95 %.")
    for name, res in methods.items():
        if res["reason"]:
            lines.append(f"* **{name}**: {res['reason']}")
        for w in res.get("warnings", []):
            lines.append(f"* **{name}** warning: {w}")
    if "model" in report:
        lines += ["", "## Model (a rig file's `[friction]` table)", "", "```toml",
                  "[friction]"]
        lines += [f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v!r}"
                  for k, v in report["model"].items()]
        lines += ["```", ""]
        lines += [f"* {note}" for note in report.get("model_notes", [])]
    if figures:
        lines += ["", "## Figures", ""]
        for fig in figures:
            rel = fig.relative_to(base) if base is not None else fig
            lines.append(f"![{fig.stem}]({rel.as_posix()})")
    return "\n".join(lines) + "\n"
