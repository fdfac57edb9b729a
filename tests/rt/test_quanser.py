"""The Quanser HIL adapter against a stub ``quanser.hardware`` (the SDK is never here)."""

import sys
import types

import pytest

from fricq.errors import DriverError, UsageError
from fricq.rt import DRIVERS, RunConfig, driver_status, run


class HILError(Exception):
    def get_error_message(self):
        return "stub error"


class StubHIL:
    """Records every call; counts stay 0 (rod upright with theta_zero = 0)."""

    INFINITE = -1
    instances: list = []
    fail_next: dict = {}  # call name -> fail on its n-th call, for the next card opened

    def __init__(self):
        self.calls = []
        self.fail, StubHIL.fail_next = StubHIL.fail_next, {}
        self.expired = False
        StubHIL.instances.append(self)

    def __getattr__(self, name):
        def call(*args):
            self.calls.append((name, args))
            n_calls = sum(1 for c in self.calls if c[0] == name)
            if name in self.fail and n_calls >= self.fail[name]:
                raise HILError(name)
            if name == "task_read_encoder":
                return 1
            if name == "task_get_buffer_overflows":
                return 0
            if name == "watchdog_is_expired":
                return self.expired
            if name == "task_create_encoder_reader":
                return "task"
            return None
        return call


@pytest.fixture
def stub(monkeypatch):
    pkg = types.ModuleType("quanser")
    hw = types.ModuleType("quanser.hardware")
    hw.HIL, hw.HILError = StubHIL, HILError
    hw.Clock = types.SimpleNamespace(HARDWARE_CLOCK_0="HW0")
    pkg.hardware = hw
    monkeypatch.setitem(sys.modules, "quanser", pkg)
    monkeypatch.setitem(sys.modules, "quanser.hardware", hw)
    StubHIL.instances.clear()
    return StubHIL


def names(card):
    return [c[0] for c in card.calls]


def volts(card):
    return [c[1][2][0] for c in card.calls if c[0] == "write_analog"]


CONFIG = dict(driver="quanser", arm=True, duration_s=0.05,
              driver_options={"theta_zero": 0.0, "amp_gain": 2.0, "enable_channel": 3})


def test_without_the_vendor_package_the_driver_is_listed_unavailable(monkeypatch):
    monkeypatch.setitem(sys.modules, "quanser", None)
    monkeypatch.delitem(sys.modules, "quanser.hardware", raising=False)
    ok, reason = driver_status()["quanser"]
    assert not ok and "quanser.hardware does not import" in reason
    with pytest.raises(UsageError, match="unavailable"):
        run(RunConfig(driver="quanser", arm=True))


def test_with_the_package_it_opens_in_order_and_reloads_the_watchdog_each_tick(stub):
    assert DRIVERS["quanser"].available() == (True, "")
    stats = run(RunConfig(**CONFIG))
    assert stats.stop_reason == "completed"
    card = stub.instances[0]
    calls = names(card)
    assert calls[:8] == ["open", "write_analog", "set_encoder_counts", "read_encoder",
                         "watchdog_set_analog_expiration_state", "watchdog_start",
                         "task_create_encoder_reader", "task_start"]
    assert card.calls[0][1] == ("q8_usb", "0")
    assert card.calls[7][1][1:3] == ("HW0", 2000.0)  # the card's clock paces the loop
    reads = [k for k, n in enumerate(calls) if n == "task_read_encoder"]
    assert len(reads) == stats.ticks
    for k in reads:  # every sample: read, reload the watchdog, check for overflows
        assert calls[k + 1:k + 3] == ["watchdog_reload", "task_get_buffer_overflows"]
    assert calls[-6:] == ["write_analog", "watchdog_is_expired", "watchdog_stop", "task_stop",
                          "task_delete", "close"]
    assert volts(card)[-5:] == [0.0] * 5  # 3 zero ticks, disarm, close
    enable = [c[1][2][0] for c in card.calls if c[0] == "write_digital"]
    assert enable == [1, 0]  # amplifier on at arm, off at disarm


def test_a_hardware_driver_needs_arm_confirmation(stub):

    with pytest.raises(UsageError, match="--arm"):
        run(RunConfig(**{**CONFIG, "arm": False}))
    assert names(stub.instances[0])[-1] == "close"


def test_a_card_error_mid_run_stops_with_zero_volts(stub):
    stub.fail_next = {"task_read_encoder": 20}
    stats = run(RunConfig(**CONFIG))
    assert stats.stop_reason == "driver_error" and "task_read_encoder" in stats.detail
    card = stub.instances[0]
    assert volts(card)[-1] == 0.0 and names(card)[-1] == "close"


def test_a_failure_while_opening_still_writes_zero_volts_and_closes(stub):
    stub.fail_next = {"task_start": 1}
    with pytest.raises(DriverError, match="task_start"):
        run(RunConfig(**CONFIG))
    card = stub.instances[0]
    assert names(card)[-6:] == ["write_analog", "watchdog_is_expired", "watchdog_stop",
                                "task_stop", "task_delete", "close"]
    assert volts(card)[-1] == 0.0


def test_an_expired_card_watchdog_is_reported(stub):
    from fricq.rig import Rig
    from fricq.rt.quanser import QuanserDriver

    drv = QuanserDriver(Rig(), period_ns=500_000, theta_zero=0.0)
    drv.open()
    stub.instances[0].expired = True
    drv.close()
    assert any("expired" in n for n in drv.notes)
