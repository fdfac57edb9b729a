"""Terminal summary of a real-time runner session (renders, computes nothing)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from fricq.report.text import format_optional

if TYPE_CHECKING:
    from fricq.rt.stats import RunStats

__all__ = ["format_runner_stats"]


def _ms(t: float | None) -> str:
    """A duration [s] in milliseconds, ``-`` when not measured."""
    return format_optional(t, ".3f", scale=1e3, unit="ms")


def _us(t: float | None) -> str:
    """A duration [s] in microseconds, ``-`` when not measured."""
    return format_optional(t, ".1f", scale=1e6, unit="us")


def format_runner_stats(stats: RunStats) -> str:
    """The summary printed at the end of a ``fricq run`` (or ``compensate --driver``).

    Parameters
    ----------
    stats : RunStats
        The session's statistics; durations [s], rate [Hz].

    Returns
    -------
    str
        Three to six lines, no trailing newline: ticks, rate [Hz], run and wall time [s]
        and the stop reason; wake-up lateness [ms] and missed ticks; per-tick compute time
        [us]; then, where present, the driver round trip [ms], the real-time tuning and the
        tick log.
    """
    lines = [f"run: {stats.ticks} ticks at {stats.rate_hz:g} Hz over {stats.duration_s:.2f} s "
             f"({stats.wall_s:.2f} s wall), stop: {stats.stop_reason}"
             + (f" ({stats.detail})" if stats.detail else ""),
             f"lateness p50 {_ms(stats.lateness_p50_s)}, p99 {_ms(stats.lateness_p99_s)}, max "
             f"{_ms(stats.lateness_max_s)}; late by more than a period: {stats.late_ticks} "
             f"({100 * stats.late_fraction:.2f} %); consecutive misses max "
             f"{stats.consecutive_miss_max}; stale {stats.stale_ticks}",
             f"tick compute p50 {_us(stats.compute_p50_s)}, p99 {_us(stats.compute_p99_s)}, max "
             f"{_us(stats.compute_max_s)}"]
    if stats.rtt_p50_s is not None:
        lines.append(f"driver round trip p50 {_ms(stats.rtt_p50_s)}, p99 {_ms(stats.rtt_p99_s)}"
                     f", max {_ms(stats.rtt_max_s)}")
    if stats.rt:
        applied = ", ".join(f"{k} ({v})" for k, v in stats.rt.get("applied", {}).items())
        refused = ", ".join(f"{k} ({v})" for k, v in stats.rt.get("refused", {}).items())
        lines.append(f"rt tuning applied: {applied or 'none'}; refused: {refused or 'none'}")
    if stats.log_path:
        lines.append(f"log: {stats.log_path} ({stats.log_records} records"
                     + (f", {stats.log_dropped} dropped" if stats.log_dropped else "") + ")")
    return "\n".join(lines)
