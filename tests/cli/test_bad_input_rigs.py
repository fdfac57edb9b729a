"""Bad input on the real rig kinds (a plain axis, EMPS; a current-driven rotary joint,
DFKI; a PWM-driven servo, BAM), through the commands: one ``error:`` line naming the
problem, exit code 2, the input files unchanged. Each case was a defect found by corrupting
copies of the committed fixtures (``fixtures/realdata``, see its ATTRIBUTION.md;
docs/ingest.md, "Bad input on the real rig kinds, measured"): a traceback-class
``internal error``, exit code 0 on a useless log, or a rig silently completed with the seed
cart's numbers."""

import hashlib
import json
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.io
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.errors import RigError
from fricq.rig import rig_from_dict
from tests._cli import run_cli as run

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
DFKI_CSV = FIX / "dfki" / "sysid_data_measured.csv"
BAM_JSON = FIX / "bam" / "2026-01-15_10h29m37.json"


def _digest(*paths: Path) -> list[str]:
    return [hashlib.sha256(p.read_bytes()).hexdigest() for p in paths]


def _refused(capsys, *args) -> str:
    """Run ``fricq ARGS``; assert exit code 2, one ``error:`` line and no traceback, and
    that no file argument changed; return the message."""
    files = [Path(a) for a in args if Path(str(a)).is_file()]
    before = _digest(*files)
    code, _, err = run(capsys, *args)
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning:")]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "internal error" not in err and "Traceback" not in err
    assert _digest(*files) == before
    return lines[0]


def _rig_without(name: str, tmp_path: Path, drop: tuple[str, str | None]) -> Path:
    """The fixture rig of `name` with key ``table.key`` (or the whole table) removed."""
    data = tomllib.loads((FIX / name / "rig.toml").read_text())
    table, key = drop
    if key is None:
        del data[table]
    else:
        del data[table][key]
    lines = []
    for tab, values in data.items():
        lines.append(f"[{tab}]")
        lines.extend(f"{k} = {json.dumps(v)}" for k, v in values.items())
    path = tmp_path / f"{name}_rig.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


# --- rig files --------------------------------------------------------------------------

@pytest.mark.parametrize(("name", "drop", "key"), [
    ("emps", ("rig", "M"), "rig.M"),  # was the seed cart's 3.22 kg on a 95 kg axis
    ("emps", ("rig", "beta"), "rig.beta"),  # was the cart's 32.4 N/A for 35.2 N/V
    ("dfki", ("rig", "beta"), "rig.beta"),  # was 32.4 N m/A for a torque log (beta = 1)
    ("bam", ("actuator", None), "rig.beta"),  # a PWM servo read as a 32.4 N m/A drive
])
def test_a_real_rig_missing_a_number_the_seed_cart_would_fill_is_refused(
        capsys, tmp_path, name, drop, key):
    rig = _rig_without(name, tmp_path, drop)
    assert key in _refused(capsys, "rig", "show", "--rig", rig)
    mapping = FIX / name / "map.toml"
    log = {"emps": EMPS_MAT, "dfki": DFKI_CSV, "bam": BAM_JSON}[name]
    assert key in _refused(capsys, "identify", log, "--map", mapping, "--rig", rig)


@pytest.mark.parametrize("text", ["", "# every line commented out\n"])
def test_an_empty_rig_file_is_refused_not_read_as_the_seed_cart(capsys, tmp_path, text):
    # before: identify and batch ran the EMPS log as the seed cart (exit 0)
    rig = tmp_path / "rig.toml"
    rig.write_text(text)
    msg = _refused(capsys, "identify", EMPS_MAT, "--map", FIX / "emps" / "map.toml",
                   "--rig", rig)
    assert "rig.toml: rig file holds no table" in msg


_STATED = {name: tomllib.loads((FIX / name / "rig.toml").read_text())
           for name in ("emps", "dfki", "bam")}


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(sorted(_STATED)), st.data())
def test_dropping_keys_of_a_real_rig_never_yields_the_seed_cart_s_numbers(name, data):
    """Any keys of a real rig file dropped (its kind kept): a one-line RigError, or a rig
    whose mass (axis), inertia (joint) and drive constant are the file's own."""
    full = _STATED[name]
    keys = [(t, k) for t, v in full.items() for k in v if (t, k) != ("rig", "kind")]
    dropped = data.draw(st.sets(st.sampled_from(keys)))
    tables = {t: {k: v for k, v in vals.items() if (t, k) not in dropped}
              for t, vals in full.items()}
    try:
        rig = rig_from_dict(tables, source="r.toml")
    except RigError as err:
        assert "\n" not in str(err) and str(err).startswith("r.toml: ")
        return
    mech, given_rig = rig.mechanics, full["rig"]
    if mech.kind == "axis":
        assert mech.M == given_rig["M"]
    if mech.kind == "rotary":
        assert mech.J == given_rig["J"]
    if rig.actuator.kind == "current":
        assert mech.beta == given_rig["beta"]
    else:
        assert rig.actuator.kt == full["actuator"]["kt"]


# --- logs -------------------------------------------------------------------------------

def _still(name: str, tmp_path: Path) -> Path:
    """A copy of the fixture log of `name` in which nothing moves (position constant)."""
    if name == "emps":
        data = {k: v for k, v in scipy.io.loadmat(EMPS_MAT).items() if not k.startswith("__")}
        data["qm"] = np.full_like(data["qm"], 0.1)
        data["qg"] = np.full_like(data["qg"], 0.1)
        path = tmp_path / "still.mat"
        scipy.io.savemat(path, data)
    elif name == "dfki":
        frame = pd.read_csv(DFKI_CSV)
        frame["position"], frame["velocity"] = 0.1, 0.0
        path = tmp_path / "still.csv"
        frame.to_csv(path, index=False)
    else:
        doc = json.loads(BAM_JSON.read_text())
        for e in doc["entries"]:
            e["position"], e["speed"], e["goal_position"] = 0.1, 0.0, 0.1
        path = tmp_path / "still.json"
        path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("name", ["emps", "dfki", "bam"])
def test_identify_on_a_log_without_motion_fails_naming_each_method_s_reason(
        capsys, tmp_path, name):
    # before: every parameter "undetermined" and exit code 0 (batch keeps its report)
    log = _still(name, tmp_path)
    msg = _refused(capsys, "identify", log, "--map", FIX / name / "map.toml", "--rig",
                   FIX / name / "rig.toml")
    assert f"{log.name}: no method identified friction in this log (" in msg
    assert "karnopp_ls: " in msg and "never moves" in msg


def test_identify_json_of_a_log_with_a_gap_is_written(capsys, tmp_path):
    # a 50 s gap made the static-friction search return a numpy bool: "internal error:
    # TypeError: Object of type bool is not JSON serializable"
    frame = pd.read_csv(DFKI_CSV)
    frame.loc[len(frame) // 2:, "time"] += 50.0
    log = tmp_path / "gap.csv"
    frame.to_csv(log, index=False)
    out = tmp_path / "id.json"
    code, _, err = run(capsys, "identify", log, "--map", FIX / "dfki" / "map.toml",
                       "--rig", FIX / "dfki" / "rig.toml", "--json", out)
    assert code == 0, err
    assert "gap(s) in the samples, longest 50" in err
    search = json.loads(out.read_text())["methods"]["karnopp_ls"]["Fs_search"]
    assert isinstance(search["Fs_neg_supported"], bool)


def test_diagnose_on_an_axis_log_in_the_wrong_unit_reports_instead_of_crashing(
        capsys, tmp_path):
    # position and reference x1000 (mm mapped as m): the detection-limit scan overflowed a
    # float power, "internal error: OverflowError"; now the baseline is reported implausible
    data = {k: v for k, v in scipy.io.loadmat(EMPS_MAT).items() if not k.startswith("__")}
    data["qm"], data["qg"] = data["qm"] * 1000, data["qg"] * 1000
    log = tmp_path / "mm.mat"
    scipy.io.savemat(log, data)
    code, out, err = run(capsys, "diagnose", log, "--map", FIX / "emps" / "map.toml",
                         "--rig", FIX / "emps" / "rig.toml", "--boot", "0")
    assert code == 0, err
    assert "internal error" not in err and "warning: invalid value" not in err
    assert "verdict unexplained" in out and "the baseline itself is implausible" in out


def test_diagnose_on_a_log_whose_command_is_zero_reads_no_gain_without_numpy_warnings(
        capsys, tmp_path):
    # EMPS with its command vir zeroed: the forward gain reading divided by a fitted 0
    # ("warning: divide by zero encountered in scalar divide"); it is infinite, reported null
    data = {k: v for k, v in scipy.io.loadmat(EMPS_MAT).items() if not k.startswith("__")}
    data["vir"] = np.zeros_like(data["vir"])
    log = tmp_path / "zero.mat"
    scipy.io.savemat(log, data)
    code, out, err = run(capsys, "diagnose", log, "--map", FIX / "emps" / "map.toml",
                         "--rig", FIX / "emps" / "rig.toml", "--boot", "0", "--json",
                         tmp_path / "d.json")
    assert code == 0, err
    assert "divide by zero" not in err and "internal error" not in err
    sampling = json.loads((tmp_path / "d.json").read_text())["evidence"]["current_sampling"]
    assert sampling["scale_forward"] is None
    assert "force_constant_error" in sampling["not_identified"]


@pytest.mark.parametrize("suffix", [".json", ".mat", ".csv.gz", ".csv"])
def test_a_folder_named_like_a_log_is_refused_as_a_folder(capsys, tmp_path, suffix):
    # was "unknown log format" (.json, .mat) or "corrupt or truncated gz stream" (.csv.gz)
    folder = tmp_path / f"run{suffix}"
    folder.mkdir()
    msg = _refused(capsys, "identify", folder, "--map", FIX / "bam" / "map.toml")
    assert msg.endswith(f"run{suffix}: a folder, not a log file (nor a ROS 2 bag folder:"
                        " no metadata.yaml or .db3)")


def test_a_mat_log_missing_a_variable_lists_each_variable_once(capsys, tmp_path):
    data = {k: v for k, v in scipy.io.loadmat(EMPS_MAT).items() if not k.startswith("__")}
    del data["qm"]
    log = tmp_path / "no_qm.mat"
    scipy.io.savemat(log, data)
    msg = _refused(capsys, "validate", log, "--map", FIX / "emps" / "map.toml", "--rig",
                   FIX / "emps" / "rig.toml", "--model", FIX / "emps" / "rig.toml")
    # was "found: gtau, kp, kv, qg, t, vir, t, vir, qg"
    assert msg.endswith("variable 'qm' (for x) missing (found: gtau, kp, kv, qg, t, vir)")


def test_an_empty_mat_log_says_it_holds_no_samples(capsys, tmp_path):
    data = {k: v for k, v in scipy.io.loadmat(EMPS_MAT).items() if not k.startswith("__")}
    data = {k: (v[:0] if v.size > 1 else v) for k, v in data.items()}
    log = tmp_path / "empty.mat"
    scipy.io.savemat(log, data)
    msg = _refused(capsys, "inspect", log, "--map", FIX / "emps" / "map.toml")
    assert msg.endswith("empty.mat: the log holds no samples")  # was "no samples in samples"


def test_a_drive_log_with_time_in_ms_names_the_time_unit(capsys, tmp_path):
    # six DFKI runs back to back, time stamped in ms (3.334 ms steps read as s): 23 400 s,
    # 23.4 million ticks of the rig's 1 ms controller
    frame = pd.concat([pd.read_csv(DFKI_CSV)] * 6, ignore_index=True)
    frame["time"] = np.arange(len(frame)) * 3.334
    log = tmp_path / "ms.csv"
    frame.to_csv(log, index=False)
    msg = _refused(capsys, "simulate", "--rig", FIX / "dfki" / "rig.toml", "--drive", log,
                   "--map", FIX / "dfki" / "map.toml", "-o", tmp_path / "sim.csv")
    assert "controller.sample_time" in msg and "time in ms? map units.t" in msg


@pytest.mark.parametrize("args", [
    ["rig", "show", "--rig", "{d}"],
    ["identify", BAM_JSON, "--map", "{d}", "--rig", FIX / "bam" / "rig.toml"],
    ["validate", BAM_JSON, "--map", FIX / "bam" / "map.toml", "--rig", FIX / "bam" / "rig.toml",
     "--model", "{d}"],
    ["diagnose", BAM_JSON, "--map", FIX / "bam" / "map.toml", "--rig", "{d}"],
    ["trend", "{d}"],
    ["batch", BAM_JSON, "--map", "{d}", "-o", "{out}", "--quiet", "--jobs", "1"],
])
def test_a_folder_given_as_rig_map_model_or_results_is_an_unprocessable_file(
        capsys, tmp_path, args):
    # exit code 3 before (click: "Invalid value ... is a directory"); batch then read the
    # mapping per log and blamed every log ("LOG: cannot read (Is a directory)")
    folder = tmp_path / "input.toml"
    folder.mkdir()
    argv = [str(a).format(d=folder, out=tmp_path / "out") for a in args]
    msg = _refused(capsys, *argv)
    assert msg.startswith(f"error: {folder}: ")


def test_batch_names_a_broken_mapping_once(capsys, tmp_path):
    mapping = tmp_path / "map.toml"
    mapping.write_text((FIX / "bam" / "map.toml").read_text() + "\n[signals]\n")
    msg = _refused(capsys, "batch", BAM_JSON, "--map", mapping, "--rig",
                   FIX / "bam" / "rig.toml", "-o", tmp_path / "out", "--quiet", "--jobs", "1")
    assert msg.startswith(f"error: {mapping}: not valid TOML")  # was "1 of 1 logs could not
    # be processed (see summary.md)"


@pytest.mark.parametrize("command", [
    ["identify", BAM_JSON],
    ["validate", BAM_JSON, "--model", FIX / "bam" / "rig.toml"],
    ["simulate", "--drive", BAM_JSON, "-o", "{out}"],
])
def test_a_duty_log_on_a_servo_rig_without_its_duty_input_is_refused(
        capsys, tmp_path, command):
    # without [actuator] input = "duty" the rig read BAM's duty (map.toml units.i = "duty")
    # as volts: a drive 7.4x too weak, exit 0 everywhere
    rig = _rig_without("bam", tmp_path, ("actuator", "input"))
    argv = [str(a).format(out=tmp_path / "sim.csv") for a in command]
    msg = _refused(capsys, *argv, "--map", FIX / "bam" / "map.toml", "--rig", rig)
    assert msg.endswith("actuator.input: the log's command is in 'duty' (mapping units.i) but"
                        " the rig's voltage actuator takes volts (input = \"voltage\"); set"
                        " [actuator] input = \"duty\" or fix the mapping")
