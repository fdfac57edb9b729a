import json
import shutil
from pathlib import Path

import pytest

from tests._cli import run_cli as run

FIX = Path(__file__).parents[2] / "fixtures" / "limit_cycle"


@pytest.fixture()
def logs(tmp_path):
    folder = tmp_path / "logs"
    folder.mkdir()
    shutil.copy(FIX / "seed_rig_40s.csv.gz", folder / "run_20261201-101500.csv.gz")
    (folder / "broken.csv").write_text("this is not a log\n")
    return folder


def test_batch_reports_a_broken_log_and_carries_on(capsys, logs, tmp_path):
    out = tmp_path / "out"
    code, text, _ = run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out,
                        "--quiet", "--jobs", "1")
    assert code == 2  # some logs could not be processed
    data = json.loads((out / "results.json").read_text())
    status = {Path(r["log"]).name: r["status"] for r in data["rows"]}
    assert status == {"broken.csv": "failed", "run_20261201-101500.csv.gz": "ok"}
    good = next(r for r in data["rows"] if r["status"] == "ok")
    assert good["time"] == "2026-12-01T10:15:00+00:00" and good["time_source"] == "name"
    assert "karnopp_ls.Fc_neg.lo" in good
    assert (out / "results.csv").read_text().startswith("log,status,error")
    junit = (out / "junit.xml").read_text()
    assert 'errors="1"' in junit and "broken.csv processed" in junit
    assert "some logs could not be processed" in (out / "summary.md").read_text()
    assert "not processed" in text


def test_gates_set_exit_code_1_and_appear_in_junit(capsys, logs, tmp_path):
    (logs / "broken.csv").unlink()
    out = tmp_path / "out"
    code, _, _ = run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out,
                     "--quiet", "--fail-if", "karnopp_ls.Fc_neg > 5", "--fail-if",
                     "karnopp_ls.Fc_neg > 50")
    assert code == 1
    junit = (out / "junit.xml").read_text()
    assert junit.count("<failure") == 1 and 'failures="1"' in junit
    code, _, _ = run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out,
                     "--quiet", "--fail-if", "karnopp_ls.Fc_neg > 50")
    assert code == 0


def test_usage_errors_exit_3(capsys, logs, tmp_path):
    code, _, err = run(capsys, "batch", f"{logs}/*", "--fail-if", "Fc >", "-o", tmp_path)
    assert code == 3 and "--fail-if" in err
    code, _, err = run(capsys, "batch", str(tmp_path / "nothing*.csv"), "-o", tmp_path)
    assert code == 3 and "no file matches" in err


def test_a_rerun_is_served_from_the_cache(capsys, logs, tmp_path):
    (logs / "broken.csv").unlink()
    out = tmp_path / "out"
    run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out, "--quiet")
    first = json.loads((out / "results.json").read_text())
    run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out, "--quiet")
    second = json.loads((out / "results.json").read_text())
    assert first["cached"] == 0 and second["cached"] == 1
    assert second["rows"] == first["rows"]  # timing: benchmarks/bench_batch.py


def test_trend_command_reads_batch_results(capsys, logs, tmp_path):
    (logs / "broken.csv").unlink()
    out = tmp_path / "out"
    run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out, "--quiet")
    code, text, _ = run(capsys, "trend", out / "results.json", "--plots", tmp_path / "fig")
    assert code == 0 and "karnopp_ls.Fc_neg" in text
    assert (tmp_path / "fig" / "trends.png").stat().st_size > 1000
    # the old --plot FILE still writes that file, with a one-line warning
    code, _, err = run(capsys, "trend", out / "results.json", "--plot", tmp_path / "t.png")
    assert code == 0 and "warning: --plot is deprecated; use --plots DIR" in err
    assert (tmp_path / "t.png").stat().st_size > 1000
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    code, _, err = run(capsys, "trend", bad)
    assert code == 2 and "results.json" in err and err.count("\n") == 1


def test_diagnose_adds_its_verdict_to_each_row(capsys, logs, tmp_path, monkeypatch):
    import functools

    import fricq.diagnose

    # the wiring is under test, not the diagnosis (tests/diagnose): 3 null replicates, in
    # this process (--jobs 1) so that the patched function is the one called
    monkeypatch.setattr(fricq.diagnose, "diagnose",
                        functools.partial(fricq.diagnose.diagnose, n_boot=3))
    (logs / "broken.csv").unlink()
    out = tmp_path / "out"
    code, _, _ = run(capsys, "batch", f"{logs}/*", "--rig", FIX / "rig.toml", "-o", out,
                     "--quiet", "--jobs", "1", "--diagnose", "--method", "karnopp_ls",
                     "--fail-if", 'diagnose.verdict == "no such verdict"')
    row = json.loads((out / "results.json").read_text())["rows"][0]
    assert row["diagnose.verdict"] in ("nothing_missing", "explained", "unexplained", "failed")
    assert code == 0
