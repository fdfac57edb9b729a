"""``fricq identify``: closed-loop friction quantification on one or many logs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from fricq._files import existing_log
from fricq.choices import DEFAULT_METHODS, IDENTIFY_METHODS, REFINE_MODES
from fricq.cli._common import (
    json_option,
    map_option,
    plots_option,
    report_option,
    rig_option,
    write_json,
    write_text,
)
from fricq.errors import ExitCode, UsageError
from fricq.rig import load_rig

__all__ = ["register"]


def _rate(text: str, fs: float | None) -> float | None:
    """``--rate`` [Hz] or None for ``auto``; the deprecated ``--fs`` overrides it."""
    if fs is not None:
        click.echo("warning: --fs is deprecated; use --rate", err=True)
        return fs
    if text.strip().lower() == "auto":
        return None
    try:
        rate = float(text)
    except ValueError as err:
        msg = f"--rate: expected 'auto' or a rate in Hz, got {text!r}"
        raise UsageError(msg) from err
    if not rate > 0:
        msg = f"--rate: must be positive, got {text!r}"
        raise UsageError(msg)
    return rate


def _segment(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        t0, t1 = (float(v) for v in text.split(":"))
    except ValueError as err:
        msg = f"expected T0:T1 in seconds, got {text!r}"
        raise UsageError(msg, key="--segment") from err
    if not t1 > t0:
        msg = f"T1 must exceed T0, got {text!r}"
        raise UsageError(msg, key="--segment")
    return t0, t1


@click.command("identify")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@rig_option
@map_option
@click.option("--method", "method_text", default=",".join(DEFAULT_METHODS), show_default=True,
              help=f"Comma-separated methods ({', '.join(IDENTIFY_METHODS)}).")
@click.option("--rate", "rate_text", default="auto", show_default=True,
              help="Analysis rate [Hz] of the regression, or 'auto' (chosen from the log's "
                   "rate, encoder count and speed; the ellipse then keeps the seed's 100 Hz).")
@click.option("--fs", type=float, default=None, hidden=True,
              help="Deprecated spelling of --rate.")
@click.option("--fir-order", type=int, default=20, show_default=True,
              help="Regression FIR order (0: no filter; the seed used 60).")
@click.option("--fir-cutoff", type=float, default=0.2, show_default=True,
              help="Regression FIR cut-off, normalised to Nyquist (the seed used 0.004).")
@click.option("--estimate-mass", is_flag=True, help="Estimate the cart mass M as a regressor.")
@click.option("--offset", is_flag=True,
              help="Report a constant force (offset) beside one symmetric Coulomb level.")
@click.option("--gravity", is_flag=True,
              help="Estimate an arm's gravity load mgl sin(x) (rotary joint, x in rad from "
                   "hanging down).")
@click.option("--dv", type=float, default=None,
              help="Fixed velocity threshold [m/s] for the regression (0: every moving sample).")
@click.option("--select", type=click.Choice(["ise", "mse"]), default="ise", show_default=True,
              help="How the threshold sweep chooses (see docs/identify.md).")
@click.option("--parallel-filter/--no-parallel-filter", "parallel", default=True,
              show_default=True,
              help="Low-pass the regression's Coulomb and viscous columns with the force's "
                   "filter (parallel filtering; off: the seed's regression).")
@click.option("--estimate-delay", "delay", is_flag=True,
              help="Estimate the command-to-force delay as a regressor of the regression "
                   "(reported as command_delay_s; docs/identify.md).")
@click.option("--refine", type=click.Choice(list(REFINE_MODES)), default="none",
              show_default=True,
              help="'kstep': refine the regression's Fc, Fv (and M, mgl) by the error of "
                   "position predictions --refine-horizon ahead, with a Stribeck curve "
                   "(Fs, vs) where the log supports one; 'kstep_coulomb': without it "
                   "(plain axis or rotary joint; docs/identify.md).")
@click.option("--refine-horizon", "refine_horizon_s", default=0.05, show_default=True,
              type=click.FloatRange(min=0.0, min_open=True),
              help="Prediction horizon [s] of --refine kstep.")
@click.option("--segment", default=None, help="Ellipse segment T0:T1 [s] (default: automatic).")
@click.option("--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Logs identified in parallel (one process each).")
@json_option()
@plots_option()
@report_option("a Markdown report (figures linked from --plots)")
def identify_cmd(logs: tuple[Path, ...], rig_path: Path | None, map_path: Path | None,
                 method_text: str, rate_text: str, fs: float | None, fir_order: int,
                 fir_cutoff: float, estimate_mass: bool, offset: bool, gravity: bool,
                 dv: float | None, select: str, parallel: bool, delay: bool, refine: str,
                 refine_horizon_s: float, segment: str | None, jobs: int,
                 json_path: str | None, plots_dir: Path | None,
                 report_path: Path | None) -> int:
    """Quantify static, Coulomb and viscous friction per direction from closed-loop logs."""
    for log in logs:  # a missing log fails before numpy, scipy are imported
        existing_log(log)
    from fricq.identify import identify_many

    rig = load_rig(rig_path)
    rate = _rate(rate_text, fs)
    methods = [m.strip() for m in method_text.split(",") if m.strip()]
    options: dict[str, dict[str, Any]] = {
        "karnopp_ls": {"fs": rate, "fir_order": fir_order, "fir_cutoff": fir_cutoff,
                       "estimate_mass": estimate_mass, "offset": offset, "gravity": gravity,
                       "dv": dv, "select": select, "parallel": parallel, "delay": delay},
        "ellipse": {"fs": 100.0 if rate is None else rate, "segment": _segment(segment)},
    }
    many = identify_many(logs, rig, map_path=map_path, methods=methods, options=options,
                         rig_source=str(rig_path) if rig_path is not None else "seed default",
                         jobs=jobs, refine=refine, refine_horizon_s=refine_horizon_s)
    _render(many, rig.mechanics.beta, json_path, plots_dir, report_path)
    many.require_identified()  # the report is out; a log nothing identified fails (2)
    return ExitCode.OK


def _render(many: Any, beta: float, json_path: str | None, plots_dir: Path | None,
            report_path: Path | None) -> None:
    """Terminal text, figures, the Markdown report and the JSON of `many`."""
    from fricq.report.identify_text import format_identify, markdown_view

    markdown = []
    for report in many.reports:
        data = report.to_dict()
        if json_path != "-":
            click.echo(format_identify(data))
        figures = []
        if plots_dir is not None:
            from fricq.report.identify_plots import plot_identify  # matplotlib: only here

            figures = plot_identify(report, beta, plots_dir)
        if report_path is not None:
            from fricq.report.markdown import identify_markdown

            markdown.append(identify_markdown(markdown_view(data), figures,
                                              base=report_path.parent))
    if report_path is not None:
        write_text(report_path, "\n".join(markdown))
    out = many.to_dict()
    if "pooled" in out and json_path != "-":
        n = sum("ramp" in r.methods for r in many.reports)
        click.echo(format_identify({"source": f"{n} logs pooled", **out["pooled"]}))
    if json_path is not None:
        write_json(out, json_path)


def register(group: click.Group) -> None:
    """Add ``identify`` to `group`."""
    group.add_command(identify_cmd)
