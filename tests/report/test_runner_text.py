"""``fricq.report.runner_text``: the summary at the end of ``fricq run``."""

from fricq.report.runner_text import format_runner_stats
from fricq.rt.stats import RunStats

BASE = {"ticks": 4003, "late_ticks": 3, "late_fraction": 3 / 4006, "lateness_p50_s": 1.234e-5,
        "lateness_p99_s": 0.00051, "lateness_max_s": 0.0123, "compute_p99_s": 5.4e-6,
        "stop_reason": "completed", "rate_hz": 2000.0, "duration_s": 2.0, "wall_s": 0.04}


def test_a_plain_run_gets_three_lines_with_dashes_for_what_was_not_measured():
    text = format_runner_stats(RunStats(**BASE))
    assert text == (
        "run: 4003 ticks at 2000 Hz over 2.00 s (0.04 s wall), stop: completed\n"
        "lateness p50 0.012 ms, p99 0.510 ms, max 12.300 ms; late by more than a period: 3 "
        "(0.07 %); consecutive misses max 0; stale 0\n"
        "tick compute p50 -, p99 5.4 us, max -")


def test_round_trip_tuning_and_log_lines_appear_when_present():
    stats = RunStats(**{**BASE, "stop_reason": "theta_max", "detail": "theta 0.31 rad",
                        "rtt_p50_s": 1.1e-4, "rtt_p99_s": 3.3e-4, "rtt_max_s": None,
                        "rt": {"applied": {"mlockall": "ok"}, "refused": {}},
                        "log_path": "a.frqlog", "log_records": 10, "log_dropped": 2})
    lines = format_runner_stats(stats).split("\n")
    assert lines[0].endswith("stop: theta_max (theta 0.31 rad)")
    assert lines[3:] == ["driver round trip p50 0.110 ms, p99 0.330 ms, max -",
                         "rt tuning applied: mlockall (ok); refused: none",
                         "log: a.frqlog (10 records, 2 dropped)"]
