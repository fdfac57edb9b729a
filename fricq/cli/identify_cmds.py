"""``fricq identify``: closed-loop friction quantification on one or many logs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from fricq.cli._common import (
    json_option,
    map_option,
    plots_option,
    report_option,
    rig_option,
    write_json,
    write_text,
)
from fricq.errors import ExitCode, RigError
from fricq.identify import DEFAULT_METHODS, METHODS, identify
from fricq.identify.ramp import pool_ramp_results
from fricq.io import read_log
from fricq.report.identify_plots import plot_identify
from fricq.report.identify_text import format_identify
from fricq.report.markdown import identify_markdown
from fricq.rig import load_rig

__all__ = ["register"]


def _segment(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        t0, t1 = (float(v) for v in text.split(":"))
    except ValueError as err:
        msg = f"expected T0:T1 in seconds, got {text!r}"
        raise RigError(msg, key="--segment") from err
    if not t1 > t0:
        msg = f"T1 must exceed T0, got {text!r}"
        raise RigError(msg, key="--segment")
    return t0, t1


@click.command("identify")
@click.argument("logs", nargs=-1, required=True, type=click.Path(path_type=Path))
@rig_option
@map_option
@click.option("--method", "method_text", default=",".join(DEFAULT_METHODS), show_default=True,
              help=f"Comma-separated methods ({', '.join(METHODS)}).")
@click.option("--fs", type=float, default=100.0, show_default=True,
              help="Analysis sample rate [Hz].")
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
@click.option("--segment", default=None, help="Ellipse segment T0:T1 [s] (default: automatic).")
@json_option()
@plots_option()
@report_option("a Markdown report (figures linked from --plots)")
def identify_cmd(logs: tuple[Path, ...], rig_path: Path | None, map_path: Path | None,
                 method_text: str, fs: float, fir_order: int, fir_cutoff: float,
                 estimate_mass: bool, offset: bool, gravity: bool, dv: float | None,
                 select: str,
                 segment: str | None, json_path: str | None, plots_dir: Path | None,
                 report_path: Path | None) -> int:
    """Quantify static, Coulomb and viscous friction per direction from closed-loop logs."""
    rig = load_rig(rig_path)
    methods = [m.strip() for m in method_text.split(",") if m.strip()]
    options: dict[str, dict[str, Any]] = {
        "karnopp_ls": {"fs": fs, "fir_order": fir_order, "fir_cutoff": fir_cutoff,
                       "estimate_mass": estimate_mass, "offset": offset, "gravity": gravity,
                       "dv": dv, "select": select},
        "ellipse": {"fs": fs, "segment": _segment(segment)},
    }
    reports, markdown, ramp_results = [], [], []
    for path in logs:
        rec = read_log(path, map_path)
        report = identify(rec, rig, methods=methods, options=options)
        if "ramp" in report.methods:
            ramp_results.append(report.methods["ramp"])
        figures = (plot_identify(report, rig.mechanics.beta, plots_dir)
                   if plots_dir is not None else [])
        reports.append(report.to_dict())
        base = report_path.parent if report_path is not None else None
        markdown.append(identify_markdown(reports[-1], figures, base=base))
    if report_path is not None:
        write_text(report_path, "\n".join(markdown))
    if json_path != "-":
        for rep in reports:
            click.echo(format_identify(rep))
    out: dict[str, Any] = reports[0] if len(reports) == 1 else {"logs": reports}
    if len(ramp_results) > 1:
        # seed Table 3.2: the statistics over every ramp test of every log
        pooled = pool_ramp_results(ramp_results).to_dict()
        out["pooled"] = {"methods": {"ramp": pooled}}
        if json_path != "-":
            click.echo(format_identify({"source": f"{len(ramp_results)} logs pooled",
                                        "methods": {"ramp": pooled}}))
    if json_path is not None:
        write_json(out, json_path)
    return ExitCode.OK


def register(group: click.Group) -> None:
    """Add ``identify`` to `group`."""
    group.add_command(identify_cmd)
