"""fricq's own simulated logs in every format convert to the same recording as the CSV.

The bags carry JointState at 1 kHz and Float64 current at 500 Hz (every 2nd sample). The
current only changes on even samples, so the zero-order hold reproduces it exactly, and the
positions share the base time stamps: values must agree bit for bit. Time goes through
integer nanoseconds and back to float seconds near 1.7e9 s, where float64 resolves 0.24 us:
agreement within 1 us. The merged recording ends at the last current sample (no
extrapolation), one sample before the CSV.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fricq.io import parse_mapping, read_log, write_csv, write_parquet
from fricq.io._writers import BAG_MAPPING, write_bag, write_json_mcap

from .conftest import digest

MAP = parse_mapping(BAG_MAPPING)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    from .conftest import synthetic

    rec = synthetic()
    d = tmp_path_factory.mktemp("logs")
    write_csv(rec, d / "run.csv")
    paths = {
        "ros1": write_bag(rec, d / "run.bag", kind="ros1"),
        "db3": write_bag(rec, d / "run_db3", kind="db3"),
        "mcap": write_bag(rec, d / "run_mcap", kind="mcap"),
        "db3-file": d / "run_db3" / "run_db3.db3",
        "mcap-file": d / "run_mcap" / "run_mcap.mcap",
        "json-mcap": write_json_mcap(rec, d / "run_json.mcap"),
    }
    return rec, d / "run.csv", paths


@pytest.mark.parametrize("kind", ["ros1", "db3", "mcap", "db3-file", "mcap-file", "json-mcap"])
def test_every_format_converts_to_the_csv_recording(written, kind: str) -> None:
    truth, csv_path, paths = written
    ref = read_log(csv_path)
    before = digest(paths[kind])
    rec = read_log(paths[kind], MAP)
    n = rec.n_samples
    assert n == ref.n_samples - 1
    np.testing.assert_allclose(rec.t, ref.t[:n], rtol=0, atol=1e-6)
    for name in ("i", "x", "theta"):
        np.testing.assert_array_equal(getattr(rec, name), getattr(ref, name)[:n])
    assert rec.meta["time_base"] == "log"  # the current topic has no header: one clock for all
    assert digest(paths[kind]) == before


def test_parquet_round_trips_exactly(written, tmp_path: Path) -> None:
    truth, csv_path, _ = written
    write_parquet(truth, tmp_path / "run.parquet")
    back = read_log(tmp_path / "run.parquet")
    for name, v in truth.signals().items():
        np.testing.assert_array_equal(getattr(back, name), v)


def test_header_time_is_used_when_every_topic_has_a_stamp(written) -> None:
    truth, _, paths = written
    m = parse_mapping(
        {"signals": {"i": BAG_MAPPING["signals"]["x"], "x": BAG_MAPPING["signals"]["x"]}}
    )
    rec = read_log(paths["db3"], m)
    assert rec.meta["time_base"] == "header" and rec.n_samples == truth.n_samples


def test_a_recording_is_never_written_over_the_file_it_came_from(tmp_path: Path) -> None:
    import os

    from fricq.io import write_recording
    from fricq.outputs import OutputError

    from .conftest import digest, synthetic

    src = tmp_path / "run.csv"
    write_csv(synthetic(500), src)
    os.link(src, tmp_path / "link.csv")
    rec = read_log(src)
    before = digest(src)
    for target in (src, tmp_path / "link.csv"):
        with pytest.raises(OutputError, match="refusing to write over an input"):
            write_recording(rec, target)
    assert digest(src) == before
    out = tmp_path / "copy.csv"
    assert write_recording(rec, out) == "csv"
    again = read_log(out)
    np.testing.assert_array_equal(again.x, rec.x)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["copy.csv", "link.csv", "run.csv"]
