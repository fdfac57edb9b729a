"""The cart-driver interface every backend implements, and the driver registry.

A driver is opened, armed, then read and written once per tick, then disarmed and closed
(the ros2_control hardware lifecycle: configure, activate, deactivate, cleanup)::

    info = drv.open()            # what it is, its limits, the state before arming
    drv.arm()                    # power stage on
    s = drv.read(deadline_ns)    # newest sample, or None if none came by the deadline
    drv.write(i_cmd)             # absolute current setpoint [A]; the driver clamps again
    drv.disarm(); drv.close()    # zero current, power stage off; release the link

``paced`` drivers block in :meth:`CartDriver.read` until the hardware samples, so the
hardware sets the rate (the Quanser task clock); the others are host-paced.
"""

from __future__ import annotations

import importlib
import urllib.parse
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple, Protocol

from fricq.errors import UsageError
from fricq.rig import Rig
from fricq.rt.clock import Clock

__all__ = [
    "DRIVERS",
    "CartDriver",
    "DriverInfo",
    "DriverRequest",
    "DriverSpec",
    "Sample",
    "driver_status",
    "open_driver",
    "split_driver",
]


class Sample(NamedTuple):
    """One sensor sample as a driver delivers it.

    Attributes
    ----------
    t_sample_ns : int
        Driver clock when the encoders were latched [ns] (any epoch, monotonic).
    x : float
        Cart position [m]; NaN when the sensor gave no reading.
    theta : float
        Rod angle [rad], 0 upright, in (-pi, pi]; NaN when the sensor gave no reading.
    enc_cart, enc_pend : int
        Raw encoder counts.
    drv_tick : int
        Driver sample counter; a sample is fresh when it advances.
    seq_echo : int
        Sequence number of the command this sample answers (0 if none).
    status : int
        Driver status bits (:data:`fricq.rt.protocol.STATUS_BITS`).
    i_applied, i_meas : float
        Current applied after the driver's clamp, and measured [A]; NaN when unknown.
    rtt_ns : int
        Round trip of the exchange [ns]; -1 when not measured.
    """

    t_sample_ns: int
    x: float
    theta: float
    enc_cart: int
    enc_pend: int
    drv_tick: int
    seq_echo: int
    status: int
    i_applied: float
    i_meas: float
    rtt_ns: int = -1


@dataclass(frozen=True, slots=True)
class DriverInfo:
    """What a driver reports when opened.

    Attributes
    ----------
    name : str
        Driver name (firmware or backend).
    kind : str
        Registry key (``sim``, ``udp``, ``quanser``).
    protocol_version : int
        FRQ1 version (0 for drivers that do not speak FRQ1).
    i_max_hw : float
        The driver's own current limit [A].
    rate_hz : float
        Nominal sample rate [Hz]; 0 when the host chooses.
    wd_ms : int
        Command watchdog [ms]; 0 when the driver has none.
    x_per_count : float
        Cart encoder resolution [m/count].
    theta_per_count : float
        Rod encoder resolution [rad/count].
    simulated : bool
        True for a simulated plant.
    paced : bool
        True when reads block until the hardware samples.
    state : Sample or None
        The sensors as read at open, before arming.
    details : dict
        Anything else worth logging (address, board, plant friction truth).
    """

    name: str
    kind: str
    protocol_version: int
    i_max_hw: float
    rate_hz: float
    wd_ms: int
    x_per_count: float
    theta_per_count: float
    simulated: bool
    paced: bool
    state: Sample | None = None
    details: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the state as a dict of its fields)."""
        out = asdict(self)
        out["state"] = self.state._asdict() if self.state is not None else None
        return out


class CartDriver(Protocol):
    """A cart driver backend (see the module docstring for the call order)."""

    #: True when :meth:`read` blocks until the hardware's next sample.
    paced: bool

    def open(self) -> DriverInfo:
        """Connect, identify the driver and read the sensors once (unarmed).

        Raises
        ------
        DriverError
            If the driver does not answer or speaks another protocol version.
        """

    def arm(self) -> None:
        """Switch the power stage on (after a fault only if the caller cleared it)."""

    def read(self, deadline_ns: int) -> Sample | None:
        """The newest sample, waiting at most until the driver's read budget after the
        slot `deadline_ns` [ns, runner clock]; None when no new sample came."""

    def write(self, i_cmd: float) -> None:
        """Command current `i_cmd` [A] (held by the driver until the next write)."""

    def disarm(self) -> None:
        """Command zero current and switch the power stage off."""

    def close(self) -> None:
        """Release the link (idempotent)."""


@dataclass(frozen=True, slots=True)
class DriverRequest:
    """Everything a driver factory may need.

    Attributes
    ----------
    target : str
        The part of ``--driver`` after the scheme (``127.0.0.1:9000`` for ``udp://``).
    rig : Rig
        The rig (the simulated plant, encoder resolutions, current limit).
    period_ns : int
        Runner tick period [ns].
    clock : Clock
        The runner's clock.
    x0 : tuple of 4 float or None
        Initial plant state of a simulated driver [m, rad, m/s, rad/s].
    wd_ms : int
        Command watchdog to request [ms].
    read_budget_ns : int
        How long after a slot deadline a read may wait [ns].
    options : dict
        Backend options (Quanser board, channels, amplifier gain).
    """

    target: str
    rig: Rig
    period_ns: int
    clock: Clock
    x0: tuple[float, float, float, float] | None = None
    wd_ms: int = 20
    read_budget_ns: int = 0
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class DriverSpec:
    """A registry entry: how to build a driver and whether it can load here.

    Attributes
    ----------
    name : str
        Scheme of ``--driver``.
    description : str
        One line for ``--help`` and the docs.
    factory : str
        ``module:function`` building the driver from a :class:`DriverRequest`.
    requires : str
        Module that must import for the driver to load (empty: none).
    """

    name: str
    description: str
    factory: str
    requires: str = ""

    def available(self) -> tuple[bool, str]:
        """``(True, "")``, or ``(False, reason)`` when the required package does not import."""
        if not self.requires:
            return True, ""
        try:
            importlib.import_module(self.requires)
        except ImportError as err:
            return False, f"{self.requires} does not import ({err})"
        return True, ""

    def build(self) -> Callable[[DriverRequest], CartDriver]:
        """The factory function."""
        module, _, func = self.factory.partition(":")
        return getattr(importlib.import_module(module), func)  # type: ignore[no-any-return]


#: Registered drivers by ``--driver`` scheme.
DRIVERS: dict[str, DriverSpec] = {
    "sim": DriverSpec("sim", "the simulated cart in-process (lock-step or wall clock)",
                      "fricq.rt.sim:make_sim_driver"),
    "udp": DriverSpec("udp", "FRQ1 over UDP, udp://HOST:PORT (docs/protocol.md)",
                      "fricq.rt.udp:make_udp_driver"),
    "quanser": DriverSpec("quanser", "Quanser HIL card through the vendor's quanser.hardware",
                          "fricq.rt.quanser:make_quanser_driver", requires="quanser.hardware"),
}


def driver_status() -> dict[str, tuple[bool, str]]:
    """Each registered driver: ``(available, reason when not)``."""
    return {name: spec.available() for name, spec in DRIVERS.items()}


def split_driver(text: str) -> tuple[str, str]:
    """``("udp", "127.0.0.1:9000")`` from ``udp://127.0.0.1:9000``; ``("sim", "")``."""
    if "://" in text:
        parsed = urllib.parse.urlsplit(text)
        return parsed.scheme, parsed.netloc + parsed.path
    return text, ""


def open_driver(text: str, request: DriverRequest) -> CartDriver:
    """Build the driver named by `text` (``sim``, ``udp://HOST:PORT``, ``quanser``).

    Parameters
    ----------
    text : str
        The ``--driver`` value.
    request : DriverRequest
        Rig, period, clock and options; its ``target`` is replaced by the part of `text`
        after the scheme.

    Raises
    ------
    UsageError
        On an unknown scheme, or a driver whose package does not import here (a missing
        optional dependency is a usage problem: exit code 3).
    """
    scheme, target = split_driver(text)
    spec = DRIVERS.get(scheme)
    if spec is None:
        msg = f"unknown driver {text!r} (known: sim, udp://HOST:PORT, quanser)"
        raise UsageError(msg, key="--driver")
    ok, reason = spec.available()
    if not ok:
        msg_0 = f"driver {scheme!r} is unavailable: {reason}"
        raise UsageError(msg_0, key="--driver")
    fields = {k: getattr(request, k) for k in request.__dataclass_fields__}
    fields["target"] = target
    return spec.build()(DriverRequest(**fields))
