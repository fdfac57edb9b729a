"""``fricq batch`` and ``fricq trend``: many logs for CI and fleets.

Exit codes of ``fricq batch``: 0 all good, 1 a gate failed, 2 some logs could not be
processed (takes precedence over 1), 3 usage error.
"""

from __future__ import annotations

import glob
import json
import sys
from pathlib import Path
from typing import Any

import click

from fricq.batch import Job, parse_gate, run_batch, trends
from fricq.cli._common import (
    check_output_option,
    json_option,
    map_option,
    rig_option,
    write_json,
    write_text,
)
from fricq.errors import ExitCode, InputError
from fricq.identify import DEFAULT_METHODS, METHODS
from fricq.outputs import note_input, prepare_dir
from fricq.report.batch import batch_markdown, junit_xml, write_table
from fricq.report.html import batch_html
from fricq.report.plots import save
from fricq.report.trend_plots import plot_trends
from fricq.rig import dump_rig, load_rig

__all__ = ["register"]

_SUMMARY_FIELDS = ("karnopp_ls.Fc_pos", "karnopp_ls.Fc_neg", "karnopp_ls.Fv_pos",
                   "karnopp_ls.Fv_neg", "model.Fs_pos", "model.Fs_neg")


def _expand(patterns: tuple[str, ...]) -> list[str]:
    paths: list[str] = []
    for pat in patterns:
        hits = sorted(glob.glob(pat, recursive=True)) if glob.has_magic(pat) else [pat]
        if not hits:
            msg = f"no file matches {pat!r}"
            raise click.UsageError(msg)
        paths.extend(hits)
    return list(dict.fromkeys(paths))


@click.command("batch")
@click.argument("patterns", nargs=-1, required=True)
@rig_option
@map_option
@click.option("--method", "method_text", default=",".join(DEFAULT_METHODS), show_default=True,
              help=f"Comma-separated methods ({', '.join(METHODS)}).")
@click.option("--jobs", type=int, default=2, show_default=True, help="Local worker processes.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("fricq-batch"), show_default=True,
              help="Folder for results.csv/.json, junit.xml, summary.md and the cache.")
@json_option("the results")
@click.option("--junit", "junit_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, callback=check_output_option,
              help="JUnit XML path (default: OUT/junit.xml).")
@click.option("--html", "html_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, callback=check_output_option,
              help="Write a self-contained HTML report (with figures).")
@click.option("--fail-if", "gates", multiple=True,
              help='Gate, e.g. "karnopp_ls.Fc_neg > 12" (repeatable).')
@click.option("--diagnose", "run_diagnose", is_flag=True,
              help="Also run fricq diagnose on every log (diagnose.verdict, .findings).")
@click.option("--no-cache", is_flag=True, help="Recompute every log.")
@click.option("--scheduler", default=None, help="Dask scheduler tcp://HOST:PORT.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def batch_cmd(patterns: tuple[str, ...], rig_path: Path | None, map_path: Path | None,
              method_text: str, jobs: int, out_dir: Path, json_path: str | None,
              junit_path: Path | None, html_path: Path | None, gates: tuple[str, ...],
              run_diagnose: bool, no_cache: bool, scheduler: str | None, quiet: bool) -> int:
    """Identify friction in every log matching PATTERNS, in parallel."""
    rig = load_rig(rig_path)
    parsed = [parse_gate(g) for g in gates]
    methods = tuple(m.strip() for m in method_text.split(",") if m.strip())
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        msg = f"unknown method {unknown[0]!r} (known: {', '.join(METHODS)})"
        raise click.UsageError(msg)
    if jobs < 1:
        msg = "must be >= 1"
        raise click.BadParameter(msg, param_hint="--jobs")
    prepare_dir(out_dir)
    figures = str(out_dir / "figures") if html_path is not None else None
    job_list = [Job(log=p, rig_text=dump_rig(rig), map_path=str(map_path) if map_path else None,
                    methods=methods, figures_dir=figures, diagnose=run_diagnose)
                for p in _expand(patterns)]
    for j in job_list:  # read by the workers: protect them from the outputs here
        note_input(j.log)
    bar: Any = None
    if not quiet:
        bar = click.progressbar(length=len(job_list), label="identifying",
                                file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.update(done - bar.pos)

    report = run_batch(job_list, gates=parsed, n_jobs=jobs, scheduler=scheduler,
                       cache_dir=None if no_cache else out_dir / ".cache", progress=progress)
    if bar is not None:
        bar.render_finish()
    data = report.to_dict()
    write_table(report.rows, out_dir / "results.csv")
    write_json(data, out_dir / "results.json")
    write_text(junit_path or out_dir / "junit.xml", junit_xml(data))
    summary = batch_markdown(data, fields=_SUMMARY_FIELDS)
    write_text(out_dir / "summary.md", summary)
    if html_path is not None:
        tr = [t for t in trends(report.rows) if t.field in _SUMMARY_FIELDS]
        figs = [save(plot_trends(tr), out_dir / "figures" / "trends.png")] if tr else []
        write_text(html_path, batch_html(data, fields=_SUMMARY_FIELDS, trend_figures=figs))
    if json_path is not None:
        write_json(data, json_path)
    if json_path != "-":
        click.echo(summary)
    return report.exit_code


@click.command("trend")
@click.argument("results", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--by", type=click.Choice(["time", "file"]), default="time", show_default=True,
              help="Order logs by their time (content, name or mtime) or by file name.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, callback=check_output_option, help="Write the trend figure here.")
@click.option("--level", type=float, default=0.01, show_default=True,
              help="Significance level of the drift test.")
@json_option("the trends")
def trend_cmd(results: Path, by: str, plot_path: Path | None, level: float,
              json_path: str | None) -> int:
    """Each parameter of a batch's results.json against time, with a drift test."""
    try:
        data = json.loads(results.read_text(encoding="utf-8"))
        rows = data["rows"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        msg = f"not a fricq batch results.json ({err})"
        raise InputError(msg, source=str(results)) from err
    found = trends(rows, by=by, level=level)  # type: ignore[arg-type]
    for t in found:
        flag = (f"CHANGE {t.size:+.4g} at {t.at} (p = {t.p_value:.3g})" if t.change
                else f"no significant change (p = {t.p_value:.3g})")
        finite = [v for v in t.values if v == v]
        last = f"{finite[-1]:.4g}" if finite else "-"
        click.echo(f"{t.field:28s} last {last:>10s}  {flag}")
    if plot_path is not None and found:
        save(plot_trends(found), plot_path)
    if json_path is not None:
        write_json([t.to_dict() for t in found], json_path)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``batch`` and ``trend`` to `group`."""
    group.add_command(batch_cmd)
    group.add_command(trend_cmd)
