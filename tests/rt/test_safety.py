"""The safety supervisor alone: every rule trips, latches, names itself and zeroes."""

import math

import pytest

from fricq.errors import ExitCode, UsageError
from fricq.rt import DriverInfo, RunStats, SafetyLimits, SafetySupervisor, Sample
from fricq.rt import protocol as p

P = 500_000
OK = p.ARMED | p.SIMULATED


def supervisor(**limits):
    return SafetySupervisor(SafetyLimits(**limits), period_ns=P, i_limit=2.0)


def info(x=0.0, theta=0.01, status=p.SIMULATED, i_max_hw=5.0):
    state = Sample(0, x, theta, 0, 0, 0, 0, status, 0.0, math.nan)
    return DriverInfo("t", "sim", 0, i_max_hw, 2000.0, 0, 1e-5, 1e-3, True, False, state)


@pytest.mark.parametrize(("state", "reason"), [
    ((0.0, 0.31, 0.0, 0.0, OK), "angle_limit"),
    ((-0.34, 0.0, 0.0, 0.0, OK), "rail_limit"),
    ((0.30, 0.0, 1.0, 0.0, OK), "rail_limit"),          # stops 0.1 m later: beyond 0.33
    ((0.0, 0.0, 1.6, 0.0, OK), "velocity_limit"),
    ((0.0, 0.0, 0.0, -31.0, OK), "velocity_limit"),
    ((0.0, 0.0, 0.0, 0.0, OK | p.LIMIT_POS), "limit_switch"),
    ((0.0, 0.0, 0.0, 0.0, OK | p.WD_TRIPPED | p.FAULT_LATCHED), "driver_fault"),
    ((0.0, 0.0, 0.0, 0.0, p.SIMULATED), "driver_fault"),  # the driver disarmed itself
    ((math.nan, 0.0, 0.0, 0.0, OK), "nonfinite"),
    ((0.0, 0.0, math.inf, 0.0, OK), "nonfinite"),
])
def test_each_state_rule_trips_latches_and_forces_zero_current(state, reason):
    sup = supervisor()
    assert sup.state(0.0, 0.0, 0.0, 0.0, OK) is None
    assert sup.command(1.0) == (1.0, False)
    assert sup.state(*state) == reason
    assert sup.reason == reason and sup.detail
    assert sup.state(0.0, 0.0, 0.0, 0.0, OK) == reason  # latched: a good state later
    assert sup.command(1.0) == (0.0, False)
    assert RunStats(0, 0, 0.0, None, None, None, None, reason).exit_code == ExitCode.SAFETY_TRIP


def test_the_command_is_clamped_and_counted_and_nan_trips():
    sup = supervisor()
    assert sup.command(3.0) == (2.0, True)
    assert sup.command(-3.0) == (-2.0, True)
    assert sup.saturated_ticks == 2
    assert sup.command(math.nan) == (0.0, False)
    assert sup.reason == "nonfinite"


def test_consecutive_misses_trip_after_n_and_a_fresh_tick_resets_the_count():
    sup = supervisor(max_consecutive_misses=4, sensor_timeout_s=1.0)
    t = 0
    for _ in range(3):
        t += P
        assert sup.timing(t, False, 0) is None
    assert sup.timing(t + P, True, 0) is None and sup.consecutive == 0
    assert sup.timing(t + 2 * P, True, 2) is None  # two skipped slots count as misses
    assert sup.timing(t + 3 * P, False, 1) == "consecutive_misses"
    assert sup.max_consecutive == 4 and sup.stale_ticks == 4


def test_no_fresh_sample_for_the_timeout_trips_sensor_timeout():
    sup = supervisor(sensor_timeout_s=0.002, max_consecutive_misses=1000)
    assert sup.timing(0, True, 0) is None
    assert sup.timing(2_000_000, False, 0) is None
    assert sup.timing(2_000_001, False, 0) == "sensor_timeout"
    assert "2.0 ms" in sup.detail


def _late_ratio_run(every):
    # a 10-tick window, 30 % limit; one slot skipped before every `every`-th tick
    sup = supervisor(late_window_s=10 * P * 1e-9, max_late_ratio=0.3,
                     max_consecutive_misses=10_000, sensor_timeout_s=10.0)
    return sup, [sup.timing(k * P, True, 1 if k % every == 0 else 0) for k in range(1, 41)]


def test_late_ratio_below_the_limit_runs_on():
    _, reasons = _late_ratio_run(4)  # at most 3 of 13 slots in a window: 23 %
    assert all(r is None for r in reasons)


def test_late_ratio_over_the_limit_trips():
    sup, reasons = _late_ratio_run(2)  # 5 of 15 slots in a window: 33 %
    assert "late_ratio" in reasons
    assert "33.3 % of the slots" in sup.detail


@pytest.mark.parametrize(("kwargs", "text"), [
    ({"theta": 0.2}, "catch window"),
    ({"x": 0.2}, "start window"),
    ({"status": p.SIMULATED | p.FAULT_LATCHED | p.WD_TRIPPED}, "--clear-fault"),
    ({"x": math.nan}, "no reading"),
    ({"i_max_hw": 1.0}, "above the driver"),
])
def test_arming_is_refused_outside_the_windows_on_faults_and_limits(kwargs, text):
    sup = supervisor()
    assert sup.check_arm(info(**kwargs)) == "arm_refused"
    assert text in sup.detail


def test_arming_inside_the_windows_and_a_cleared_fault_is_allowed():
    assert supervisor().check_arm(info()) is None
    faulted = info(status=p.SIMULATED | p.FAULT_LATCHED)
    assert supervisor().check_arm(faulted, clear_fault=True) is None


def test_bad_limits_are_rejected_naming_the_key():
    with pytest.raises(UsageError, match="safety.theta_max"):
        SafetyLimits(theta_max=-1.0).check()
    with pytest.raises(UsageError, match="max_consecutive_misses"):
        SafetyLimits(max_consecutive_misses=0).check()
