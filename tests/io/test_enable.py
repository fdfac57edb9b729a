"""The optional ``enable`` signal: where the drive is switched on (a bool per sample)."""

import json
from pathlib import Path

import numpy as np
import pytest

from fricq.errors import InputError, RigError
from fricq.io import load_mapping, parse_mapping, read_log, write_csv

BAM = Path(__file__).resolve().parents[2] / "fixtures" / "realdata" / "bam"
LIFT_AND_DROP = BAM / "lift_and_drop" / "2026-01-15_10h28m17.json"
MAP = {"t": "timestamp", "x": "position", "i": "load", "enable": "torque_enable"}


def _json(tmp_path, values):
    entries = [{"timestamp": 0.01 * k, "position": 0.1 * k, "load": 1, "torque_enable": v}
               for k, v in enumerate(values)]
    path = tmp_path / "run.json"
    path.write_text(json.dumps({"entries": entries}))
    return path


def test_the_bam_lift_and_drop_log_switches_its_torque_off():
    rec = read_log(LIFT_AND_DROP, load_mapping(BAM / "map.toml"))
    assert rec.enable.dtype == np.bool_
    # counted in the file: 372 of its 1510 samples are torque_enable true, the first 372
    assert int(np.count_nonzero(rec.enable)) == 372
    assert rec.n_samples == 1510
    assert rec.disabled_fraction == pytest.approx(1138 / 1510)
    assert rec.enable[:372].all()
    assert rec.t[372] == pytest.approx(2.0, abs=0.01)
    # the PWM register reads 0 while the torque is off
    assert not rec.i[~rec.enable].any()
    # a driven run: always on
    other = read_log(BAM / "2026-01-15_10h29m37.json", load_mapping(BAM / "map.toml"))
    assert other.enable.all() and other.disabled_fraction == 0.0


def test_booleans_and_numbers_0_1_are_read_and_kept_by_slicing(tmp_path):
    m = parse_mapping({"signals": MAP})
    a = read_log(_json(tmp_path, [True, True, False, False, True]), m)
    b = read_log(_json(tmp_path, [1, 1, 0, 0.0, 1]), m)
    np.testing.assert_array_equal(a.enable, [True, True, False, False, True])
    np.testing.assert_array_equal(a.enable, b.enable)
    assert a.between(0.015, 1.0).enable.tolist() == [False, False, True]
    assert read_log(_json(tmp_path, [1] * 5), parse_mapping(
        {"signals": {k: v for k, v in MAP.items() if k != "enable"}})).enable is None


def test_a_written_log_reads_back_its_enable_column(tmp_path):
    rec = read_log(_json(tmp_path, [True, False, False, True]), parse_mapping({"signals": MAP}))
    write_csv(rec, tmp_path / "out.csv")
    back = read_log(tmp_path / "out.csv")
    np.testing.assert_array_equal(back.enable, rec.enable)


@pytest.mark.parametrize("bad", [2, 0.5, -1])
def test_other_values_are_refused_in_one_line(tmp_path, bad):
    path = _json(tmp_path, [1, 1, bad, 0, 1])
    with pytest.raises(InputError, match=r"'enable' must be a boolean or 0 / 1, sample 3") as e:
        read_log(path, parse_mapping({"signals": MAP}))
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("key", ["enable_scale", "enable_offset", "enable_sign", "enable_wrap"])
def test_a_switch_takes_no_scale_offset_or_register(key):
    with pytest.raises(RigError, match="unknown option"):
        parse_mapping({"signals": MAP, "options": {key: 2.0}})
    with pytest.raises(RigError, match="unknown unit"):
        parse_mapping({"signals": MAP, "units": {"enable": "A"}})
