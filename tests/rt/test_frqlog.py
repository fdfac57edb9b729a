"""The tick log: written in blocks, read back, after a clean close and after a crash."""

import math
import os
import signal
import time

import numpy as np
import pytest

from fricq.errors import InputError
from fricq.io import detect_format, inspect_log, parse_mapping, read_log
from fricq.io.frqlog import FLAG_STALE, RECORD, read_ticks
from fricq.rt import RunConfig, run
from fricq.rt.ticklog import TickLogWriter

from .conftest import child


def row(k, flags=0, x=None):
    t = k * 500_000
    return (k, flags, 1, t, t + 10, t, 10, 2000, -1, k, k, k, -k, 1e-5 * k if x is None else x,
            0.001, 0.0, 0.0, 1.0, 0.5, 0.05, 0.05, math.nan)


def test_records_and_footer_read_back_exactly(tmp_path):
    w = TickLogWriter(tmp_path / "a.frqlog", {"note": "x"}, block_records=4)
    for k in range(10):
        w.append(*row(k))
    w.close({"stop_reason": "completed"})
    log = read_ticks(tmp_path / "a.frqlog")
    assert log.complete and log.footer["stop_reason"] == "completed"
    assert log.footer["records"] == 10 and log.header["note"] == "x"
    assert log.records.size == 10 and log.records["tick"].tolist() == list(range(10))
    assert log.records["x"][3] == 1e-5 * 3 and math.isnan(log.records["i_meas"][0])


def test_an_unclosed_log_reads_up_to_its_last_complete_record(tmp_path):
    path = tmp_path / "crash.frqlog"
    w = TickLogWriter(path, {}, block_records=4, threaded=False)
    for k in range(10):  # two full blocks written, two records still in memory
        w.append(*row(k))
    w.abandon()
    with path.open("ab") as fh:
        fh.write(b"\x01" * (RECORD.size // 2))  # a torn write
    log = read_ticks(path)
    assert not log.complete and log.records.size == 8
    assert log.trailing_bytes == RECORD.size // 2
    rec = read_log(path)
    assert rec.n_samples == 8 and "no footer" in rec.meta["notes"][0]


def test_the_ingest_layer_detects_reads_and_maps_a_tick_log(tmp_path):
    path = tmp_path / "run.log"  # detected by its header, not only by the suffix
    stats = run(RunConfig(duration_s=0.5, log_path=path))
    assert detect_format(path) == "frqlog"
    rec = read_log(path)
    assert rec.meta["format"] == "frqlog" and rec.meta["footer"]["stop_reason"] == "completed"
    assert rec.meta["truth"]["friction"]["Fc_pos"] == 5.0
    assert rec.n_samples == stats.ticks
    np.testing.assert_allclose(np.diff(rec.t), 5e-4, rtol=1e-9)
    applied = read_log(path, parse_mapping({"signals": {"i": "i_applied"}}))
    # a sample reports the current held over the period before it, in float32
    np.testing.assert_allclose(applied.i[1:], rec.i[:-1], atol=1e-6)
    inv = inspect_log(path)
    assert inv.format == "frqlog" and "i_cmd" in [c.name for c in inv.channels]


def test_stale_ticks_are_left_out_of_the_recording(tmp_path):
    path = tmp_path / "s.frqlog"
    w = TickLogWriter(path, {}, block_records=2)
    for k in range(6):
        w.append(*row(k, flags=FLAG_STALE if k == 3 else 0))
    w.close({})
    rec = read_log(path)
    assert rec.n_samples == 5 and 3 * 5e-4 not in rec.t.tolist()
    assert rec.meta["stale_ticks"] == 1


def test_not_a_tick_log_and_another_version_are_input_errors(tmp_path):
    bad = tmp_path / "bad.frqlog"
    bad.write_bytes(b"hello\n")
    with pytest.raises(InputError, match="not a fricq tick log"):
        read_ticks(bad)
    other = tmp_path / "v2.frqlog"
    other.write_bytes(b'{"frqlog": 2, "record_size": 8, "columns": []}\n')
    with pytest.raises(InputError, match="version 2"):
        read_ticks(other)


@pytest.mark.filterwarnings("ignore::fricq.errors.DataWarning")  # VM stalls leave gaps
def test_a_runner_killed_with_sigkill_leaves_a_log_readable_to_its_last_block(tmp_path):
    path = tmp_path / "killed.frqlog"
    with child(["run", "--clock", "wall", "--rate", "1000", "--duration", "60", "--quiet",
                "--max-misses", "100000", "--max-late-ratio", "1", "--sensor-timeout-ms",
                "100000", "-o", str(path)]) as c:
        end = time.monotonic() + 30
        while time.monotonic() < end and (not path.exists()
                                          or path.stat().st_size < 3 * 256 * RECORD.size):
            time.sleep(0.05)
        os.kill(c.proc.pid, signal.SIGKILL)
        c.proc.wait(5)
    log = read_ticks(path)
    assert not log.complete
    assert log.records.size >= 512 and log.records.size % 256 == 0  # whole blocks only
    assert np.all(np.diff(log.records["tick"]) == 1)
    assert read_log(path).n_samples > 500
