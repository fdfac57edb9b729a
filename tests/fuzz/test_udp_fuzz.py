"""What comes in over the network: random, truncated, corrupt and oversized datagrams.

The FRQ1 runner (through :class:`Frq1Driver`) and the fake driver must count every bad
datagram, never act on one, and keep serving the valid frames around them.
"""

from __future__ import annotations

import random
import socket
import threading
import time

import pytest

from fricq.rig import Rig
from fricq.rt import FakeCart, Frq1Driver, MemoryLink, RunConfig, VirtualClock, run
from fricq.rt import protocol as p
from fricq.rt.fake_driver import serve_udp

RIG = Rig()
P = int(round(RIG.controller.sample_time * 1e9))


def hostile(r: random.Random, valid: bytes) -> bytes:
    """One bad datagram: random bytes, a truncated or bit-flipped valid frame, or an
    oversized one (a valid frame with bytes after it)."""
    kind = r.randrange(5)
    if kind == 0:
        return r.randbytes(r.randrange(0, 3000))
    if kind == 1:
        return valid[: r.randrange(0, len(valid))]
    if kind == 2:
        b = bytearray(valid)
        b[r.randrange(len(b))] ^= 1 << r.randrange(8)
        return bytes(b)
    if kind == 3:
        return valid + r.randbytes(r.randrange(1, 1500))
    return r.randbytes(len(valid))  # the right length, nothing else right


class NoisyLink(MemoryLink):
    """A memory link that slips hostile datagrams in front of real answers."""

    def __init__(self, *args, rate: float, seed: int, **kw) -> None:
        super().__init__(*args, **kw)
        self.r = random.Random(seed)
        self.rate = rate
        self.injected = 0
        self.sample = b""

    def recv(self, until_ns: int) -> bytes | None:
        if self.sample and self.r.random() < self.rate:
            self.injected += 1
            return hostile(self.r, self.sample)
        frame = super().recv(until_ns)
        if frame is not None and frame[:4] == p.MAGIC_STATE:
            self.sample = frame
        return frame


def test_the_runner_counts_hostile_datagrams_and_completes_on_the_valid_ones():
    clock = VirtualClock()
    cart = FakeCart(RIG)
    link = NoisyLink(cart, clock, latency_ns=20_000, rate=0.3, seed=7)
    drv = Frq1Driver(link, clock=clock, read_budget_ns=int(0.4 * P), name="noisy")
    stats = run(RunConfig(driver="udp://memory", clock="virtual", duration_s=1.0),
                driver=drv, clock=clock)
    assert stats.stop_reason == "completed"
    assert link.injected > 300
    c = drv.counters
    # every hostile datagram is counted once, as corrupt, oversized or from another version
    assert c["corrupt"] + c["oversized"] + c["version"] == link.injected
    assert c["oversized"] > 0 and c["corrupt"] > 0
    assert stats.stale_ticks == 0  # no valid answer was lost behind the noise


@pytest.fixture
def served():
    """The fake driver on a loopback UDP port, in a thread; yields (port, result dict)."""
    cart = FakeCart(RIG)
    ready = threading.Event()
    out: dict = {}

    def on_ready(host: str, port: int) -> None:
        out["port"] = port
        ready.set()

    def serve() -> None:
        out["counters"] = serve_udp(cart, on_ready=on_ready, silence_exit_s=10.0,
                                    handle_signals=False)

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    assert ready.wait(10)
    yield out["port"], out, cart
    th.join(15)


def _answer(sock: socket.socket, timeout: float = 2.0) -> bytes | None:
    sock.settimeout(timeout)
    try:
        return sock.recv(4096)
    except TimeoutError:
        return None


def test_the_fake_driver_survives_hostile_datagrams_and_answers_every_valid_one(served):
    port, out, cart = served
    r = random.Random(11)
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    addr = ("127.0.0.1", port)
    seq = 1
    client.sendto(p.encode_command(p.MSG_HELLO, seq, time.monotonic_ns()), addr)
    info = _answer(client)
    assert info is not None and p.decode_info(info).seq_echo == seq
    sent_bad = answered = 0
    for _ in range(40):
        valid = p.encode_command(p.MSG_CMD, seq + 1, time.monotonic_ns(), 0.1)
        for _ in range(25):
            attacker.sendto(hostile(r, valid), addr)
            sent_bad += 1
        seq += 1
        client.sendto(p.encode_command(p.MSG_CMD, seq, time.monotonic_ns(), 0.1), addr)
        st = _answer(client)
        assert st is not None, "a valid command went unanswered among hostile datagrams"
        st_dec = p.decode_state(st)
        assert st_dec.seq_echo == seq and st_dec.status & p.CMD_NOT_APPLIED  # not armed
        answered += 1
    seq += 1
    client.sendto(p.encode_command(p.MSG_BYE, seq, time.monotonic_ns()), addr)
    assert _answer(client) is not None
    attacker.setblocking(False)
    with pytest.raises(BlockingIOError):
        attacker.recv(4096)  # nothing was ever answered to the attacker
    client.close()
    attacker.close()
    for _ in range(100):
        if "counters" in out:
            break
        time.sleep(0.1)
    c = out["counters"]
    # a flipped frame can by chance keep a valid CRC only with probability 2^-32
    assert c["bad_frames"] + c["oversized"] == sent_bad
    assert c["oversized"] > 0
    assert answered == 40 and c["applied"] == 0 and cart.i_applied == 0.0
