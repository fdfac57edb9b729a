"""The real-time compensator runner: ``u = -K X + u_f`` on a cart driver, every tick, safely.

>>> from pathlib import Path
>>> from fricq.rt import RunConfig, run
>>> stats = run(RunConfig(driver="sim", compensator="cr", duration_s=30.0,
...                       log_path=Path("run.frqlog")))
>>> stats.stop_reason, stats.lateness_p99_s

Drivers (:data:`DRIVERS`): ``sim`` (the simulator's plant, lock-step virtual time or the
wall clock), ``udp://HOST:PORT`` (the FRQ1 protocol of ``docs/protocol.md``; ``fricq
fake-driver`` serves the simulated cart over it) and ``quanser`` (a HIL card, only where
the vendor's package imports). The loop, the safety supervisor and the tick log are
described in ``docs/realtime.md``; the log is an ingest format (:mod:`fricq.io.frqlog`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from fricq._lazy import lazy_exports

if TYPE_CHECKING:  # the names for type checkers; at run time they load on first use
    from fricq.rt.clock import Clock, MonotonicClock, VirtualClock
    from fricq.rt.driver import (
        DRIVERS,
        CartDriver,
        DriverInfo,
        DriverRequest,
        DriverSpec,
        Sample,
        driver_status,
        open_driver,
    )
    from fricq.rt.estimator import Estimator
    from fricq.rt.fake_driver import FakeCart, FaultConfig, MemoryLink, serve_udp
    from fricq.rt.rtsetup import RtSession, apply_rt, environment
    from fricq.rt.runner import RunConfig, run
    from fricq.rt.safety import TRIP_REASONS, SafetyLimits, SafetySupervisor
    from fricq.rt.scheduler import PeriodicScheduler
    from fricq.rt.sim import SimCart, SimDriver
    from fricq.rt.stats import CONTRACT_KEYS, Histogram, RunStats, Status
    from fricq.rt.ticklog import TickLogWriter
    from fricq.rt.udp import Frq1Driver, UdpTransport

__all__ = [
    "CONTRACT_KEYS",
    "DRIVERS",
    "TRIP_REASONS",
    "CartDriver",
    "Clock",
    "DriverInfo",
    "DriverRequest",
    "DriverSpec",
    "Estimator",
    "FakeCart",
    "FaultConfig",
    "Frq1Driver",
    "Histogram",
    "MemoryLink",
    "MonotonicClock",
    "PeriodicScheduler",
    "RtSession",
    "RunConfig",
    "RunStats",
    "Sample",
    "SafetyLimits",
    "SafetySupervisor",
    "SimCart",
    "SimDriver",
    "Status",
    "TickLogWriter",
    "UdpTransport",
    "VirtualClock",
    "apply_rt",
    "driver_status",
    "environment",
    "open_driver",
    "run",
    "serve_udp",
]

#: Where each public name lives: the package imports a submodule when a name of it is
#: first asked for (PEP 562), so ``fricq run --help`` and ``fricq.rt.safety`` do not
#: pay for the runner, the simulator and numba.
_EXPORTS = {
    "Clock": "clock",
    "MonotonicClock": "clock",
    "VirtualClock": "clock",
    "DRIVERS": "driver",
    "CartDriver": "driver",
    "DriverInfo": "driver",
    "DriverRequest": "driver",
    "DriverSpec": "driver",
    "Sample": "driver",
    "driver_status": "driver",
    "open_driver": "driver",
    "Estimator": "estimator",
    "FakeCart": "fake_driver",
    "FaultConfig": "fake_driver",
    "MemoryLink": "fake_driver",
    "serve_udp": "fake_driver",
    "RtSession": "rtsetup",
    "apply_rt": "rtsetup",
    "environment": "rtsetup",
    "RunConfig": "runner",
    "run": "runner",
    "TRIP_REASONS": "safety",
    "SafetyLimits": "safety",
    "SafetySupervisor": "safety",
    "PeriodicScheduler": "scheduler",
    "SimCart": "sim",
    "SimDriver": "sim",
    "CONTRACT_KEYS": "stats",
    "Histogram": "stats",
    "RunStats": "stats",
    "Status": "stats",
    "TickLogWriter": "ticklog",
    "Frq1Driver": "udp",
    "UdpTransport": "udp",
}


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, __all__)
