"""``fricq.report.compensate_report``: the index tables and sweep figure of ``compensate``."""

from fricq.compensate.evaluate import Indices, SweepResult
from fricq.report.compensate_report import format_indices_table, plot_sweep_indices

STABLE = Indices(name="cr", angle_iae=2.357, angle_var=0.36871, position_iae=59.63,
                 position_var=249.44, control_norm=75.41, stable=True, label="wn=0.1")
UNSTABLE = Indices(name="cr", angle_iae=None, angle_var=None, position_iae=None,
                   position_var=None, control_norm=None, stable=False, label="wn=0.25")


def test_format_indices_table_pads_labels_to_twelve_and_marks_unstable_runs():
    assert format_indices_table("sweep of cr", [("wn=0.1", STABLE), ("wn=0.25", UNSTABLE)]) == (
        "sweep of cr\n"
        "               angle IAE   angle var     pos IAE     pos var   ctrl norm\n"
        "                 [deg s]     [deg^2]      [mm s]      [mm^2]         [A]\n"
        "wn=0.1             2.357      0.3687       59.63       249.4       75.41\n"
        "wn=0.25         unstable")


def test_format_indices_table_widens_to_the_longest_label():
    lines = format_indices_table("t", [("knocker Fc -20 %, Fs +20 %", STABLE)]).split("\n")
    assert lines[3].startswith("knocker Fc -20 %, Fs +20 %       2.357")
    assert len(lines[1]) == len(lines[3]) == 26 + 5 * 12


def test_plot_sweep_indices_names_the_figure_after_compensator_and_parameters(tmp_path):
    sw = SweepResult(name="cr", parameters=("wn", "zeta"), values=((0.1, 1), (0.25, 1)),
                     rows=(STABLE, UNSTABLE))
    path = plot_sweep_indices(sw, tmp_path / "figs")
    assert path == tmp_path / "figs" / "compensation_sweep_cr_wn_zeta.png"
    assert path.stat().st_size > 0
