"""Every number of ``fricq batch`` and ``fricq trend`` carries its unit, read from the
identify reports: a rotary joint's (the real Rhoban BAM XL330 records) and a cart's."""

import json
import shutil
from pathlib import Path

import pytest

from fricq.batch import Job, run_batch
from fricq.cli import main
from tests._cli import run_cli as run

ROOT = Path(__file__).parents[2] / "fixtures"
BAM = ROOT / "realdata" / "bam"
CART = ROOT / "limit_cycle"


@pytest.fixture(scope="module")
def bam_batch(tmp_path_factory):
    """The two real BAM logs (a rotary joint) through ``fricq batch``: (folder, stdout)."""
    out = tmp_path_factory.mktemp("bam") / "out"
    code = main(["batch", f"{BAM}/*.json", "--map", str(BAM / "map.toml"), "--rig",
                 str(BAM / "rig.toml"), "-o", str(out), "--quiet", "--jobs", "1"])
    assert code == 0
    return out


def test_a_rotary_joint_s_columns_are_in_n_m_and_rad_per_s(bam_batch):
    data = json.loads((bam_batch / "results.json").read_text())
    units = data["units"]
    for col in ("karnopp_ls.Fc_pos", "karnopp_ls.Fc_neg", "karnopp_ls.Fc_neg.lo",
                "karnopp_ls.Fc_neg.hi", "model.Fc_pos", "model.Fs_pos", "model.Fs_neg"):
        assert units[col] == "N m", col
    for col in ("karnopp_ls.Fv_pos", "karnopp_ls.Fv_neg.hi", "model.Fv_neg"):
        assert units[col] == "N m s/rad", col
    assert units["karnopp_ls.DV"] == units["model.DV"] == "rad/s"
    assert units["seconds"] == "s"
    # statuses, reasons and counts have none; every row column with a unit is named
    assert not any(c.endswith((".status", ".reason")) or "n_samples" in c for c in units)
    assert all(c in units for r in data["rows"] for c in r
               if c.startswith("karnopp_ls.F") or c.startswith("model.") and
               c != "model.warnings")
    assert {"rows", "gates", "n_logs", "n_failed_logs", "cached", "exit_code"} <= set(data)
    assert all("units" not in r for r in data["rows"])
    # the CSV keeps its bare header (tools parse it); the summary names the units
    assert "karnopp_ls.Fc_pos," in (bam_batch / "results.csv").read_text().splitlines()[0]
    summary = (bam_batch / "summary.md").read_text()
    assert "| karnopp_ls.Fc_pos [N m] |" in summary
    assert "| karnopp_ls.Fv_neg [N m s/rad] |" in summary and "| model.Fs_neg [N m] |" in summary


def test_trend_prints_each_parameter_with_its_unit(capsys, bam_batch):
    code, text, _ = run(capsys, "trend", bam_batch / "results.json")
    assert code == 0
    lines = {ln.split()[0]: ln for ln in text.splitlines()}
    assert lines["model.Fc_neg"].split(" last ")[1].split()[1:3] == ["N", "m"]
    assert "N m s/rad" in lines["karnopp_ls.Fv_pos"] and "rad/s" in lines["karnopp_ls.DV"]
    code, text, _ = run(capsys, "trend", bam_batch / "results.json", "--json", "-")
    assert {t["field"]: t["unit"] for t in json.loads(text)}["model.Fc_pos"] == "N m"


def test_an_older_results_json_without_units_still_trends(capsys, bam_batch, tmp_path):
    data = json.loads((bam_batch / "results.json").read_text())
    del data["units"]
    old = tmp_path / "results.json"
    old.write_text(json.dumps(data))
    code, text, _ = run(capsys, "trend", old)
    assert code == 0
    line = next(ln for ln in text.splitlines() if ln.startswith("model.Fc_neg "))
    assert line.split(" last ")[1].split()[1:3] == ["no", "significant"]  # no unit shown
    code, text, _ = run(capsys, "trend", old, "--json", "-")
    assert all(t["unit"] == "" for t in json.loads(text))


def test_a_cache_entry_from_before_units_is_recomputed(bam_batch, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(bam_batch, out)
    for entry in (out / ".cache").glob("*.json"):
        row = json.loads(entry.read_text())
        del row["units"]
        entry.write_text(json.dumps(row))
    code = main(["batch", f"{BAM}/*.json", "--map", str(BAM / "map.toml"), "--rig",
                 str(BAM / "rig.toml"), "-o", str(out), "--quiet", "--jobs", "1"])
    data = json.loads((out / "results.json").read_text())
    assert code == 0 and data["cached"] == 0 and data["units"]["model.Fc_neg"] == "N m"


def test_a_cart_s_columns_are_in_n_and_m_per_s_and_a_batch_keeps_one_unit(tmp_path):
    cart = Job(log=str(CART / "seed_rig_40s.csv.gz"), rig_text=(CART / "rig.toml").read_text(),
               map_path=None, methods=("karnopp_ls",))
    bam = Job(log=str(BAM / "2026-01-15_10h29m37.json"),
              rig_text=(BAM / "rig.toml").read_text(), map_path=str(BAM / "map.toml"),
              methods=("karnopp_ls",))
    report = run_batch([cart, bam])
    units = report.units
    assert units["karnopp_ls.Fc_neg"] == units["model.Fs_pos"] == "N"
    assert units["karnopp_ls.Fv_pos"] == units["karnopp_ls.Fv_pos.lo"] == "N s/m"
    assert units["karnopp_ls.DV"] == "m/s"
    # the rotary log states its columns in rad/s, N m: not among m/s, N; the cart's row stands
    first, second = report.rows
    assert first["status"] == "ok" and second["status"] == "failed"
    assert "in rad/s, the batch's earlier logs' in m/s" in second["error"]
    assert "separate batches" in second["error"] and report.exit_code == 2
    assert report.to_dict()["units"] == dict(sorted(units.items()))


def test_trend_axes_and_the_html_table_name_the_units(bam_batch):
    from fricq.batch import SUMMARY_FIELDS, read_results, trends
    from fricq.report.html import batch_html
    from fricq.report.trend_plots import plot_trends

    data = read_results(bam_batch / "results.json")
    found = [t for t in trends(data["rows"], units=data["units"]) if t.field in SUMMARY_FIELDS]
    fig = plot_trends(found)
    assert {ax.get_ylabel() for ax in fig.axes} == {
        "karnopp_ls.Fc_pos [N m]", "karnopp_ls.Fc_neg [N m]", "karnopp_ls.Fv_pos [N m s/rad]",
        "karnopp_ls.Fv_neg [N m s/rad]"}  # the model's Fs is undetermined on both logs
    page = batch_html(data, fields=SUMMARY_FIELDS)
    assert "<th>karnopp_ls.Fv_pos [N m s/rad]</th>" in page
    assert "<th>model.Fs_pos [N m]</th>" in page


def test_a_model_with_a_negative_magnitude_is_flagged_in_the_batch(bam_batch):
    # kp 400 sin_sin: the regression's Fc_neg is negative; identify warns, and a batch that
    # dropped the warning said "all good" over it
    data = json.loads((bam_batch / "results.json").read_text())
    rows = {Path(r["log"]).name: r for r in data["rows"]}
    warned = rows["2026-01-15_10h29m14.json"]
    assert warned["model.Fc_neg"] < 0 and "Fc_neg" in warned["model.warnings"]
    assert "negative" in warned["model.warnings"]
    assert "model.warnings" not in rows["2026-01-15_10h29m37.json"]
    summary = (bam_batch / "summary.md").read_text()
    assert summary.startswith("## fricq batch: processed; 1 of 2 models with warnings")
    assert "### Warnings on the model" in summary and "10h29m14.json`: Fc_neg" in summary
    assert data["exit_code"] == 0  # a warning is not a gate: the --fail-if gates decide
