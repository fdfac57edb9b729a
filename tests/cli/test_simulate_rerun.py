"""``fricq simulate`` over its own previous output: the output is not an input of the run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from click.testing import CliRunner

from fricq.cli import cli
from fricq.io import read_log


def test_simulate_twice_to_the_same_file(tmp_path: Path) -> None:
    out = tmp_path / "run.csv"
    args = ["simulate", "--duration", "0.5", "-o", str(out), "--quiet"]
    first = CliRunner().invoke(cli, args)
    assert first.exit_code == 0, first.output
    before = read_log(out)
    second = CliRunner().invoke(cli, ["simulate", "--duration", "1", "-o", str(out), "--quiet"])
    assert second.exit_code == 0, second.output
    after = read_log(out)
    # the second, longer run replaced the file; its first half is the first run
    assert (before.n_samples, after.n_samples) == (1000, 2000)
    assert np.array_equal(after.x[:1000], before.x)
