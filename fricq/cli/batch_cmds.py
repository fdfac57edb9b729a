"""``fricq batch`` and ``fricq trend``: many logs for CI and fleets.

Exit codes of ``fricq batch``: 0 all good, 1 a gate failed, 2 some logs could not be
processed (takes precedence over 1), 3 usage error. The output folder is
:mod:`fricq.batch.output`'s contract.
"""

from __future__ import annotations

import glob
import sys
from pathlib import Path
from typing import Any

import click

from fricq.choices import DEFAULT_METHODS, IDENTIFY_METHODS
from fricq.cli._common import (
    Command,
    check_output_option,
    deprecated_option,
    html_option,
    jobs_option,
    json_option,
    map_option,
    output_option,
    plots_option,
    report_option,
    rig_option,
    write_json,
)
from fricq.errors import ExitCode, UsageError, check_choice
from fricq.outputs import note_input

__all__ = ["register"]



def _expand(patterns: tuple[str, ...]) -> list[str]:
    paths: list[str] = []
    for pat in patterns:
        hits = sorted(glob.glob(pat, recursive=True)) if glob.has_magic(pat) else [pat]
        if not hits:
            msg = f"no file matches {pat!r}"
            raise UsageError(msg)
        paths.extend(hits)
    return list(dict.fromkeys(paths))


@click.command("batch", cls=Command, renamed={"--out": "--output"})
@click.argument("patterns", nargs=-1, required=True)
@rig_option
@map_option
@click.option("--method", "method_text", default=None,
              help=f"Comma-separated methods ({', '.join(IDENTIFY_METHODS)}; default: "
              f"{','.join(DEFAULT_METHODS)}).")
@jobs_option("Local worker processes")
@output_option("Folder for results.csv/.json, junit.xml, summary.md and the cache.",
               default=Path("fricq-batch"), dir_okay=True, file_okay=False)
@json_option("the results")
@click.option("--junit", "junit_path", type=click.Path(dir_okay=False, path_type=Path),
              default=None, callback=check_output_option,
              help="JUnit XML path (default: OUTPUT/junit.xml).")
@report_option("the Markdown summary (default: OUTPUT/summary.md)")
@html_option("a self-contained HTML report (with figures)")
@click.option("--fail-if", "gates", multiple=True,
              help='Gate, e.g. "karnopp_ls.Fc_neg > 12" (repeatable).')
@click.option("--diagnose", "run_diagnose", is_flag=True,
              help="Also run fricq diagnose on every log (diagnose.verdict, .findings).")
@click.option("--no-cache", is_flag=True, help="Recompute every log.")
@click.option("--scheduler", default=None,
              help="Dask scheduler tcp://HOST:PORT (needs the dask extra).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def batch_cmd(patterns: tuple[str, ...], rig_path: Path | None, map_path: Path | None,
              method_text: str | None, jobs: int, output: Path, json_path: str | None,
              junit_path: Path | None, report_path: Path | None, html_path: Path | None,
              gates: tuple[str, ...], run_diagnose: bool, no_cache: bool,
              scheduler: str | None, quiet: bool) -> int:
    """Identify friction in every log matching PATTERNS, in parallel.

    Writes the output folder (results.csv, results.json, junit.xml, summary.md) and
    prints the summary; exit code 1 if a gate failed, 2 if a log could not be processed.
    """
    from fricq.batch import Job, figures_dir, parse_gate, run_batch, write_outputs
    from fricq.identify import METHODS
    from fricq.io.mapping import load_mapping
    from fricq.rig import dump_rig, load_rig

    rig = load_rig(rig_path)
    if map_path is not None:  # as the rig: a bad mapping file fails once, naming itself
        load_mapping(map_path)
    parsed = [parse_gate(g) for g in gates]
    text = method_text if method_text is not None else ",".join(DEFAULT_METHODS)
    methods = tuple(check_choice("method", m.strip(), METHODS, key="--method")
                    for m in text.split(",") if m.strip())
    figures = str(figures_dir(output)) if html_path is not None else None
    job_list = [Job(log=p, rig_text=dump_rig(rig), map_path=str(map_path) if map_path else None,
                    methods=methods, figures_dir=figures, diagnose=run_diagnose)
                for p in _expand(patterns)]
    for j in job_list:  # read by the workers: protect them from the outputs here
        note_input(j.log)
    bar: Any = None
    if not quiet:
        bar = click.progressbar(length=len(job_list), label="identifying", file=sys.stderr)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.update(done - bar.pos)

    report = run_batch(job_list, gates=parsed, n_jobs=jobs, scheduler=scheduler,
                       cache_dir=None if no_cache else output / ".cache", progress=progress)
    if bar is not None:
        bar.render_finish()
    written = write_outputs(report, output, junit=junit_path, summary=report_path,
                            html=html_path)
    if json_path is not None:
        write_json(report.to_dict(), json_path)
    if json_path != "-":
        click.echo(written.markdown)
    if report.n_failed_logs:
        click.echo(f"error: {report.n_failed_logs} of {len(report.rows)} logs could not be "
                   f"processed (see {written.summary})", err=True)
    return report.exit_code


@click.command("trend")
@click.argument("results", type=click.Path(path_type=Path))  # a folder: exit 2
@click.option("--by", type=click.Choice(["time", "file"]), default="time", show_default=True,
              help="Order logs by their time (content, name or mtime) or by file name.")
@plots_option("trends.png")
@deprecated_option("--plot", "plot_path", use="--plots DIR",
                   type=click.Path(dir_okay=False, path_type=Path))
@click.option("--level", type=float, default=0.01, show_default=True,
              help="Significance level of the drift test.")
@json_option("the trends")
def trend_cmd(results: Path, by: str, plots_dir: Path | None, plot_path: Path | None,
              level: float, json_path: str | None) -> int:
    """Each parameter of a batch's results.json against time, with a drift test."""
    from fricq.batch import read_results, trends

    data = read_results(results)
    found = trends(data["rows"], by=by, level=level, units=data["units"])  # type: ignore[arg-type]
    if json_path != "-":
        for t in found:
            unit = f" {t.unit}" if t.unit else ""  # an older results.json has none
            flag = (f"CHANGE {t.size:+.4g}{unit} at {t.at} (p = {t.p_value:.3g})" if t.change
                    else f"no significant change (p = {t.p_value:.3g})")
            finite = [v for v in t.values if v == v]
            last = f"{finite[-1]:.4g}" if finite else "-"
            click.echo(f"{t.field:28s} last {last:>10s}{unit:10s}  {flag}")
    targets = [p for p in (plots_dir / "trends.png" if plots_dir else None, plot_path) if p]
    if targets and found:
        from fricq.report.plots import save
        from fricq.report.trend_plots import plot_trends

        for target in targets:
            click.echo(f"wrote {save(plot_trends(found), target)}", err=True)
    if json_path is not None:
        write_json([t.to_dict() for t in found], json_path)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``batch`` and ``trend`` to `group`."""
    group.add_command(batch_cmd)
    group.add_command(trend_cmd)
