"""The fake driver: the simulated cart behind FRQ1, with a latching watchdog and faults.

:class:`FakeCart` is the driver side of the protocol, independent of any socket: it takes
a received frame and the time, and queues its answers with the time they are due. It is
the reference implementation for firmware authors (``docs/protocol.md``):

- **lock-step plant**: every applied CMD advances the simulated cart one period, then the
  encoders are latched and a STATE answers the CMD (``seq_echo`` = its ``seq``);
- **hold and clamp**: the last current is held between commands, clamped to ``i_max_hw``;
- **latching watchdog**: armed, with no valid CMD for ``wd_ms``, it sets 0 A,
  ``WD_TRIPPED | FAULT_LATCHED`` and disarms; then CMDs are not applied (status
  ``CMD_NOT_APPLIED``) until CLEAR_FAULT and ARM;
- **sequence**: a CMD whose ``seq`` is not above the last one is ignored (reordering,
  duplicates); HELLO starts a new session and is always accepted;
- **faults** (:class:`FaultConfig`, seeded, all off by default): dropped, delayed,
  duplicated and corrupted datagrams, frozen or invalid (NaN) sensors, a stall (no more
  answers), a latched fault. Scheduled faults count plant time since ARM.

:func:`serve_udp` runs it on a UDP socket (the ``fricq fake-driver`` process);
:class:`MemoryLink` connects a :class:`~fricq.rt.udp.Frq1Driver` to it in-process in
virtual time, for deterministic tests.
"""

from __future__ import annotations

import heapq
import math
import random
import select
import signal
import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from fricq.errors import UsageError
from fricq.rig import Rig
from fricq.rt import protocol as _p
from fricq.rt.clock import VirtualClock
from fricq.rt.safety import WATCHDOG_MS, WATCHDOG_RANGE_MS
from fricq.rt.sim import DEFAULT_I_MAX_HW, SimCart

__all__ = ["FakeCart", "FaultConfig", "MemoryLink", "serve_udp"]

#: Watchdog range the fake driver accepts [ms] (requests are clamped into it).
WD_RANGE_MS = WATCHDOG_RANGE_MS


@dataclass(frozen=True, slots=True)
class FaultConfig:
    """Seeded fault injection of the fake driver (all off by default).

    Attributes
    ----------
    seed : int
        Seed of the fault draws.
    drop_prob : float
        Probability that a datagram (either direction) is lost.
    delay_us, jitter_us : float
        Every answer is sent ``delay_us + U(0, jitter_us)`` late [us].
    dup_prob : float
        Probability that an answer is sent twice.
    corrupt_prob : float
        Probability that one byte of an answer is flipped (its CRC then fails).
    freeze_after_s : float or None
        From this plant time after ARM [s] the sampler sticks: every answer repeats the
        same sample (same ``drv_tick``, time and counts).
    nan_after_s : float or None
        From then on the encoders give no reading (:data:`~fricq.rt.protocol.INVALID_COUNT`).
    stall_after_s : float or None
        From then on no answer is sent (commands are still applied).
    fault_after_s : float or None
        Then a fault latches (``FAULT_LATCHED``, 0 A, disarmed).
    """

    seed: int = 0
    drop_prob: float = 0.0
    delay_us: float = 0.0
    jitter_us: float = 0.0
    dup_prob: float = 0.0
    corrupt_prob: float = 0.0
    freeze_after_s: float | None = None
    nan_after_s: float | None = None
    stall_after_s: float | None = None
    fault_after_s: float | None = None

    def check(self) -> FaultConfig:
        """Return self, or raise a :class:`UsageError` naming the bad knob (its option)."""
        def option(key: str) -> str:
            return "--" + key.removesuffix("_s").replace("_", "-")

        for key in ("drop_prob", "dup_prob", "corrupt_prob"):
            v = getattr(self, key)
            if not 0.0 <= v <= 1.0:
                msg = f"must be a probability in [0, 1], got {v!r}"
                raise UsageError(msg, key=option(key))
        for key in ("delay_us", "jitter_us", "freeze_after_s", "nan_after_s", "stall_after_s",
                    "fault_after_s"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v >= 0):
                msg = f"must be >= 0, got {v!r}"
                raise UsageError(msg, key=option(key))
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready knobs."""
        return asdict(self)


class FakeCart:
    """FRQ1 driver side around a :class:`~fricq.rt.sim.SimCart`.

    Parameters
    ----------
    rig : Rig
        The plant (``rig.friction`` is the friction truth).
    rate_hz : float, optional
        Plant rate (one period per CMD); default ``1 / rig.controller.sample_time``.
    wd_ms : int
        Default command watchdog [ms] (an ARM may request another, clamped to 5-1000).
    faults : FaultConfig
        Fault injection.
    x0 : sequence of 4 float, optional
        Initial plant state.
    i_max_hw : float, optional
        The driver's current clamp [A]; default the rig's limit, else 5 A.
    name : str
        Name in INFO (16 ASCII characters at most).
    on_event : callable, optional
        Called with each event dict (armed, watchdog, disarm, fault, ...): the driver's
        own view of the run.

    Attributes
    ----------
    events : list of dict
        Every event so far.
    counters : dict of str to int
        ``received``, ``applied``, ``answered`` and each fault's count.
    """

    def __init__(self, rig: Rig, *, rate_hz: float | None = None, wd_ms: int = WATCHDOG_MS,
                 faults: FaultConfig = FaultConfig(), x0: Sequence[float] | None = None,
                 i_max_hw: float | None = None, name: str = "fricq-fake",
                 on_event: Callable[[dict[str, Any]], None] | None = None) -> None:
        rate = rate_hz or 1.0 / rig.controller.sample_time
        self.period_ns = int(round(1e9 / rate))
        self.cart = SimCart(rig, period_s=self.period_ns / 1e9, x0=x0)
        lim = rig.controller.current_limit
        self.i_max_hw = float(i_max_hw or (lim if lim > 0 else DEFAULT_I_MAX_HW))
        self.wd_default_ms = self.wd_ms = min(max(int(wd_ms), WD_RANGE_MS[0]), WD_RANGE_MS[1])
        self.faults = faults.check()
        self.name = name
        self.on_event = on_event
        self.events: list[dict[str, Any]] = []
        self.counters = {"received": 0, "applied": 0, "answered": 0, "bad_frames": 0,
                         "ignored_seq": 0, "dropped": 0, "corrupted": 0, "duplicated": 0,
                         "not_applied": 0, "oversized": 0}
        self.armed = False
        self.latched = 0
        self.fault_code = _p.FAULT_NONE
        self.i_applied = 0.0
        self.saturated = False
        self.not_applied = False
        self.bye = False
        self._rng = random.Random(faults.seed)
        self._last_seq = 0
        self._last_cmd_ns = 0
        self._arm_tick = 0
        self._enc_zero = (0, 0)
        self._armed_once = False
        self._first_after_arm = False
        self._frozen: tuple[int, int, int, int] | None = None
        self._stalled = False
        self._queue: list[tuple[int, int, bytes]] = []
        self._n_queued = 0

    # -- events and time ---------------------------------------------------------------
    def _event(self, kind: str, now_ns: int, **fields: Any) -> None:
        ev = {"event": kind, "t_ns": now_ns, "tick": self.cart.tick, **fields}
        self.events.append(ev)
        if self.on_event is not None:
            self.on_event(ev)

    def run_time_s(self) -> float:
        """Plant time since ARM [s]."""
        return (self.cart.tick - self._arm_tick) * self.period_ns * 1e-9

    def _after(self, when: float | None) -> bool:
        return when is not None and self._armed_once and self.run_time_s() >= when

    def watchdog_deadline_ns(self) -> int | None:
        """When the watchdog trips unless a CMD comes [ns]; None while disarmed."""
        return self._last_cmd_ns + self.wd_ms * 1_000_000 if self.armed else None

    def poll(self, now_ns: int) -> None:
        """Run the watchdog and the scheduled fault at time `now_ns` [ns]."""
        deadline = self.watchdog_deadline_ns()
        if deadline is not None and now_ns > deadline:
            before = self.i_applied
            self._latch(_p.WD_TRIPPED | _p.FAULT_LATCHED, _p.FAULT_WATCHDOG)
            self._event("watchdog", now_ns, i_before=before, i_applied=self.i_applied,
                        silent_ms=(now_ns - self._last_cmd_ns) * 1e-6)
        if self.armed and self._after(self.faults.fault_after_s):
            self._latch(_p.FAULT_LATCHED, _p.FAULT_INJECTED)
            self._event("fault", now_ns, i_applied=self.i_applied)

    def _latch(self, bits: int, code: int) -> None:
        self.latched |= bits
        self.fault_code = code
        self.armed = False
        self.i_applied = 0.0

    # -- receiving ---------------------------------------------------------------------
    def receive(self, frame: bytes, now_ns: int) -> None:
        """Handle one datagram received at `now_ns` [ns]; answers are queued."""
        self.poll(now_ns)
        self.counters["received"] += 1
        if self.faults.drop_prob and self._rng.random() < self.faults.drop_prob:
            self.counters["dropped"] += 1
            return
        try:
            cmd = _p.decode_command(frame)
        except _p.FrameError as err:
            self.counters["bad_frames"] += 1
            if err.reason == "version":  # intact but foreign: say so, apply nothing
                seq = _p.COMMAND.unpack(frame)[4]
                self._answer(_p.REPLY | _p.MSG_CMD, seq, 0, now_ns,
                             extra=_p.BAD_FRAME | _p.CMD_NOT_APPLIED)
            return
        if cmd.msg == _p.MSG_HELLO:
            self._last_seq = cmd.seq
            self.bye = False
            self._queue_frame(now_ns, self._info(cmd, now_ns))
            return
        if cmd.seq <= self._last_seq:
            self.counters["ignored_seq"] += 1
            return
        self._last_seq = cmd.seq
        handler = {_p.MSG_CMD: self._on_cmd, _p.MSG_ARM: self._on_arm,
                   _p.MSG_DISARM: self._on_disarm, _p.MSG_CLEAR_FAULT: self._on_clear,
                   _p.MSG_BYE: self._on_bye}.get(cmd.msg)
        if handler is None:
            self.counters["bad_frames"] += 1
            return
        handler(cmd, now_ns)
        self._answer(_p.REPLY | cmd.msg, cmd.seq, cmd.t_host_ns, now_ns)

    def _on_cmd(self, cmd: _p.Command, now_ns: int) -> None:
        i = cmd.i_cmd
        self.not_applied = not self.armed or not math.isfinite(i)
        if self.not_applied:
            self.counters["not_applied"] += 1
            i = 0.0
        else:
            self._last_cmd_ns = now_ns
            self.counters["applied"] += 1
            if self._first_after_arm:
                self._first_after_arm = False
                self._event("first_command", now_ns, i_cmd=i)
        self.saturated = abs(i) > self.i_max_hw
        self.i_applied = min(max(i, -self.i_max_hw), self.i_max_hw)
        self.cart.step(self.i_applied)  # lock-step: one period per command

    def _on_arm(self, cmd: _p.Command, now_ns: int) -> None:
        if self.latched:
            self._event("arm_refused", now_ns, status=_p.status_names(self.latched))
            return
        if cmd.wd_ms:
            self.wd_ms = min(max(cmd.wd_ms, WD_RANGE_MS[0]), WD_RANGE_MS[1])
        if cmd.flags & _p.FLAG_ZERO_ENCODERS:
            self._enc_zero = self.cart.counts()
        self.armed = True
        self._last_cmd_ns = now_ns
        self._arm_tick = self.cart.tick
        self._armed_once = True
        self._first_after_arm = True
        self._frozen = None
        self._event("armed", now_ns, wd_ms=self.wd_ms)

    def _on_disarm(self, cmd: _p.Command, now_ns: int) -> None:
        before = self.i_applied
        self.armed = False
        self.i_applied = 0.0
        self._event("disarm", now_ns, i_before=before, i_applied=0.0)

    def _on_clear(self, cmd: _p.Command, now_ns: int) -> None:
        if not self.armed:
            self._event("clear_fault", now_ns, was=_p.status_names(self.latched))
            self.latched = 0
            self.fault_code = _p.FAULT_NONE

    def _on_bye(self, cmd: _p.Command, now_ns: int) -> None:
        if self.armed:
            self._on_disarm(cmd, now_ns)
        self.bye = True
        self._event("bye", now_ns, **self.counters)

    def shutdown(self, now_ns: int, reason: str) -> None:
        """End of service: zero current and disarm if armed, then an ``exit`` event."""
        if self.armed:
            self._on_disarm(_p.Command(_p.MSG_DISARM, 0, 0, 0, 0.0, 0), now_ns)
        self._event("exit", now_ns, reason=reason, **self.counters)

    # -- answering ---------------------------------------------------------------------
    def status(self) -> int:
        """Current status bits."""
        return (_p.SIMULATED | self.latched | self.cart.limit_bits()
                | (_p.ARMED if self.armed else 0)
                | (_p.I_SATURATED if self.saturated else 0)
                | (_p.CMD_NOT_APPLIED if self.not_applied else 0))

    def _reading(self) -> tuple[int, int, int, int]:
        """``(drv_tick, t_sample_ns, enc_cart, enc_pend)`` with the sensor faults."""
        if self._frozen is not None:
            return self._frozen
        ec, ep = self.cart.counts()
        ec, ep = ec - self._enc_zero[0], ep - self._enc_zero[1]
        ec = max(-(2**31) + 1, min(2**31 - 1, ec))
        ep = max(-(2**31) + 1, min(2**31 - 1, ep))
        reading = (self.cart.tick, self.cart.tick * self.period_ns, ec, ep)
        if self.armed and self._after(self.faults.freeze_after_s):
            self._frozen = reading
        if self._after(self.faults.nan_after_s):
            reading = (reading[0], reading[1], _p.INVALID_COUNT, _p.INVALID_COUNT)
        return reading

    def _info(self, cmd: _p.Command, now_ns: int) -> bytes:
        drv_tick, _, ec, ep = self._reading()
        xr, tr = self.cart.wire_resolution
        return _p.encode_info(_p.Info(
            status=self.status(), seq_echo=cmd.seq, drv_tick=drv_tick,
            t_host_echo_ns=cmd.t_host_ns, i_max_hw=self.i_max_hw,
            rate_hz=1e9 / self.period_ns, wd_ms=self.wd_ms, wd_min_ms=WD_RANGE_MS[0],
            wd_max_ms=WD_RANGE_MS[1], x_per_count=xr, theta_per_count=tr, theta_zero=0.0,
            name=self.name, enc_cart=ec, enc_pend=ep))

    def _answer(self, msg: int, seq: int, t_host_ns: int, now_ns: int, *,
                extra: int = 0) -> None:
        f = self.faults
        if self._after(f.stall_after_s):
            if not self._stalled:
                self._stalled = True
                self._event("stall", now_ns)
            return
        drv_tick, t_sample, ec, ep = self._reading()
        frame = _p.encode_state(msg, self.status() | extra, seq, drv_tick, t_host_ns,
                                t_sample, ec, ep, math.nan, self.i_applied, self.fault_code)
        self._queue_frame(now_ns, frame)

    def _queue_frame(self, now_ns: int, frame: bytes) -> None:
        f, rng = self.faults, self._rng
        if f.drop_prob and rng.random() < f.drop_prob:
            self.counters["dropped"] += 1
            return
        if f.corrupt_prob and rng.random() < f.corrupt_prob:
            k = rng.randrange(len(frame))
            frame = frame[:k] + bytes([frame[k] ^ 0xFF]) + frame[k + 1:]
            self.counters["corrupted"] += 1
        due = now_ns + int(1000 * (f.delay_us + (rng.uniform(0.0, f.jitter_us)
                                                 if f.jitter_us else 0.0)))
        copies = 2 if f.dup_prob and rng.random() < f.dup_prob else 1
        self.counters["duplicated"] += copies - 1
        for _ in range(copies):
            self._n_queued += 1
            heapq.heappush(self._queue, (due, self._n_queued, frame))
        self.counters["answered"] += 1

    def next_due_ns(self) -> int | None:
        """When the earliest queued answer is due [ns]; None when none is queued."""
        return self._queue[0][0] if self._queue else None

    def pop_due(self, until_ns: int) -> tuple[int, bytes] | None:
        """The earliest answer due by `until_ns` as ``(due_ns, frame)``, or None."""
        if self._queue and self._queue[0][0] <= until_ns:
            due, _, frame = heapq.heappop(self._queue)
            return due, frame
        return None


class MemoryLink:
    """In-process link to a :class:`FakeCart` in virtual time (a test transport).

    Sending hands the frame to the fake driver at the current virtual time; receiving
    returns its earliest answer due by the wait's end and moves the clock to when it was
    due, or moves the clock to the end of the wait when none is. So delays, drops and
    stalls cost virtual time exactly as they would cost real time.

    Parameters
    ----------
    cart : FakeCart
        The driver side.
    clock : VirtualClock
        The shared virtual clock.
    latency_ns : int
        One-way transport latency added to every datagram [ns].
    """

    def __init__(self, cart: FakeCart, clock: VirtualClock, *, latency_ns: int = 0) -> None:
        self.cart = cart
        self.clock = clock
        self.latency_ns = int(latency_ns)
        self.closed = False

    def send(self, frame: bytes) -> None:
        """Deliver `frame` to the fake driver."""
        self.cart.receive(frame, self.clock.now_ns() + self.latency_ns)

    def recv(self, until_ns: int) -> bytes | None:
        """The next answer due by `until_ns` [ns], advancing the virtual clock."""
        self.cart.poll(self.clock.now_ns())
        item = self.cart.pop_due(until_ns - self.latency_ns)
        if item is None:
            self.clock.advance_to(until_ns)
            return None
        self.clock.advance_to(item[0] + self.latency_ns)
        return item[1]

    def close(self) -> None:
        """Nothing to release."""
        self.closed = True


#: Receive buffer: larger than any frame, so an oversized datagram is seen (and counted)
#: as such instead of being cut to a frame's length.
_RECV_BYTES = 2048


def serve_udp(cart: FakeCart, host: str = "127.0.0.1", port: int = 0, *,
              on_ready: Callable[[str, int], None] | None = None,
              silence_exit_s: float = 60.0, exit_on_bye: bool = True,
              handle_signals: bool = True) -> dict[str, int]:
    """Serve `cart` on a UDP socket until BYE, SIGTERM/SIGINT or `silence_exit_s` of silence.

    Parameters
    ----------
    cart : FakeCart
        The driver side.
    host, port : str, int
        Address to bind; port 0 picks a free one (reported through `on_ready`).
    on_ready : callable, optional
        ``on_ready(host, port)`` once bound.
    silence_exit_s : float
        Exit after this long without a datagram [s]; 0 = never.
    exit_on_bye : bool
        Exit after answering BYE (False: serve the next session).
    handle_signals : bool
        Install SIGTERM/SIGINT handlers that end the loop (main thread only).

    Returns
    -------
    dict of str to int
        The cart's counters.
    """
    stop = {"signal": ""}

    def _stop(signum: int, _frame: Any) -> None:
        stop["signal"] = signal.Signals(signum).name

    previous = {}
    if handle_signals:
        for sig in (signal.SIGTERM, signal.SIGINT):
            previous[sig] = signal.signal(sig, _stop)
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
        sock.setblocking(False)
        if on_ready is not None:
            on_ready(host, sock.getsockname()[1])
        _serve(cart, sock, stop, silence_exit_s, exit_on_bye)
    finally:
        cart.shutdown(time.monotonic_ns(),
                      stop["signal"] or ("bye" if cart.bye else "silence"))
        sock.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return dict(cart.counters)


def _serve(cart: FakeCart, sock: socket.socket, stop: dict[str, str], silence_exit_s: float,
           exit_on_bye: bool) -> None:
    peer: Any = None
    last_rx = time.monotonic_ns()
    silence_ns = int(silence_exit_s * 1e9)
    while not stop["signal"]:
        now = time.monotonic_ns()
        cart.poll(now)
        while peer is not None and (item := cart.pop_due(now)) is not None:
            try:
                sock.sendto(item[1], peer)
            except OSError:
                pass  # the host went away; its loss is the watchdog's business
        if cart.bye and exit_on_bye and cart.next_due_ns() is None:
            return
        if silence_ns and now - last_rx > silence_ns:
            return
        wake = [now + 50_000_000]
        for t in (cart.next_due_ns(), cart.watchdog_deadline_ns()):
            if t is not None:
                wake.append(t + 1)
        timeout = max(0.0, (min(wake) - now) * 1e-9)
        ready, _, _ = select.select([sock], [], [], timeout)
        if not ready:
            continue
        while True:
            try:
                data, sender = sock.recvfrom(_RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            last_rx = time.monotonic_ns()
            if len(data) > _p.COMMAND.size:  # no FRQ1 command is longer: count, ignore
                cart.counters["received"] += 1
                cart.counters["oversized"] += 1
                continue
            bad = cart.counters["bad_frames"]
            cart.receive(data, last_rx)
            if cart.counters["bad_frames"] == bad:
                peer = sender  # answers go to whoever sent the last valid frame
