"""The real-time loop: read the state, ``u = -K X + u_f``, write the current, every tick.

One tick (REALTIME.md section 4.3)::

    deadline = scheduler.wait()            # absolute grid; overruns skipped and counted
    sample = driver.read(deadline)         # None or a repeat: stale, the last one is held
    estimator.update(...)                  # velocities on the driver's sample times
    trip = supervisor.timing(...) or supervisor.state(...)
    u_c = -K X;  i = u_c / beta + compensator.step(...)
    i = supervisor.command(i)              # clamp; 0 once tripped
    driver.write(i); log.append(row)

Every way out -- the duration reached, a trip, SIGINT/SIGTERM, a driver error, any
exception -- goes through the same ending: ``zero_ticks`` ticks at 0 A, DISARM, close,
then the log footer. A trip latches; the run ends within ``zero_ticks + 1`` periods of
it. The process is not the last line of defence: every driver has its own watchdog.
"""

from __future__ import annotations

import gc
import math
import signal
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fricq import __version__
from fricq.compensate import Compensator, make_compensator
from fricq.errors import DriverError, RigError, UsageError
from fricq.io import frqlog as _f
from fricq.rig import FrictionParams, Rig
from fricq.rt.clock import Clock, MonotonicClock, VirtualClock
from fricq.rt.driver import CartDriver, DriverInfo, DriverRequest, open_driver, split_driver
from fricq.rt.estimator import Estimator
from fricq.rt.rtsetup import RtSession, apply_rt, environment
from fricq.rt.safety import WATCHDOG_MS, WATCHDOG_RANGE_MS, SafetyLimits, SafetySupervisor
from fricq.rt.scheduler import PeriodicScheduler
from fricq.rt.stats import Histogram, RunStats, Status
from fricq.rt.ticklog import TickLogWriter

__all__ = ["RunConfig", "run"]

_CLOCKS = ("auto", "virtual", "wall")


@dataclass(frozen=True, slots=True)
class RunConfig:
    """One runner session.

    Attributes
    ----------
    driver : str
        ``sim``, ``udp://HOST:PORT`` or ``quanser``.
    rig : Rig
        Gains ``K``, ``beta``, sensors; the plant of the ``sim`` driver.
    compensator : str
        A key of :data:`fricq.compensate.COMPENSATORS` (``none``: plain state feedback).
    model : FrictionParams or None
        The compensator's friction model; None: the rig's own friction.
    compensator_options : dict
        Keyword options of the compensator.
    rate_hz : float or None
        Tick rate [Hz]; None: ``1 / rig.controller.sample_time``.
    duration_s : float
        Run length [s] on the runner's clock.
    log_path : Path or None
        Tick log (``.frqlog``) to write.
    clock : {"auto", "virtual", "wall"}
        ``auto``: virtual (lock-step) for ``sim``, wall otherwise.
    x0 : tuple of 4 float or None
        Initial state of a simulated plant [m, rad, m/s, rad/s].
    limits : SafetyLimits
        Safety limits.
    rt : bool
        Apply the real-time tuning (:func:`fricq.rt.rtsetup.apply_rt`) for the loop.
    rt_priority : int
        ``SCHED_FIFO`` priority with `rt`.
    cpu : int or None
        Pin the loop to this CPU (with or without `rt`).
    spin_s : float or None
        Spin before each deadline [s]; None: ``min(100 us, period / 5)``.
    read_budget_s : float or None
        How long after a deadline a read may wait [s]; None: 40 % of the period.
    wd_ms : int
        Driver command watchdog to request [ms].
    clear_fault : bool
        Clear a latched driver fault before arming (an operator's decision).
    arm : bool
        Confirm arming a driver that is not simulated (hardware needs it).
    driver_options : dict
        Backend options (Quanser board, channels, amplifier gain).
    """

    driver: str = "sim"
    rig: Rig = field(default_factory=Rig)
    compensator: str = "none"
    model: FrictionParams | None = None
    compensator_options: dict[str, Any] = field(default_factory=dict)
    rate_hz: float | None = None
    duration_s: float = 30.0
    log_path: Path | None = None
    clock: str = "auto"
    x0: tuple[float, float, float, float] | None = None
    limits: SafetyLimits = field(default_factory=SafetyLimits)
    rt: bool = False
    rt_priority: int = 80
    cpu: int | None = None
    spin_s: float | None = None
    read_budget_s: float | None = None
    wd_ms: int = WATCHDOG_MS
    clear_fault: bool = False
    arm: bool = False
    driver_options: dict[str, Any] = field(default_factory=dict)

    @property
    def period_ns(self) -> int:
        """Tick period [ns]."""
        rate = self.rate_hz or 1.0 / self.rig.controller.sample_time
        return int(round(1e9 / rate))

    @property
    def virtual(self) -> bool:
        """True when the run is in lock-step virtual time."""
        if self.clock == "auto":
            return split_driver(self.driver)[0] == "sim"
        return self.clock == "virtual"

    def check(self) -> RunConfig:
        """Return self, or raise a :class:`UsageError` naming the bad setting (a
        :class:`RigError` for a rig without state feedback)."""
        if self.rig.controller.kind != "state_feedback":
            msg = ("the real-time runner drives a cart's state feedback u = -K X; this rig "
                   f"has none (rig kind {self.rig.kind})")
            raise RigError(msg, key="controller.kind", source=self.rig.source)
        if self.rate_hz is not None and not (math.isfinite(self.rate_hz)
                                             and 0 < self.rate_hz <= 100_000):
            msg = f"must be in (0, 100000] Hz, got {self.rate_hz!r}"
            raise UsageError(msg, key="--rate")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            msg = f"must be > 0 s, got {self.duration_s!r}"
            raise UsageError(msg, key="--duration")
        if self.clock not in _CLOCKS:
            msg = f"unknown clock {self.clock!r} (known: {', '.join(_CLOCKS)})"
            raise UsageError(msg,
                           key="--clock")
        if not 1 <= self.rt_priority <= 99:
            msg = f"must be 1-99, got {self.rt_priority!r}"
            raise UsageError(msg, key="--rt-priority")
        for key in ("spin_s", "read_budget_s"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v >= 0):
                msg = f"must be >= 0, got {v!r}"
                raise UsageError(msg, key=key)
        lo, hi = WATCHDOG_RANGE_MS
        if not lo <= self.wd_ms <= hi:
            msg = f"must be {lo}-{hi} ms, got {self.wd_ms!r}"
            raise UsageError(msg, key="--wd-ms")
        self.limits.check()
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings (the rig and model as tables)."""
        out = {k: getattr(self, k) for k in self.__dataclass_fields__}
        out["rig"] = self.rig.to_dict()
        out["model"] = self.model.to_dict() if self.model is not None else None
        out["limits"] = self.limits.to_dict()
        out["log_path"] = str(self.log_path) if self.log_path is not None else None
        return out


class _StopFlag:
    """SIGINT/SIGTERM set a flag the loop checks every tick (never an exception mid-write)."""

    def __init__(self) -> None:
        self.name = ""
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> _StopFlag:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum: int, _frame: Any) -> None:
        self.name = signal.Signals(signum).name.lower()

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _resolve_limit(cfg: RunConfig, info: DriverInfo) -> float:
    if cfg.limits.current_limit is not None:
        return cfg.limits.current_limit
    lim = cfg.rig.controller.current_limit
    return lim if lim > 0 else info.i_max_hw


def _check_driver(cfg: RunConfig, info: DriverInfo) -> str:
    """Return why the driver cannot run with this configuration ("" when it can)."""
    rate = 1e9 / cfg.period_ns
    if not info.paced and info.rate_hz > 0 and abs(info.rate_hz - rate) > 1e-3 * rate:
        return (f"the driver steps at {info.rate_hz:g} Hz, the runner would run at "
                f"{rate:g} Hz (set --rate {info.rate_hz:g})")
    if not info.simulated and not cfg.arm:
        return "the driver is not simulated: confirm with --arm (after a dry run in sim)"
    return ""


@dataclass
class _Loop:
    """The state of one run (kept together so the ending can always reach it)."""

    cfg: RunConfig
    drv: CartDriver
    clock: Clock
    comp: Compensator
    sched: PeriodicScheduler
    sup: SafetySupervisor | None = None
    log: TickLogWriter | None = None
    info: DriverInfo | None = None
    est: Estimator | None = None
    lateness: Histogram = field(default_factory=lambda: Histogram(1_000, 20_000))
    compute: Histogram = field(default_factory=lambda: Histogram(100, 20_000))
    rtt: Histogram = field(default_factory=lambda: Histogram(1_000, 20_000))
    held: Any = None
    last_drv: int | None = None
    last_ts: int = 0
    t0_sample: int | None = None
    i_cmd: float = 0.0
    tick: int = 0
    stop_reason: str = ""
    armed: bool = False
    gc_frozen: bool = False
    rt: RtSession | None = None
    shutdown_errors: list[str] = field(default_factory=list)

    def take(self, s: Any) -> bool:
        """Accept sample `s` if it is new; return whether it was fresh."""
        if s is None or (self.last_drv is not None and (
                s.drv_tick == self.last_drv or s.t_sample_ns <= self.last_ts)):
            return False
        self.last_drv, self.last_ts = s.drv_tick, s.t_sample_ns
        if self.t0_sample is None:
            self.t0_sample = s.t_sample_ns
        self.held = s
        assert self.est is not None
        self.est.update(s.t_sample_ns, s.x, s.theta)
        return True

    def record(self, flags: int, s: Any, fresh: bool, u_c: float, u_f: float,
               compute_ns: int) -> None:
        """Append this tick's row to the log."""
        if self.log is None:
            return
        sched, est, held = self.sched, self.est, self.held
        assert est is not None
        t0 = sched.t0_ns
        rtt = s.rtt_ns if fresh and s is not None and s.rtt_ns >= 0 else -1
        if held is None:
            status = ts = seq = drv = ec = ep = 0
            i_app = i_meas = math.nan
        else:
            status, ts = held.status & 0xFFFF, held.t_sample_ns - (self.t0_sample or 0)
            seq, drv = held.seq_echo & 0xFFFFFFFF, held.drv_tick & 0xFFFFFFFF
            ec, ep = _i32(held.enc_cart), _i32(held.enc_pend)
            i_app, i_meas = held.i_applied, held.i_meas
        self.log.append(self.tick & 0xFFFFFFFF, flags, status, sched.deadline_ns - t0,
                        sched.wake_ns - t0, ts, sched.lateness_ns, min(compute_ns, 2**31 - 1),
                        min(rtt, 2**31 - 1), seq, drv, ec, ep, est.x, est.theta, est.xdot,
                        est.thetadot, u_c, u_f, self.i_cmd, i_app, i_meas)


def _i32(v: int) -> int:
    return max(-(2**31), min(2**31 - 1, int(v)))


def _header(cfg: RunConfig, info: DriverInfo, comp: Compensator,
            i_limit: float) -> dict[str, Any]:
    rig = cfg.rig
    truth = info.details.get("truth")
    out: dict[str, Any] = {
        "fricq_version": __version__,
        "created_unix": time.time(),
        "rate_hz": 1e9 / cfg.period_ns,
        "period_ns": cfg.period_ns,
        "clock": "virtual" if cfg.virtual else "wall",
        "driver": info.to_dict(),
        "rig": rig.to_dict(),
        "controller": {"K": list(rig.controller.K), "beta": rig.mechanics.beta,
                       "current_limit": i_limit,
                       "velocity_filter_hz": rig.sensors.velocity_filter_hz},
        "compensator": comp.to_dict(),
        "model": (cfg.model or rig.friction).to_dict(),
        "limits": cfg.limits.to_dict(),
        "config": cfg.to_dict(),
        # the tuning is applied after the log (and its writer thread, which must not
        # inherit the loop's CPU) is open: its report is in the footer's stats
        "rt": "footer",
        "env": environment(),
        "flags": _f.FLAGS,
    }
    if truth is not None:
        out["truth"] = {"friction": truth, "driver": info.name}
    return out


def run(config: RunConfig, *, driver: CartDriver | None = None, clock: Clock | None = None,
        on_status: Callable[[Status], None] | None = None,
        status_interval_s: float = 0.5) -> RunStats:
    """Run the compensator on a cart driver until the duration, a trip or a signal.

    Parameters
    ----------
    config : RunConfig
        What to run, where, how long, and the limits.
    driver : CartDriver, optional
        A driver object instead of ``config.driver`` (tests: a fake driver link).
    clock : Clock, optional
        A clock instead of the configured one (tests: a scripted :class:`VirtualClock`).
    on_status : callable, optional
        Called with a :class:`~fricq.rt.stats.Status` every `status_interval_s` of wall
        time, from the loop thread (keep it short).
    status_interval_s : float
        Wall time between status calls [s].

    Returns
    -------
    RunStats
        Latency statistics and the stop reason; a safety stop is a result, not an
        exception (:meth:`RunStats.raise_for_trip` turns it into one).

    Raises
    ------
    DriverError
        If the driver cannot be opened or armed.
    UsageError
        On a bad setting or a driver/configuration mismatch.
    """
    cfg = config.check()
    rig = cfg.rig
    comp = make_compensator(cfg.compensator, cfg.model or rig.friction, rig.mechanics,
                            cfg.compensator_options)
    comp.step(0.0, 0.0, 0.0, 0.0, 0.0, 1e-3)  # load the compiled kernel before the loop
    comp.reset()
    period_ns = cfg.period_ns
    if clock is None:
        spin = cfg.spin_s if cfg.spin_s is not None else min(100e-6, 0.2 * period_ns * 1e-9)
        clock = VirtualClock() if cfg.virtual else MonotonicClock(int(spin * 1e9))
    if driver is None:
        budget = cfg.read_budget_s if cfg.read_budget_s is not None else 0.4 * period_ns * 1e-9
        driver = open_driver(cfg.driver, DriverRequest(
            target="", rig=rig, period_ns=period_ns, clock=clock, x0=cfg.x0, wd_ms=cfg.wd_ms,
            read_budget_ns=int(budget * 1e9), options=dict(cfg.driver_options)))
    loop = _Loop(cfg=cfg, drv=driver, clock=clock, comp=comp,
                 sched=PeriodicScheduler(clock, period_ns, paced=driver.paced))
    wall0 = time.perf_counter()
    with _StopFlag() as stop:
        try:
            _prepare(loop)
            if loop.stop_reason == "":
                _ticks(loop, stop, on_status, status_interval_s)
        except DriverError as err:
            if not loop.armed:
                raise
            assert loop.sup is not None
            loop.sup.trip("driver_error", err.message)
            loop.stop_reason = "driver_error"
        finally:
            _finish(loop)
    return _stats(loop, time.perf_counter() - wall0)


def _prepare(loop: _Loop) -> None:
    """Open, check, arm; open the log; apply the tuning. Sets stop_reason on refusal."""
    cfg, drv = loop.cfg, loop.drv
    info = loop.info = drv.open()
    problem = _check_driver(cfg, info)
    if problem:
        raise UsageError(problem, key="--driver")
    i_limit = _resolve_limit(cfg, info)
    loop.sup = SafetySupervisor(cfg.limits, period_ns=cfg.period_ns, i_limit=i_limit)
    loop.est = Estimator(cfg.rig.sensors.velocity_filter_hz)
    refused = loop.sup.check_arm(info, clear_fault=cfg.clear_fault)
    if refused is not None:
        loop.stop_reason = refused
    if cfg.log_path is not None:
        # lock-step runs outpace any writer thread (60 000 ticks a second); they are not
        # real time, so they write in the loop and lose nothing
        loop.log = TickLogWriter(cfg.log_path, _header(cfg, info, loop.comp, i_limit),
                                 threaded=not cfg.virtual)
    if loop.stop_reason:
        return
    if cfg.clear_fault and hasattr(drv, "clear_fault"):  # an optional driver capability
        drv.clear_fault()
    if cfg.rt:
        loop.rt = apply_rt(priority=cfg.rt_priority, cpu=cfg.cpu)
    elif cfg.cpu is not None:
        loop.rt = apply_rt(cpu=cfg.cpu, lock_memory=False, freeze_gc=False)
    if not cfg.virtual and not cfg.rt:
        # a full collection of the ~10^5 objects numpy, scipy and numba leave behind takes
        # 50-100 ms (measured: a 90 ms stall tripped the UDP watchdog); frozen, they are
        # never scanned again, and the loop itself makes no cycles
        gc.collect()
        gc.freeze()
        loop.gc_frozen = True
    drv.arm()
    loop.armed = True


def _ticks(loop: _Loop, stop: _StopFlag, on_status: Callable[[Status], None] | None,
           status_interval_s: float) -> None:
    """The hot loop (locals for speed; no allocation beyond the sample tuples)."""
    cfg, drv, clock, sched = loop.cfg, loop.drv, loop.clock, loop.sched
    sup, est, comp = loop.sup, loop.est, loop.comp
    assert sup is not None and est is not None
    K0, K1, K2, K3 = cfg.rig.controller.K
    beta = cfg.rig.mechanics.beta
    T = cfg.period_ns / 1e9
    n_ticks = max(1, int(round(cfg.duration_s * 1e9 / cfg.period_ns)))
    # CPU time of this thread: the work itself; a preemption shows as lateness instead
    perf = time.thread_time_ns
    lat_add, comp_add, rtt_add = loop.lateness.add, loop.compute.add, loop.rtt.add
    next_status = time.perf_counter() + status_interval_s
    status_ticks, status_t, status_late = 0, 0, 0
    sched.start()
    while True:
        if stop.name:
            loop.stop_reason = stop.name
            return
        deadline = sched.wait()
        s = drv.read(deadline)
        c0 = perf()
        fresh = loop.take(s)
        sup.timing(clock.now_ns(), fresh, sched.skipped)  # a trip latches in sup.reason
        held = loop.held
        if held is not None:
            sup.state(est.x, est.theta, est.xdot, est.thetadot, held.status)
        x, th, xd, thd = est.x, est.theta, est.xdot, est.thetadot
        u_c = -(K0 * x + K1 * th + K2 * xd + K3 * thd)
        i_f = comp.step(x, th, xd, thd, u_c, T) if held is not None else 0.0
        i, saturated = sup.command(u_c / beta + i_f if held is not None else 0.0)
        compute_ns = perf() - c0
        loop.i_cmd = i
        drv.write(i)
        flags = ((0 if fresh else _f.FLAG_STALE) | (_f.FLAG_LATE if sched.skipped else 0)
                 | (_f.FLAG_SATURATED if saturated else 0)
                 | (_f.FLAG_TRIPPED if sup.reason else 0))
        lat_add(sched.lateness_ns)
        if sched.lateness_ns > status_late:
            status_late = sched.lateness_ns
        comp_add(compute_ns)
        if fresh and s is not None and s.rtt_ns >= 0:
            rtt_add(s.rtt_ns)
        loop.record(flags, s, fresh, u_c, i_f * beta, compute_ns)
        loop.tick += 1
        if sup.reason is not None:
            loop.stop_reason = sup.reason
            return
        if loop.tick >= n_ticks:
            loop.stop_reason = "completed"
            return
        if on_status is not None and not loop.tick & 63 and time.perf_counter() >= next_status:
            now = clock.now_ns()
            dt = (now - status_t) * 1e-9 if status_t else 0.0
            on_status(Status(
                (now - sched.t0_ns) * 1e-9, loop.tick,
                (loop.tick - status_ticks) / dt if dt > 0 else 0.0,
                status_late * 1e-9, sched.skipped_total, sup.stale_ticks, x, th, i))
            status_ticks, status_t, status_late = loop.tick, now, 0
            next_status = time.perf_counter() + status_interval_s


def _zero_ticks(loop: _Loop) -> None:
    """The ending's zero-current ticks, on the grid, logged with FLAG_ZEROING."""
    assert loop.sup is not None
    for _ in range(loop.cfg.limits.zero_ticks):
        deadline = loop.sched.wait()
        s = loop.drv.read(deadline)
        fresh = loop.take(s)
        loop.sup.timing(loop.clock.now_ns(), fresh, loop.sched.skipped)
        loop.i_cmd = 0.0
        loop.drv.write(0.0)
        flags = _f.FLAG_ZEROING | (0 if fresh else _f.FLAG_STALE) | (
            _f.FLAG_TRIPPED if loop.sup.reason else 0)
        loop.record(flags, s, fresh, 0.0, 0.0, 0)
        loop.tick += 1


def _finish(loop: _Loop) -> None:
    """Zero, disarm, close, restore the tuning, close the log: on every path.

    Each step catches every exception: whatever broke the loop (a bug included) must not
    keep the current from being zeroed or the driver from being disarmed and closed. The
    original exception still propagates from :func:`run`.
    """
    errors = loop.shutdown_errors
    if loop.armed:
        try:
            _zero_ticks(loop)
        except Exception as err:  # noqa: BLE001 - see the docstring
            errors.append(f"zeroing: {type(err).__name__}: {err}")
            try:
                loop.drv.write(0.0)
            except Exception as err2:  # noqa: BLE001
                errors.append(f"zero command: {type(err2).__name__}: {err2}")
        try:
            loop.drv.disarm()
        except Exception as err:  # noqa: BLE001
            errors.append(f"disarm: {type(err).__name__}: {err}")
    try:
        loop.drv.close()
    except Exception as err:  # noqa: BLE001
        errors.append(f"close: {type(err).__name__}: {err}")
    if loop.rt is not None:
        loop.rt.restore()
    if loop.gc_frozen:
        gc.unfreeze()
    if not loop.stop_reason:
        loop.stop_reason = "error"
    if loop.log is not None:
        loop.log.close({"stop_reason": loop.stop_reason,
                        "detail": loop.sup.detail if loop.sup is not None else None,
                        "shutdown_errors": errors,
                        "stats": _stats(loop, 0.0).to_dict(),
                        "lateness_histogram_ns": loop.lateness.nonzero(),
                        "compute_histogram_ns": loop.compute.nonzero()})


def _driver_view(loop: _Loop) -> dict[str, Any]:
    out: dict[str, Any] = {"name": loop.info.name if loop.info else None,
                           "spec": loop.cfg.driver}
    counters = getattr(loop.drv, "counters", None)
    if isinstance(counters, Mapping):
        out["counters"] = dict(counters)
    return out


def _stats(loop: _Loop, wall_s: float) -> RunStats:
    sched, sup = loop.sched, loop.sup
    late = sched.skipped_total
    slots = loop.tick + late
    return RunStats(
        ticks=loop.tick, late_ticks=late, late_fraction=late / slots if slots else 0.0,
        lateness_p50_s=loop.lateness.quantile_s(0.5),
        lateness_p99_s=loop.lateness.quantile_s(0.99),
        lateness_max_s=loop.lateness.max_s(), compute_p99_s=loop.compute.quantile_s(0.99),
        stop_reason=loop.stop_reason or "error",
        detail=(sup.detail or "") if sup is not None else "",
        compute_p50_s=loop.compute.quantile_s(0.5), compute_max_s=loop.compute.max_s(),
        rtt_p50_s=loop.rtt.quantile_s(0.5), rtt_p99_s=loop.rtt.quantile_s(0.99),
        rtt_max_s=loop.rtt.max_s(),
        consecutive_miss_max=sup.max_consecutive if sup is not None else 0,
        stale_ticks=sup.stale_ticks if sup is not None else 0,
        saturated_ticks=sup.saturated_ticks if sup is not None else 0,
        rate_hz=1e9 / loop.cfg.period_ns,
        duration_s=(sched.wake_ns - sched.t0_ns) * 1e-9 if loop.tick else 0.0,
        wall_s=wall_s,
        log_path=str(loop.cfg.log_path) if loop.cfg.log_path is not None else None,
        log_records=loop.log.records if loop.log is not None else 0,
        log_dropped=loop.log.dropped if loop.log is not None else 0,
        driver=_driver_view(loop), rt=loop.rt.to_dict() if loop.rt is not None else {},
    )

