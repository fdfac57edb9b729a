"""The batch output folder: what ``fricq batch -o DIR`` writes, and reading it back.

The folder is a contract CI jobs and ``fricq trend`` rely on::

    DIR/results.csv     one row per log: every parameter, its interval and status
    DIR/results.json    the same rows, each column's unit, the gate verdicts and the counts
                        (BatchReport.to_dict)
    DIR/junit.xml       one test case per log ("processed") and per log and gate
    DIR/summary.md      a Markdown summary for a CI job page
    DIR/figures/        with an HTML report: per-log figures and trends.png
    DIR/.cache/         results by content hash (run_batch's cache_dir)

The JUnit, Markdown and HTML files can be put elsewhere (``--junit``, ``--report``,
``--html``); the two results files always live in the folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fricq.batch.runner import BatchReport
from fricq.batch.trend import trends
from fricq.errors import InputError
from fricq.outputs import atomic_path, prepare_dir, write_text

__all__ = ["SUMMARY_FIELDS", "BatchOutputs", "figures_dir", "read_results", "write_outputs"]

#: Parameters of the Markdown/HTML summaries and of the trend figure.
SUMMARY_FIELDS = ("karnopp_ls.Fc_pos", "karnopp_ls.Fc_neg", "karnopp_ls.Fv_pos",
                  "karnopp_ls.Fv_neg", "model.Fs_pos", "model.Fs_neg")


@dataclass(frozen=True, slots=True)
class BatchOutputs:
    """Paths :func:`write_outputs` wrote.

    Attributes
    ----------
    folder, results_csv, results_json, junit, summary : Path
        The output folder and its files (`junit` and `summary` may lie outside it).
    html : Path or None
        The HTML report, when asked for.
    figures : tuple of Path
        Trend figures of the HTML report.
    markdown : str
        The Markdown summary's text (what ``fricq batch`` prints).
    """

    folder: Path
    results_csv: Path
    results_json: Path
    junit: Path
    summary: Path
    html: Path | None
    figures: tuple[Path, ...]
    markdown: str


def figures_dir(folder: str | Path) -> Path:
    """Where per-log and trend figures of an HTML report go: ``folder/figures``."""
    return Path(folder) / "figures"


def write_outputs(report: BatchReport, folder: str | Path, *, junit: Path | None = None,
                  summary: Path | None = None, html: Path | None = None,
                  fields: tuple[str, ...] = SUMMARY_FIELDS) -> BatchOutputs:
    """Write the output folder of one batch (see the module docstring for its layout).

    Parameters
    ----------
    report : BatchReport
        The result of :func:`~fricq.batch.run_batch`.
    folder : path
        The output folder (created).
    junit, summary : Path, optional
        JUnit XML and Markdown paths (default ``folder/junit.xml``, ``folder/summary.md``).
    html : Path, optional
        Also write a self-contained HTML report with a trend figure.
    fields : tuple of str
        Parameters of the summaries.
    """
    from fricq.report.batch import batch_markdown, junit_xml, write_table

    # every file atomically (temp file + rename) and never over one of the batch's logs
    out = prepare_dir(folder)
    data = report.to_dict()
    csv_path, json_path = out / "results.csv", out / "results.json"
    with atomic_path(csv_path) as tmp:
        write_table(report.rows, tmp)
    write_text(json_path, json.dumps(data, indent=2, allow_nan=False) + "\n")
    junit_path = junit or out / "junit.xml"
    write_text(junit_path, junit_xml(data))
    markdown = batch_markdown(data, fields=fields)
    summary_path = summary or out / "summary.md"
    write_text(summary_path, markdown)
    figures: tuple[Path, ...] = ()
    if html is not None:
        from fricq.report.html import batch_html

        found = [t for t in trends(report.rows, units=report.units) if t.field in fields]
        if found:
            from fricq.report.plots import save
            from fricq.report.trend_plots import plot_trends

            figures = (save(plot_trends(found), figures_dir(out) / "trends.png"),)
        write_text(html, batch_html(data, fields=fields, trend_figures=list(figures)))
    return BatchOutputs(folder=out, results_csv=csv_path, results_json=json_path,
                        junit=junit_path, summary=summary_path, html=html, figures=figures,
                        markdown=markdown)


def read_results(path: str | Path) -> dict[str, Any]:
    """Read a batch's ``results.json`` back (``rows``, ``units``, ``gates``, counts).

    A results.json from before ``units`` reads with ``units = {}``.

    Raises
    ------
    InputError
        If the file is missing, not JSON, holds no list of result rows, or its ``units``
        is not a map of column names to unit names.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
        rows = data["rows"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        msg = f"not a fricq batch results.json ({err})"
        raise InputError(msg, source=str(p)) from err
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        msg = "not a fricq batch results.json ('rows' is not a list of rows)"
        raise InputError(msg, source=str(p))
    units = data.get("units", {})
    if not isinstance(units, dict) or not all(isinstance(u, str) for u in units.values()):
        msg = "not a fricq batch results.json ('units' is not a map of column to unit)"
        raise InputError(msg, source=str(p))
    return {**data, "units": units}
