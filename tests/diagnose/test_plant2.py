"""``fricq diagnose`` on the independent plant (benchmarks/plant2): the CI subset.

The records come from a plant that shares no code with fricq (semi-implicit Euler,
time-stepping friction, its own sensor chains); they are written to CSV with a rig TOML
holding only what a user knows and read back as a user's log would be. Truth is the plant's
own parameters. 20 s records and 9 null replicates keep it fast; the full table is
``benchmarks/diagnose/run_plant2.py``.
"""

import ast
import json
from pathlib import Path

import pytest

from benchmarks.plant2 import CASES, COMBOS, write
from fricq.cli import main
from fricq.diagnose import diagnose
from fricq.diagnose.calibrate import infer_sensor_chain
from fricq.io import read_log
from fricq.rig import load_rig, stated_keys
from tests.diagnose.plant2_records import diagnosis as _diagnosis
from tests.diagnose.plant2_records import files as _files

PLANT = Path(__file__).parents[2] / "benchmarks" / "plant2"
def test_the_plant_shares_no_code_with_fricq():
    for path in PLANT.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.split(".")[0] == "fricq" for n in names), (path, names)


def test_rig_file_holds_only_what_a_user_knows(tmp_path_factory):
    _csv, _truth, rig_path = _files(tmp_path_factory, "light-2k-dec4-obs2-novel", "N0", 7)
    keys = stated_keys(rig_path)
    assert not any(k.startswith("friction.") for k in keys)
    assert "sensors.velocity_filter_hz" not in keys
    assert "sensors.current_noise" not in keys
    assert "controller.sample_time" not in keys


@pytest.mark.parametrize("combo", ["heavy-2k-dec2-obs2", "light-1k-obs1"])
def test_sensor_chain_is_read_off_the_log(tmp_path_factory, combo):
    csv, truth_path, rig_path = _files(tmp_path_factory, combo, "N0", 7)
    chain = json.loads(truth_path.read_text())["chain"]
    sc = infer_sensor_chain(read_log(csv), load_rig(rig_path), stated_keys(rig_path))
    assert sc.observer is not None
    assert sc.observer["order"] == chain["observer_order"]
    # bandwidth and noise: the plant's own values (10 % and 20 %)
    assert sc.observer["bandwidth_hz"] == pytest.approx(chain["observer_hz"], rel=0.1)
    assert sc.current_noise_a == pytest.approx(chain["current_noise"], rel=0.2)
    assert sc.decimation == pytest.approx(chain["decimation"])
    assert sc.observer["runs_at_log_rate"] == (chain["decimation"] == 1)


@pytest.mark.parametrize("combo", ["heavy-2k-dec2-obs2", "light-1k-obs1"])
def test_null_says_nothing_missing_and_recovers_the_friction(tmp_path_factory, combo):
    res, truth = _diagnosis(tmp_path_factory, combo, "N0")
    assert res.verdict == "nothing_missing", res.evidence
    assert res.evidence["null"]["kind"] in ("block_bootstrap", "replicates")
    weak, rig = res.baseline["weak_form"], truth["rig"]
    # the weak-form baseline against the plant's own friction: 8 % (DIAGNOSE.md B0)
    for k in ("Fc_pos", "Fc_neg"):
        assert weak[k] == pytest.approx(rig[k], rel=0.08)
    for k in ("Fv_pos", "Fv_neg"):
        assert weak[k] == pytest.approx(rig[k], rel=0.15)


def test_concealed_spring_is_named_with_k_within_30_percent(tmp_path_factory):
    # the case: 60 N/m on the heavy cart, 2 kHz loop logged at 1 kHz
    res, truth = _diagnosis(tmp_path_factory, "heavy-2k-dec2-obs2", "S4")
    assert res.findings, res.evidence
    first = res.findings[0]
    assert first.effect == "cable_spring", [f.effect for f in res.findings]
    assert first.parameters["k"] == pytest.approx(truth["parameters"]["k"], rel=0.3)
    # the baseline's negative viscous terms are reported as a symptom (issue 13, 3)
    assert any("negative" in flag for flag in res.evidence["sanity"]["flags"])


def test_force_constant_error_is_named_without_a_spurious_spring(tmp_path_factory):
    # a force-constant error puts -(1 - scale) K X into the force, partly a spring; once it
    # is accepted the remainder must not come back as a cable spring (whose constant part
    # is the Coulomb asymmetry)
    res, truth = _diagnosis(tmp_path_factory, "heavy-2k-dec2-obs2", "S9")
    assert res.findings, res.evidence
    first = res.findings[0]
    assert first.effect == "force_constant_error", [f.effect for f in res.findings]
    true_err = 1.0 - truth["parameters"]["scale"]
    assert 1.0 - first.parameters["scale"] == pytest.approx(true_err, rel=0.3)
    assert "cable_spring" not in [f.effect for f in res.findings]
    # no gap read into a gain error (the motor-side mass alone does not identify one)
    assert "backlash" not in first.alternatives


def _backlash_first(res, truth, *, mass_rel):
    """The first finding, checked to be plant2's backlash: width within 30 %, motor-side
    mass (0.2 M) within `mass_rel`, and no mass or gain after it."""
    assert res.findings, res.evidence
    first = res.findings[0]
    assert first.effect == "backlash", [first.effect, *first.alternatives]
    assert first.parameters["width"] == pytest.approx(truth["parameters"]["width"], rel=0.3)
    assert first.parameters["motor_mass"] == pytest.approx(0.2 * truth["rig"]["M"],
                                                           rel=mass_rel)
    later = {f.effect for f in res.findings[1:]}
    assert not later & {"payload_mass", "force_constant_error"}
    return first


def test_backlash_width_is_fitted_beside_the_motor_side_mass(tmp_path_factory):
    # plant2's backlash: a motor-side mass (0.2 M, beyond the rig file's M) behind a
    # 0.2 mm gap. Engaged it is an inertia (payload_mass, force_constant_error); its gap
    # identified by the shooting profile, it holds the mass and is named before both,
    # which stay its equal alternatives and do not follow it
    first = _backlash_first(*_diagnosis(tmp_path_factory, "heavy-500-obs1", "S11"),
                            mass_rel=0.1)
    assert {"payload_mass", "force_constant_error"} <= set(first.alternatives)


def test_backlash_on_the_light_rig_is_named_before_the_gain_it_beats(tmp_path_factory):
    # the light rig's command chatters and a 0.3 ms current loop the rig file does not
    # state lags it by a third of a sample: the shooting alone read the gap ~50 % wide
    # and the force-constant scale led the weak form by 6 points. The weak form bounds
    # the width, the k-step prediction orders the gap before the scale
    _backlash_first(*_diagnosis(tmp_path_factory, "light-1k-obs1", "S11"), mass_rel=0.2)


def test_periodic_outside_force_is_unexplained_with_its_frequency(tmp_path_factory):
    res, truth = _diagnosis(tmp_path_factory, "heavy-2k-dec2-obs2", "X1")
    assert res.verdict == "unexplained", [f.effect for f in res.findings]
    line = res.evidence["unexplained_where"]["periodic_in_time"]
    assert line["frequency_hz"] == pytest.approx(truth["parameters"]["frequency"], rel=0.05)


def test_decimated_log_does_not_name_a_gain_it_cannot_read(tmp_path_factory):
    # a 1 kHz loop logged at 200 Hz: the kept commands alias the light rig's chatter, so
    # the current's gain moves on the half-rate logs and no gain-type effect is named
    res, _truth = _diagnosis(tmp_path_factory, "light-1k-dec5-obs2", "N0")
    cs = res.evidence["current_sampling"]
    assert cs["checked"] and not cs["stable"], cs
    gains = {"force_constant_error", "payload_mass", "current_saturation"}
    assert not gains & {f.effect for f in res.findings}, [f.effect for f in res.findings]


def test_log_of_every_command_keeps_its_gain_check_off(tmp_path_factory):
    res, _truth = _diagnosis(tmp_path_factory, "light-1k-obs1", "N0")
    assert res.evidence["current_sampling"]["checked"] is False


def test_cli_reports_the_sensor_chain(tmp_path_factory, tmp_path):
    csv, _truth, rig_path = _files(tmp_path_factory, "light-1k-obs1", "N0", 7)
    out = tmp_path / "d.json"
    code = main(["diagnose", str(csv), "--rig", str(rig_path), "--boot", "0",
                 "--json", str(out)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["sensor_chain"]["sources"]["control_period"] == "rig"
    assert data["sensor_chain"]["observer"]["order"] == 1
    assert data["evidence"]["null"]["kind"] == "none"


@pytest.mark.parametrize("combo", ["heavy-2k-dec2-obs2", "heavy-500-obs1"])
def test_saturation_case_clips_the_peaks_and_keeps_the_pendulum_up(combo):
    # the case saturates at the null command's 90th percentile of |i|: about a tenth of
    # the samples clip, the loop still balances (at 60 % of the 99.5th percentile the
    # heavy-2k pendulum fell in half the seeds)
    import numpy as np

    from benchmarks.plant2.cases import make

    cols, truth, _toml = make(combo, "S8", seed=101, duration=20.0)
    share = float(np.mean(np.abs(cols["i"]) > truth["parameters"]["i_max"]))
    assert 0.05 < share < 0.2
    assert float(np.max(np.abs(cols["theta"]))) < 0.2


def test_cases_cover_the_catalogue_and_an_outside_effect():
    effects = {c.effect for c in CASES.values()}
    assert {"cable_spring", "stribeck", "backlash", "periodic_force"} <= effects
    assert len({c.rig.name for c in COMBOS.values()}) >= 2


def test_outside_push_keeps_its_frequency_when_a_term_absorbs_part_of_it(tmp_path):
    # 60 s of the heavy rig under the 1.5 N, 1.7 Hz push: a load-dependent friction is
    # accepted (the push is in the drive) and leaves a weaker line of its own at 1.02 Hz;
    # the record is unexplained at the baseline's stronger line, the push's frequency
    # (measured: 1.702 Hz, 1.20 N; 1.018 Hz, 0.78 N before the stronger line was kept)
    csv, truth_path, rig_path = write(tmp_path, "heavy-2k-dec2-obs2", "X1", seed=100,
                                      duration=60.0)
    truth = json.loads(truth_path.read_text())
    res = diagnose(read_log(csv), load_rig(rig_path), n_boot=9, seed=100,
                   given=stated_keys(rig_path), closed_loop=False)
    assert res.verdict == "unexplained"
    line = res.evidence["unexplained_where"]["periodic_in_time"]
    assert line["frequency_hz"] == pytest.approx(truth["parameters"]["frequency"], rel=0.05)
