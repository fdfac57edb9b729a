"""Batch results as a CSV table, JUnit XML and a Markdown summary (renders only)."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr

__all__ = ["batch_markdown", "junit_xml", "with_unit", "write_table"]

_FIRST = ("log", "status", "error", "time", "time_source", "seconds")


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    rest = sorted({k for r in rows for k in r} - set(_FIRST))
    return [*[c for c in _FIRST if any(c in r for r in rows)], *rest]


def with_unit(name: str, unit: str) -> str:
    """A column or axis label: ``karnopp_ls.Fc_pos [N m]``; `name` alone without a unit."""
    return f"{name} [{unit}]" if unit else name


def write_table(rows: list[dict[str, Any]], path: str | Path) -> None:
    """One row per log, every parameter with its interval and status, as CSV.

    The header is the bare column names (tools parse them); the units are in
    ``results.json``'s ``units`` and the summary's headers."""
    cols = _columns(rows)
    with Path(path).open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def junit_xml(report: dict[str, Any]) -> str:
    """JUnit XML: one test suite, one test case per log ("processed") and per log and gate."""
    cases = []
    for row in report["rows"]:
        name = quoteattr(f"{row['log']} processed")
        secs = row.get("seconds", 0.0)
        if row["status"] == "ok":
            cases.append(f'    <testcase classname="fricq.batch" name={name} time="{secs:.3f}"/>')
        else:
            msg = quoteattr(row.get("error", ""))
            cases.append(f'    <testcase classname="fricq.batch" name={name} time="{secs:.3f}">'
                         f"<error message={msg}>{escape(row.get('error', ''))}</error>"
                         "</testcase>")
    for gate in report["gates"]:
        name = quoteattr(f"{gate['log']} gate: {gate['gate']}")
        if gate["error"]:
            cases.append(f'    <testcase classname="fricq.gates" name={name}>'
                         f"<error message={quoteattr(gate['error'])}/></testcase>")
        elif gate["failed"]:
            msg = quoteattr(f"fail-if holds: {gate['gate']}")
            cases.append(f'    <testcase classname="fricq.gates" name={name}>'
                         f"<failure message={msg}/></testcase>")
        else:
            cases.append(f'    <testcase classname="fricq.gates" name={name}/>')
    n_fail = sum(g["failed"] and not g["error"] for g in report["gates"])
    n_err = report["n_failed_logs"] + sum(bool(g["error"]) for g in report["gates"])
    head = (f'<?xml version="1.0" encoding="UTF-8"?>\n<testsuites>\n  <testsuite name="fricq '
            f'batch" tests="{len(cases)}" failures="{n_fail}" errors="{n_err}" '
            f'time="{report["seconds"]:.3f}">')
    return "\n".join([head, *cases, "  </testsuite>", "</testsuites>", ""])


def batch_markdown(report: dict[str, Any], *, fields: tuple[str, ...] = (
        "karnopp_ls.Fc_pos", "karnopp_ls.Fc_neg", "karnopp_ls.Fv_pos", "karnopp_ls.Fv_neg",
        "model.Fs_pos", "model.Fs_neg")) -> str:
    """A Markdown summary for a CI job page: counts, a parameter table (each header with
    its unit from the report's ``units``), the models' warnings, failures."""
    rows = report["rows"]
    units = report.get("units", {})
    out = io.StringIO()
    code = report["exit_code"]
    warned = [r for r in rows if r.get("model.warnings")]
    verdict = {0: f"processed; {len(warned)} of {len(rows)} models with warnings" if warned
               else "all good", 1: "a gate failed", 2: "some logs could not be processed"}
    out.write(f"## fricq batch: {verdict.get(code, str(code))}\n\n")
    out.write(f"{report['n_logs']} logs, {report['n_failed_logs']} not processed, "
              f"{report['n_failed_gates']} gate failures, {report['cached']} from cache, "
              f"{report['seconds']:.1f} s.\n\n")
    out.write("| log | status | " + " | ".join(with_unit(f, units.get(f, "")) for f in fields)
              + " |\n")
    out.write("|---|---|" + "---|" * len(fields) + "\n")
    for r in rows:
        cells = []
        for f in fields:
            v = r.get(f)
            lo, hi = r.get(f"{f}.lo"), r.get(f"{f}.hi")
            cell = "" if v is None else f"{v:.4g}"
            if v is not None and lo is not None:
                cell += f" [{lo:.4g}, {hi:.4g}]"
            cells.append(cell)
        out.write(f"| `{Path(r['log']).name}` | {r['status']} | " + " | ".join(cells) + " |\n")
    if warned:
        out.write("\n### Warnings on the model\n\n")
        for r in warned:
            out.write(f"* `{r['log']}`: {r['model.warnings']}\n")
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        out.write("\n### Not processed\n\n")
        for r in failed:
            out.write(f"* `{r['log']}`: {r['error']}\n")
    bad = [g for g in report["gates"] if g["failed"] or g["error"]]
    if bad:
        out.write("\n### Gates\n\n")
        for g in bad:
            out.write(f"* `{g['log']}`: `{g['gate']}` " + (f"could not be evaluated: "
                                                         f"{g['error']}" if g["error"]
                                                         else "holds") + "\n")
    return out.getvalue()
