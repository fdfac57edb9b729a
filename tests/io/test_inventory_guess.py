"""``fricq inspect``'s starting mapping on a real servo log (Rhoban BAM XL330, JSON):
the reference, the velocity and the drive's switch are guessed, the supply voltage is not
taken for the command."""

import tomllib
from pathlib import Path

import numpy as np

from fricq.io import inspect_log, read_log
from fricq.io.mapping import parse_mapping

BAM = Path(__file__).parents[2] / "fixtures" / "realdata" / "bam"


def test_a_servo_log_gets_its_reference_velocity_and_switch_but_not_its_supply():
    log = BAM / "lift_and_drop" / "2026-01-15_10h28m17.json"
    text = inspect_log(log).suggest_mapping()
    guessed = tomllib.loads(text)["signals"]
    assert guessed == {"t": "timestamp", "x": "position", "xdot": "speed",
                       "x_ref": "goal_position", "enable": "torque_enable"}
    # input_volts (the supply, 7.3 V) is not the command: i is left for the user to pick
    assert '# i = "?"' in text and "input_volts" not in guessed.values()
    # completed with the duty register (as the fixture's map.toml states it), it reads the
    # log the fixture's mapping reads
    fixture = tomllib.loads((BAM / "map.toml").read_text())
    mapping = {"signals": {**guessed, "i": "load"}, "units": fixture["units"],
               "options": fixture["options"]}
    rec, ref = read_log(log, parse_mapping(mapping)), read_log(log, BAM / "map.toml")
    for name in ("t", "i", "x", "xdot", "x_ref", "enable"):
        assert np.array_equal(getattr(rec, name), getattr(ref, name)), name


def test_a_target_current_is_the_command_not_the_position_reference():
    from fricq.io.inventory import Channel, LogInventory

    names = ("time", "target_current", "pos", "pos_setpoint", "supply_voltage")
    inv = LogInventory(path="log.csv", format="csv",
                       channels=tuple(Channel(name=n, type="float64", count=10)
                                      for n in names))
    assert inv.guess() == {"t": "time", "x_ref": "pos_setpoint", "i": "target_current",
                           "x": "pos"}
