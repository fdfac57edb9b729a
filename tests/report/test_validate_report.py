"""``fricq.report.validate_report``: the table and the figure of ``fricq validate``."""

import numpy as np

from fricq.report.validate_report import format_validation, plot_validation
from fricq.rig import Rig
from fricq.validate import Pair, ValidationResult, ValidationTrajectory


def _result(model, *, theta=True, period=None, fit_theta=None, warnings=()):
    t = np.linspace(0.0, 8.0, 801)
    x = 0.035 * np.sin(2 * np.pi * t / 2.5)
    th = 0.01 * np.cos(2 * np.pi * t / 2.5) if theta else None
    traj = ValidationTrajectory(t=t, i=np.sign(np.cos(t)), x=x, theta=th,
                                i_sim=np.sign(np.cos(t)), x_sim=0.9 * x,
                                theta_sim=None if th is None else 0.9 * th)
    return ValidationResult(
        source="lc.csv", model=model, friction=Rig().friction, mode="closed",
        fit_x_pct=94.71, fit_theta_pct=fit_theta, amplitude_x=Pair(0.035, 0.0349),
        period_s=Pair(period, None if period is None else period + 0.1),
        stick_low_x=Pair(-0.0427, None), stick_high_x=Pair(0.0262, 0.0261),
        stick_fraction=Pair(0.19, None), trajectory=traj, warnings=warnings)


def test_format_validation_writes_one_row_per_model_with_dashes_for_missing_measures():
    text = format_validation([_result("rig", period=2.5, fit_theta=89.2),
                              _result("ellipse", warnings=("no oscillation",))])
    assert text == (
        "lc.csv (closed loop, 8.0 s)\n"
        "  model            fit x  fit th   ampl x [mm]  period [s]  stick low [mm] "
        "stick high [mm]   stuck %\n"
        "                     [%]     [%]      real/sim    real/sim        real/sim "
        "       real/sim  real/sim\n"
        "  rig               94.7    89.2     35.0/34.9   2.50/2.60         -42.7/- "
        "      26.2/26.1      19/0\n"
        "  ellipse           94.7       -     35.0/34.9         -/-         -42.7/- "
        "      26.2/26.1      19/0\n"
        "    warning: no oscillation")


def test_plot_validation_writes_the_figure_named_after_the_log(tmp_path):
    results = [_result("rig"), _result("plain", theta=False)]
    path = plot_validation(results, tmp_path / "run3.csv.gz", tmp_path / "figs")
    assert path == tmp_path / "figs" / "validate_run3.png"
    assert path.stat().st_size > 10_000
