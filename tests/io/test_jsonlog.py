"""JSON logs of sample records (the Rhoban BAM recorder's format)."""

import json

import numpy as np
import pytest

from fricq.errors import InputError, RigError
from fricq.io import detect_format, inspect_log, parse_mapping, read_log

MAP = parse_mapping({"signals": {"t": "timestamp", "x": "position", "i": "load"}})


def _write(tmp_path, doc, name="run.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return path


def _entries(n=20):
    return [{"timestamp": 0.01 * k, "position": 0.1 * k, "load": k % 3 - 1,
             "torque_enable": k < 10} for k in range(n)]


def test_records_under_a_key_with_run_metadata(tmp_path):
    path = _write(tmp_path, {"kp": 400, "vin": 7.4, "trajectory": "sin_sin",
                             "entries": _entries()})
    assert detect_format(path) == "json"
    rec = read_log(path, MAP)
    assert rec.n_samples == 20
    np.testing.assert_allclose(rec.x, 0.1 * np.arange(20))
    np.testing.assert_allclose(rec.i, np.arange(20) % 3 - 1)
    assert rec.meta["run"] == {"kp": 400, "vin": 7.4, "trajectory": "sin_sin"}


def test_top_level_list_and_booleans(tmp_path):
    path = _write(tmp_path, _entries())
    m = parse_mapping({"signals": {"t": "timestamp", "x": "position", "i": "torque_enable"}})
    rec = read_log(path, m)
    np.testing.assert_array_equal(rec.i, (np.arange(20) < 10).astype(float))


def test_list_field_syntax_picks_one_of_several_lists(tmp_path):
    doc = {"a": _entries(), "b": [{"timestamp": 0.1 * k, "position": 5.0, "load": 0}
                                  for k in range(5)]}
    path = _write(tmp_path, doc)
    with pytest.raises(InputError, match="several lists"):
        read_log(path, MAP)
    m = parse_mapping({"signals": {"t": "b:timestamp", "x": "b:position", "i": "b:load"}})
    assert read_log(path, m).n_samples == 5


def test_the_register_wrap_option_reads_a_signed_register(tmp_path):
    entries = [{"timestamp": 0.01 * k, "position": 0.0, "load": v}
               for k, v in enumerate([0, 10, 65535, 65526, 32767, 32768])]
    path = _write(tmp_path, {"entries": entries})
    m = parse_mapping({"signals": {"t": "timestamp", "x": "position", "i": "load"},
                       "options": {"i_wrap": 65536, "i_scale": 0.5}})
    np.testing.assert_allclose(read_log(path, m).i, [0, 5, -0.5, -5, 16383.5, -16384])
    with pytest.raises(RigError, match="options.i_wrap"):
        parse_mapping({"options": {"i_wrap": 1.5}})


@pytest.mark.parametrize(("doc", "match"), [
    ('{"entries": [{"timestamp": 0.0', "not valid JSON"),
    ({"entries": []}, "no list of sample objects"),
    ({"entries": [{"timestamp": 0.0, "position": "far", "load": 0},
                  {"timestamp": 0.1, "position": 1, "load": 0}]}, "sample 0: field 'position'"),
    ({"entries": [{"timestamp": 0.0, "load": 0}, {"timestamp": 0.1, "load": 0}]},
     r"field 'position' \(for x\) missing"),
    ("[" * 100_000 + "]" * 100_000, "nested too deeply|no list"),
])
def test_bad_json_logs_give_one_line_errors(tmp_path, doc, match):
    path = _write(tmp_path, doc)
    with pytest.raises(InputError, match=match) as info:
        read_log(path, MAP)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_non_utf8_json(tmp_path):
    path = tmp_path / "run.json"
    path.write_bytes(b'{"entries": [{"t": "\xe9"}]}')
    with pytest.raises(InputError, match="not UTF-8"):
        read_log(path, MAP)


def test_inventory_lists_fields_and_run_settings(tmp_path):
    path = _write(tmp_path, {"kp": 200, "entries": _entries()})
    inv = inspect_log(path)
    names = [c.name for c in inv.channels]
    assert names == ["timestamp", "position", "load", "torque_enable"]
    assert inv.channels[0].rate == pytest.approx(100.0)
    assert "run: kp = 200" in inv.notes
