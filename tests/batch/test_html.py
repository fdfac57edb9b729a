import shutil
import subprocess
from pathlib import Path

import pytest

from fricq.cli import main

FIX = Path(__file__).parents[2] / "fixtures" / "limit_cycle"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _dom(page: Path, profile: Path) -> str:
    # the flags the machine's notes give for a closed network: no background connections
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={profile}", "--virtual-time-budget=5000",
           "--dump-dom", page.as_uri()]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs "
                    "Debian's chromium package)")
def test_html_report_loads_in_a_real_browser_and_its_figures_render(capsys, tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(FIX / "seed_rig_40s.csv.gz", logs / "run.csv.gz")
    (logs / "broken.csv").write_text("nonsense\n")
    page = tmp_path / "report.html"
    code = main(["batch", f"{logs}/*", "--rig", str(FIX / "rig.toml"), "-o",
                 str(tmp_path / "out"), "--html", str(page), "--quiet"])
    capsys.readouterr()
    assert code == 2
    dom = _dom(page, tmp_path / "profile")
    # the page's own script marks <body> once every image decoded with a non-zero size
    assert 'data-figures="ok"' in dom
    assert 'data-n-figures="4"' in dom  # three identify figures and the trend figure
    assert "broken.csv" in dom and "run.csv.gz" in dom
