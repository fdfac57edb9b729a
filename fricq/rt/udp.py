"""The FRQ1 host side: a cart driver behind a datagram link (``udp://HOST:PORT``).

Lock-step exchange (docs/protocol.md): each :meth:`Frq1Driver.write` sends a CMD with the
next sequence number; the driver applies it, samples, and answers with a STATE frame
echoing the number. :meth:`Frq1Driver.read` takes the newest unconsumed answer, waiting at
most until the slot deadline plus the read budget; a missing answer makes the tick stale
(the runner holds the last sample, the driver holds the last current). Corrupt,
duplicated and out-of-date frames are counted and ignored.

The link is a :class:`Transport`: :class:`UdpTransport` on a socket (waits through
``select``, the only Python wait that honours sub-millisecond timeouts), or
:class:`fricq.rt.fake_driver.MemoryLink` to an in-process fake driver in virtual time.
"""

from __future__ import annotations

import math
import select
import socket
from typing import Any, Protocol

from fricq.errors import DriverError, UsageError
from fricq.rt import protocol as _p
from fricq.rt.clock import Clock
from fricq.rt.driver import DriverInfo, DriverRequest, Sample

__all__ = ["Frq1Driver", "Transport", "UdpTransport", "make_udp_driver", "parse_address"]


#: Receive buffer: larger than any frame, so an oversized datagram is seen whole (and
#: counted) instead of being cut to a frame's length.
_RECV_BYTES = 2048
_MAX_FRAME = max(_p.STATE.size, _p.INFO.size)


class Transport(Protocol):
    """A datagram link to one driver."""

    def send(self, frame: bytes) -> None:
        """Send one datagram (a lost one is not an error)."""

    def recv(self, until_ns: int) -> bytes | None:
        """One datagram, waiting until clock time `until_ns` [ns]; None if none came."""

    def close(self) -> None:
        """Release the link."""


def parse_address(text: str) -> tuple[str, int]:
    """``("127.0.0.1", 9000)`` from ``127.0.0.1:9000``.

    Raises
    ------
    UsageError
        If the port is missing or not a number in 0-65535.
    """
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or int(port) > 65535:
        msg = f"expected HOST:PORT, got {text!r}"
        raise UsageError(msg, key="--driver")
    return host.strip("[]"), int(port)


class UdpTransport:
    """A connected, non-blocking UDP socket.

    Parameters
    ----------
    host, port : str, int
        The driver's address.
    clock : Clock
        A wall clock (``CLOCK_MONOTONIC``): waits are real.
    """

    def __init__(self, host: str, port: int, clock: Clock) -> None:
        self.clock = clock
        self.address = (host, port)
        try:
            family = socket.AF_INET6 if ":" in host else socket.AF_INET
            self.sock = socket.socket(family, socket.SOCK_DGRAM)
            self.sock.setblocking(False)
            self.sock.connect(self.address)
        except OSError as err:
            msg = f"cannot open udp://{host}:{port} ({err})"
            raise DriverError(msg) from err

    def send(self, frame: bytes) -> None:
        """Send `frame`; a full socket buffer drops it (the driver's watchdog decides)."""
        try:
            self.sock.send(frame)
        except BlockingIOError:
            pass
        except OSError as err:
            msg = (f"udp://{self.address[0]}:{self.address[1]}: send failed "
                   f"({err.strerror or err})")
            raise DriverError(msg) from err

    def recv(self, until_ns: int) -> bytes | None:
        """Next datagram by `until_ns`, through ``select`` (sub-millisecond waits)."""
        sock, clock = self.sock, self.clock
        while True:
            try:
                return sock.recv(_RECV_BYTES)
            except BlockingIOError:
                pass
            except OSError as err:  # ECONNREFUSED: nobody listens at the port any more
                msg = (f"udp://{self.address[0]}:{self.address[1]}: "
                       f"{err.strerror or err}")
                raise DriverError(msg) from err
            remaining = until_ns - clock.now_ns()
            if remaining <= 0:
                return None
            select.select([sock], [], [], remaining * 1e-9)

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


class Frq1Driver:
    """Host side of FRQ1 over a :class:`Transport`.

    Parameters
    ----------
    transport : Transport
        The link.
    clock : Clock
        The runner's clock (host time stamps, waits).
    read_budget_ns : int
        How long after a slot deadline :meth:`read` waits for the answer [ns].
    wd_ms : int
        Command watchdog to request at ARM [ms].
    name : str
        Address for messages and the log.
    control_timeout_ns : int
        Wait per attempt for the answer to HELLO, ARM, DISARM, CLEAR_FAULT [ns].
    control_attempts : int
        Attempts of those exchanges.

    Attributes
    ----------
    counters : dict of str to int
        Frames rejected (``corrupt``, ``version``, ``stale`` = duplicate or out of date,
        ``foreign`` = an unexpected frame type) and ``sent``.
    """

    paced = False

    def __init__(self, transport: Transport, *, clock: Clock, read_budget_ns: int,
                 wd_ms: int = 20, name: str = "frq1", control_timeout_ns: int = 200_000_000,
                 control_attempts: int = 5) -> None:
        self.transport = transport
        self.clock = clock
        self.read_budget_ns = int(read_budget_ns)
        self.wd_ms = int(wd_ms)
        self.name = name
        self.control_timeout_ns = int(control_timeout_ns)
        self.control_attempts = int(control_attempts)
        self.counters = {"sent": 0, "corrupt": 0, "version": 0, "stale": 0, "foreign": 0,
                         "oversized": 0}
        self._seq = 0
        self._consumed = 0
        self._pending: Sample | None = None
        self.info: _p.Info | None = None
        self._xpc = self._tpc = 1.0
        self._th0 = 0.0
        self._closed = False
        self._version_error: _p.FrameError | None = None

    # -- frames ------------------------------------------------------------------------
    def _send(self, msg: int, i_cmd: float = 0.0, *, flags: int = 0, wd_ms: int = 0) -> int:
        self._seq += 1
        self.transport.send(_p.encode_command(msg, self._seq, self.clock.now_ns(), i_cmd,
                                              wd_ms=wd_ms, flags=flags))
        self.counters["sent"] += 1
        return self._seq

    def _decode(self, frame: bytes) -> _p.State | _p.Info | None:
        if len(frame) > _MAX_FRAME:  # no FRQ1 answer is longer: count it, never parse it
            self.counters["oversized"] += 1
            return None
        try:
            if frame[:4] == _p.MAGIC_INFO:
                return _p.decode_info(frame)
            return _p.decode_state(frame)
        except _p.FrameError as err:
            self.counters["version" if err.reason == "version" else "corrupt"] += 1
            if err.reason == "version":
                self._version_error = err
            return None

    def _sample(self, st: _p.State | _p.Info, now_ns: int) -> Sample:
        x = st.enc_cart * self._xpc if st.enc_cart != _p.INVALID_COUNT else math.nan
        if st.enc_pend != _p.INVALID_COUNT:
            th = st.enc_pend * self._tpc + self._th0
            th -= 2.0 * math.pi * math.ceil((th - math.pi) / (2.0 * math.pi))
        else:
            th = math.nan
        if isinstance(st, _p.Info):
            return Sample(0, x, th, st.enc_cart, st.enc_pend, st.drv_tick, st.seq_echo,
                          st.status, math.nan, math.nan, now_ns - st.t_host_echo_ns)
        return Sample(st.t_sample_ns, x, th, st.enc_cart, st.enc_pend, st.drv_tick,
                      st.seq_echo, st.status, st.i_applied, st.i_meas,
                      now_ns - st.t_host_echo_ns)

    def _control(self, kind: int, what: str, *, attempts: int | None = None,
                 timeout_ns: int | None = None, **kw: Any) -> _p.State | _p.Info:
        """Send control message `kind` until its answer comes (or raise)."""
        self._version_error = None
        attempts = attempts or self.control_attempts
        timeout_ns = timeout_ns or self.control_timeout_ns
        for _ in range(attempts):
            seq = self._send(kind, **kw)
            until = self.clock.now_ns() + timeout_ns
            while (frame := self.transport.recv(until)) is not None:
                st = self._decode(frame)
                if st is not None and st.seq_echo == seq:
                    self._consumed = seq
                    return st
            if self._version_error is not None:
                msg = (f"{self.name}: the driver speaks another protocol "
                       f"version ({self._version_error})")
                raise DriverError(msg)
        msg = (f"{self.name}: no answer to {what} after {attempts} attempts of "
               f"{timeout_ns * 1e-6:g} ms")
        raise DriverError(msg)

    # -- the driver interface -----------------------------------------------------------
    def open(self) -> DriverInfo:
        """HELLO: learn the driver's limits and resolutions, read the sensors once."""
        info = self._control(_p.MSG_HELLO, "HELLO")
        if not isinstance(info, _p.Info):
            msg = f"{self.name}: answered HELLO with a STATE frame"
            raise DriverError(msg)
        self.info = info
        self._xpc, self._tpc, self._th0 = info.x_per_count, info.theta_per_count, info.theta_zero
        return DriverInfo(
            name=info.name, kind="udp", protocol_version=_p.VERSION, i_max_hw=info.i_max_hw,
            rate_hz=info.rate_hz, wd_ms=info.wd_ms, x_per_count=info.x_per_count,
            theta_per_count=info.theta_per_count,
            simulated=bool(info.status & _p.SIMULATED), paced=False,
            state=self._sample(info, self.clock.now_ns()),
            details={"address": self.name, "wd_min_ms": info.wd_min_ms,
                     "wd_max_ms": info.wd_max_ms, "theta_zero": info.theta_zero})

    def clear_fault(self) -> None:
        """CLEAR_FAULT: unlatch a driver fault (the operator's decision)."""
        self._control(_p.MSG_CLEAR_FAULT, "CLEAR_FAULT")

    def arm(self) -> None:
        """ARM with the requested watchdog; the answer is the first sample."""
        st = self._control(_p.MSG_ARM, "ARM", wd_ms=self.wd_ms)
        if not st.status & _p.ARMED:
            names = ", ".join(_p.status_names(st.status)) or "none"
            msg = f"{self.name}: the driver refused to arm (status: {names})"
            raise DriverError(msg)
        self._pending = self._sample(st, self.clock.now_ns())

    def _collect(self, until_ns: int) -> _p.State | None:
        """The newest unconsumed STATE by `until_ns`; returns early on the last command's."""
        best: _p.State | None = None
        transport = self.transport
        while (frame := transport.recv(until_ns)) is not None:
            st = self._decode(frame)
            if st is None:
                continue
            if isinstance(st, _p.Info):
                self.counters["foreign"] += 1
                continue
            if st.seq_echo <= self._consumed or (best is not None
                                                  and st.seq_echo <= best.seq_echo):
                self.counters["stale"] += 1
                continue
            best = st
            if st.seq_echo == self._seq:
                break
        return best

    def _take(self, st: _p.State | None) -> None:
        if st is not None:
            self._consumed = st.seq_echo
            self._pending = self._sample(st, self.clock.now_ns())

    def read(self, deadline_ns: int) -> Sample | None:
        """The answer to the last command (normally already in), or the newest unconsumed
        one by the slot deadline plus the read budget; None when none came."""
        if self._pending is None or self._pending.seq_echo != self._seq:
            self._take(self._collect(deadline_ns + self.read_budget_ns))
        s, self._pending = self._pending, None
        return s

    def write(self, i_cmd: float) -> None:
        """CMD: current `i_cmd` [A]; then wait up to the read budget for the answer, so
        the round trip is measured when the answer arrives and the next read has it."""
        self._send(_p.MSG_CMD, i_cmd)
        if self._pending is None:
            self._take(self._collect(self.clock.now_ns() + self.read_budget_ns))

    def disarm(self) -> None:
        """DISARM (zero current, power off): two attempts of 50 ms, as the run is ending
        (a driver that does not answer has its own watchdog)."""
        self._control(_p.MSG_DISARM, "DISARM", attempts=2, timeout_ns=50_000_000)

    def close(self) -> None:
        """BYE (not waited for), then close the link."""
        if self._closed:
            return
        self._closed = True
        try:
            self._send(_p.MSG_BYE)
        except DriverError:
            pass  # the link is gone already; closing it is all that is left
        self.transport.close()


def make_udp_driver(request: DriverRequest) -> Frq1Driver:
    """Registry factory of ``udp://HOST:PORT``.

    Raises
    ------
    UsageError
        On a bad address, or a virtual clock (UDP waits are real).
    """
    if request.clock.virtual:
        msg = "the udp driver runs against the wall clock (use --clock wall)"
        raise UsageError(msg,
                       key="--clock")
    host, port = parse_address(request.target)
    return Frq1Driver(UdpTransport(host, port, request.clock), clock=request.clock,
                      read_budget_ns=request.read_budget_ns, wd_ms=request.wd_ms,
                      name=f"udp://{host}:{port}")
