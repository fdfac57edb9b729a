"""The safety supervisor: limits, freshness, timing watchdog and the arming checks.

Every tick the runner hands it the sample (fresh or held), the slots skipped and the
driver status; the first violated rule *latches* a trip with its reason, and from then on
the runner commands 0 A and stops within :attr:`SafetyLimits.zero_ticks` ticks. Reasons
(the ``stop_reason`` of a tripped run, exit code 4):

=====================  ===================================================================
``angle_limit``        ``|theta| > theta_max`` (the rod is falling: stop before the stops)
``rail_limit``         ``|x| > x_soft``, or ``x`` plus the braking distance beyond it
``velocity_limit``     ``|xdot| > v_max`` or ``|thetadot| > omega_max``
``limit_switch``       the driver reports a closed limit switch
``driver_fault``       the driver reports a latched fault, watchdog trip or E-stop, or
                       disarmed itself
``nonfinite``          a sample or the command is NaN or inf
``sensor_timeout``     no fresh sample for ``sensor_timeout_s``
``consecutive_misses`` ``max_consecutive_misses`` slots in a row skipped or without a
                       fresh sample
``late_ratio``         more than ``max_late_ratio`` of the slots in the last
                       ``late_window_s`` were skipped
``driver_error``       the driver link failed (raised by the runner, not here)
=====================  ===================================================================
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from fricq.errors import UsageError
from fricq.rt import protocol as _p
from fricq.rt.driver import DriverInfo

__all__ = ["TRIP_REASONS", "WATCHDOG_MS", "WATCHDOG_RANGE_MS", "SafetyLimits",
           "SafetySupervisor"]

#: Command watchdog [ms] a runner requests at ARM and a driver keeps by default: with no
#: valid command for this long an armed driver zeroes the current and latches a fault.
WATCHDOG_MS = 20
#: Watchdog times [ms] an ARM may request (FRQ1, docs/protocol.md).
WATCHDOG_RANGE_MS = (5, 1000)

TRIP_REASONS = ("angle_limit", "rail_limit", "velocity_limit", "limit_switch", "driver_fault",
                "nonfinite", "sensor_timeout", "consecutive_misses", "late_ratio",
                "driver_error", "arm_refused")

_FAULT_BITS = _p.FAULT_LATCHED | _p.WD_TRIPPED | _p.ESTOP
_LIMIT_BITS = _p.LIMIT_NEG | _p.LIMIT_POS


@dataclass(frozen=True, slots=True)
class SafetyLimits:
    """Limits of the safety supervisor (REALTIME.md section 3; defaults for an IP02 cart).

    These defaults are the only ones: ``fricq run`` and ``fricq compensate --driver`` take
    their option defaults from ``SafetyLimits()``.

    Attributes
    ----------
    current_limit : float or None
        Command clamp [A]; None: the rig's ``controller.current_limit`` if set, else the
        driver's own limit. Never above the driver's limit (arming refuses).
    x_soft : float
        Rail soft limit ``|x|`` [m] (0.8 of half the IP02's 0.814 m usable travel).
    a_brake : float
        Braking deceleration [m/s^2] for the stopping-distance check
        ``x + v |v| / (2 a_brake)``; 0 disables it.
    theta_max : float
        Rod-angle kill ``|theta|`` [rad].
    v_max, omega_max : float
        Velocity kills [m/s], [rad/s].
    sensor_timeout_s : float
        Longest time without a fresh sample [s].
    max_consecutive_misses : int
        Slots in a row skipped or without a fresh sample before a stop.
    max_late_ratio : float
        Largest fraction of skipped slots in the last `late_window_s`.
    late_window_s : float
        Window of the late-ratio monitor [s].
    arm_theta, arm_x : float
        Arming windows ``|theta|`` [rad] and ``|x|`` [m] (the catch and start windows).
    zero_ticks : int
        Zero-current ticks sent after any stop, before DISARM.
    """

    current_limit: float | None = None
    x_soft: float = 0.33
    a_brake: float = 5.0
    theta_max: float = 0.3
    v_max: float = 1.5
    omega_max: float = 30.0
    sensor_timeout_s: float = 0.02
    max_consecutive_misses: int = 10
    max_late_ratio: float = 0.05
    late_window_s: float = 1.0
    arm_theta: float = 0.1
    arm_x: float = 0.1
    zero_ticks: int = 3

    def check(self) -> SafetyLimits:
        """Return self, or raise a :class:`UsageError` naming a bad limit."""
        for key, value in asdict(self).items():
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not (
                    math.isfinite(value) and value >= 0):
                msg = f"must be a finite number >= 0, got {value!r}"
                raise UsageError(msg,
                               key=f"safety.{key}")
        for key in ("x_soft", "theta_max", "v_max", "omega_max", "sensor_timeout_s",
                    "late_window_s"):
            if getattr(self, key) <= 0:
                msg = "must be > 0"
                raise UsageError(msg, key=f"safety.{key}")
        if self.max_consecutive_misses < 1:
            msg = "must be >= 1"
            raise UsageError(msg, key="safety.max_consecutive_misses")
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready limits."""
        return asdict(self)


class SafetySupervisor:
    """Latching supervisor of one run.

    Parameters
    ----------
    limits : SafetyLimits
        The limits.
    period_ns : int
        Tick period [ns] (sizes the late-ratio window).
    i_limit : float
        The resolved command clamp [A].

    Attributes
    ----------
    reason, detail : str or None
        The latched trip (None while none).
    consecutive, max_consecutive : int
        Current and longest run of missed slots.
    stale_ticks, saturated_ticks : int
        Ticks without a fresh sample; ticks whose command was clamped.
    """

    def __init__(self, limits: SafetyLimits, *, period_ns: int, i_limit: float) -> None:
        self.limits = limits
        self.i_limit = float(i_limit)
        self.reason: str | None = None
        self.detail: str | None = None
        self.consecutive = self.max_consecutive = 0
        self.stale_ticks = self.saturated_ticks = 0
        self._timeout_ns = int(limits.sensor_timeout_s * 1e9)
        self._last_fresh_ns: int | None = None
        self._window = max(1, int(round(limits.late_window_s * 1e9 / period_ns)))
        self._ring = [0] * self._window
        self._ring_sum = 0
        self._k = 0

    def check_arm(self, info: DriverInfo, *, clear_fault: bool = False) -> str | None:
        """Refuse to arm outside the windows, above the driver's limit or on a fault.

        Returns
        -------
        str or None
            ``arm_refused`` (latched, with :attr:`detail` saying why), or None.
        """
        lim = self.limits
        s = info.state
        if self.i_limit > info.i_max_hw + 1e-9:
            return self._trip("arm_refused", f"current limit {self.i_limit:g} A above the "
                              f"driver's {info.i_max_hw:g} A")
        if s is None:
            return None
        if s.status & _FAULT_BITS and not clear_fault:
            names = ", ".join(_p.status_names(s.status & _FAULT_BITS))
            return self._trip("arm_refused", f"driver fault latched ({names}); check the "
                              "rig, then run with --clear-fault")
        if not (math.isfinite(s.x) and math.isfinite(s.theta)):
            return self._trip("arm_refused", "the sensors give no reading")
        if abs(s.theta) > lim.arm_theta:
            return self._trip("arm_refused", f"|theta| = {abs(s.theta):.3g} rad outside the "
                              f"catch window {lim.arm_theta:g} rad")
        if abs(s.x) > lim.arm_x:
            return self._trip("arm_refused", f"|x| = {abs(s.x):.3g} m outside the start "
                              f"window {lim.arm_x:g} m")
        return None

    def _trip(self, reason: str, detail: str) -> str:
        self.reason, self.detail = reason, detail
        return reason

    def timing(self, now_ns: int, fresh: bool, skipped: int) -> str | None:
        """Account one tick's misses; return a trip reason or None (timing rules)."""
        lim = self.limits
        if fresh:
            self._last_fresh_ns = now_ns
        else:
            self.stale_ticks += 1
        if fresh and not skipped:
            self.consecutive = 0
        else:
            self.consecutive += skipped + (0 if fresh else 1)
            self.max_consecutive = max(self.max_consecutive, self.consecutive)
        k = self._k % self._window
        self._ring_sum += skipped - self._ring[k]
        self._ring[k] = skipped
        self._k += 1
        if self.reason is not None:
            return self.reason
        if self.consecutive >= lim.max_consecutive_misses:
            return self._trip("consecutive_misses", f"{self.consecutive} slots in a row "
                              "skipped or without a fresh sample")
        if self._last_fresh_ns is not None and now_ns - self._last_fresh_ns > self._timeout_ns:
            ms = (now_ns - self._last_fresh_ns) * 1e-6
            return self._trip("sensor_timeout", f"no fresh sample for {ms:.1f} ms")
        if self._k >= self._window:
            ratio = self._ring_sum / (self._window + self._ring_sum)
            if ratio > lim.max_late_ratio:
                return self._trip("late_ratio", f"{100 * ratio:.1f} % of the slots in the "
                                  f"last {lim.late_window_s:g} s skipped")
        return None

    def state(self, x: float, theta: float, xdot: float, thetadot: float,
              status: int) -> str | None:
        """Check the state and the driver status; return a trip reason or None."""
        if self.reason is not None:
            return self.reason
        lim = self.limits
        if not (math.isfinite(x) and math.isfinite(theta) and math.isfinite(xdot)
                and math.isfinite(thetadot)):
            return self._trip("nonfinite", f"state x={x}, theta={theta}, xdot={xdot}, "
                              f"thetadot={thetadot}")
        if status & _FAULT_BITS or not status & _p.ARMED:
            names = ", ".join(_p.status_names(status & _FAULT_BITS)) or "disarmed itself"
            return self._trip("driver_fault", f"driver reports {names}")
        if status & _LIMIT_BITS:
            return self._trip("limit_switch", ", ".join(_p.status_names(status & _LIMIT_BITS)))
        if abs(theta) > lim.theta_max:
            return self._trip("angle_limit", f"|theta| = {abs(theta):.3g} rad > "
                              f"{lim.theta_max:g} rad")
        stop = x + (xdot * abs(xdot) / (2.0 * lim.a_brake) if lim.a_brake > 0 else 0.0)
        if abs(x) > lim.x_soft or abs(stop) > lim.x_soft:
            return self._trip("rail_limit", f"x = {x:.3g} m (stopping at {stop:.3g} m), soft "
                              f"limit {lim.x_soft:g} m")
        if abs(xdot) > lim.v_max or abs(thetadot) > lim.omega_max:
            return self._trip("velocity_limit", f"xdot = {xdot:.3g} m/s, thetadot = "
                              f"{thetadot:.3g} rad/s")
        return None

    def command(self, i: float) -> tuple[float, bool]:
        """Clamp `i` [A] to the limit; ``(0, False)`` once tripped or when not finite."""
        if self.reason is not None:
            return 0.0, False
        if not math.isfinite(i):
            self._trip("nonfinite", f"command {i} A")
            return 0.0, False
        lim = self.i_limit
        if i > lim:
            self.saturated_ticks += 1
            return lim, True
        if i < -lim:
            self.saturated_ticks += 1
            return -lim, True
        return i, False

    def trip(self, reason: str, detail: str) -> None:
        """Latch `reason` from outside (``driver_error``); the first trip wins."""
        if self.reason is None:
            self._trip(reason, detail)
