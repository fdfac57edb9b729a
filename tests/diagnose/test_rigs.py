"""``fricq diagnose`` on real rigs beyond the cart (issue 14): a plain axis (EMPS), rotary
joints (BAM: voltage-driven servo under its P loop; DFKI: logged torque, open loop).

Short pieces of the in-repo fixtures (``fixtures/realdata``, see its ATTRIBUTION.md) and a
small ``n_boot`` keep each test to seconds; the full planted-effect benchmark is
``benchmarks/diagnose/planted.py``.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fricq.cli import main
from fricq.diagnose import diagnose
from fricq.diagnose.files import diagnose_logs
from fricq.diagnose.rigs import DIAGNOSABLE_KINDS, check_diagnosable, known_force
from fricq.errors import RigError, UsageError
from fricq.io import read_log
from fricq.rig import load_rig, rig_from_dict

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
BAM_LOG = FIX / "bam" / "2026-01-15_10h29m37.json"
DFKI_LOG = FIX / "dfki" / "sysid_data_measured.csv"
N_BOOT = 4
#: Published IDIM-LS estimates of EMPS (Janot et al. 2019; fixtures/realdata/emps/rig.toml)
EMPS_FC = (20.1440, 20.6277)
EMPS_FV = (166.7061, 240.4236)

_CACHE: dict = {}


def _piece(rec, seconds):
    k = rec.t <= rec.t[0] + seconds

    def cut(a):
        return None if a is None else a[k]

    return replace(rec, t=rec.t[k], i=rec.i[k], x=rec.x[k], xdot=cut(rec.xdot),
                   x_ref=cut(rec.x_ref))


def _load(name):
    paths = {"emps": (EMPS_MAT, FIX / "emps"), "bam": (BAM_LOG, FIX / "bam"),
             "dfki": (DFKI_LOG, FIX / "dfki")}
    log, folder = paths[name]
    if not log.exists():
        pytest.skip(f"fixture {log} absent")
    return read_log(log, folder / "map.toml"), load_rig(folder / "rig.toml")


def _emps_piece():
    rec, rig = _load("emps")
    return _piece(rec, 8.0), rig


def _diagnosed(name):
    if name not in _CACHE:
        rec, rig = _load(name)
        if name == "emps":
            rec = _piece(rec, 8.0)
        _CACHE[name] = diagnose(rec, rig, n_boot=N_BOOT, closed_loop=True)
    return _CACHE[name]


def test_emps_untouched_shape_and_baseline_against_the_published_model():
    res = _diagnosed("emps")
    d = res.to_dict()
    assert d["verdict"] in ("nothing_missing", "explained", "unexplained")
    assert d["baseline"]["rig_kind"] == "axis/current/pid"
    assert d["baseline"]["units"]["force"] == "N"
    assert d["evidence"]["null"]["kind"] == "block_bootstrap"
    # the weak-form baseline of 8 s against the published IDIM-LS fit of the whole record
    # (another estimator, filter and data span: 10 % on Coulomb, 15 % on viscous)
    wf = d["baseline"]["weak_form"]
    assert wf["Fc_pos"] == pytest.approx(EMPS_FC[0], rel=0.10)
    assert wf["Fc_neg"] == pytest.approx(EMPS_FC[1], rel=0.10)
    assert wf["Fv_pos"] == pytest.approx(EMPS_FV[0], rel=0.15)
    assert wf["Fv_neg"] == pytest.approx(EMPS_FV[1], rel=0.15)
    # no rod on an axis: no rod effect among the candidates or the strongest rejected
    assert "pivot_friction" not in d["candidates"]
    top = d["evidence"]["strongest_rejected"]
    assert top is None or top["effect"] != "pivot_friction"


@pytest.mark.parametrize(("name", "kind"), [("bam", "rotary/voltage/pid"),
                                             ("dfki", "rotary/current/none")])
def test_rotary_records_run_with_joint_units(name, kind):
    d = _diagnosed(name).to_dict()
    assert d["baseline"]["rig_kind"] == kind
    assert d["baseline"]["units"] == {"force": "N m", "position": "rad",
                                      "velocity": "rad/s", "inertia": "kg m^2",
                                      "viscous": "N m s/rad", "stiffness": "N m/rad"}
    assert d["verdict"] in ("nothing_missing", "explained", "unexplained")
    for f in d["findings"]:
        cl = f["fit_after"].get("closed_loop")
        assert cl is not None and "position_rmse" in cl
    # the stated limits in the joint's units too (they said N, N/m, kg and m)
    limits = {n: v["unit"] for n, v in d["minimum_detectable"].items() if "unit" in v}
    assert limits["cable_spring"] == "N m/rad" and limits["payload_mass"] == "kg m^2"
    assert limits["stribeck"] == limits["cogging"] == "N m"
    assert set(limits.values()) <= {"N m", "N m/rad", "kg m^2", "rad", "s", "-"}
    # a joint has no rail: its constant torque is not stated as a tilt
    offset = d["evidence"]["coulomb_offset"]
    assert "equivalent_tilt_deg" not in offset and "on a joint" in offset["note"]


def test_voltage_drive_known_force_is_back_emf_and_gravity():
    rig = load_rig(FIX / "bam" / "rig.toml")
    act, mech = rig.actuator, rig.mechanics
    x, v = np.array([0.0, 0.3, -1.0]), np.array([2.0, -1.0, 0.5])
    # applied torque = drive command + known force (the rig's own applied_force)
    u = np.array([0.2, -0.1, 0.4])
    cmd = act.kt * act.supply * u / act.R
    assert np.allclose(cmd + known_force(rig, x, v), rig.applied_force(u, x, v))
    assert np.allclose(known_force(rig, x, v),
                       -act.kt**2 / act.R * v - mech.mgl * np.sin(x))


def test_planted_spring_on_emps_is_found_with_its_stiffness():
    rec, rig = _emps_piece()
    x0 = float(np.median(rec.x))
    # a cable spring with an rms force of one Coulomb level (~21 N), concealed exactly:
    # the applied force is beta u, so logging u' = u + k (x - x0) / beta makes the
    # record a plant with the extra force -k (x - x0)
    k = 21.0 / float(np.sqrt(np.mean((rec.x - x0) ** 2)))
    planted = replace(rec, i=rec.i + k * (rec.x - x0) / rig.mechanics.beta)
    res = diagnose(planted, rig, n_boot=N_BOOT, closed_loop=False)
    assert res.findings, res.verdict
    first = res.findings[0]
    p = first.parameters_for("cable_spring")
    assert p is not None, (first.effect, first.alternatives)
    # the target is 30 %; on 8 s the weak form recovers it far closer
    assert p["k"] == pytest.approx(k, rel=0.10)
    # x0 is not asserted: the spring's constant part k x0 is a constant force, which on
    # one-coordinate data is exactly an asymmetry of the Coulomb levels (rail_tilt's
    # confound), so the baseline's Fc+/- take part of it


@pytest.mark.parametrize("tables", [
    {"rig": {"kind": "axis", "M": 95.0, "beta": 35.0},
     "controller": {"kind": "state_feedback"}},
    {"rig": {"kind": "cart"}, "controller": {"kind": "none"}},
])
def test_unknown_combination_is_refused_with_one_line_and_exit_code_2(tmp_path, capsys,
                                                                      tables):
    rig = rig_from_dict(tables)
    assert rig.kind not in DIAGNOSABLE_KINDS
    with pytest.raises(RigError, match="does not handle rig kind"):
        check_diagnosable(rig)
    if not EMPS_MAT.exists():
        pytest.skip("EMPS fixture absent")
    path = tmp_path / "rig.toml"
    path.write_text("\n".join(f"[{t}]\n" + "\n".join(
        f"{k} = {v!r}".replace("'", '"') for k, v in vals.items())
        for t, vals in tables.items()) + "\n")
    code = main(["diagnose", str(EMPS_MAT), "--map", str(FIX / "emps" / "map.toml"),
                 "--rig", str(path), "--boot", "0"])
    _, err = capsys.readouterr()
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "does not handle rig kind" in lines[0]
    assert "Traceback" not in err


def test_diagnose_logs_checks_the_rig_files_before_reading_a_log(tmp_path):
    # the library call behind ``fricq diagnose``: a refused rig kind or a wrong number of
    # rig files fails before any log is read (the log here does not exist)
    path = tmp_path / "rig.toml"
    path.write_text('[rig]\nkind = "cart"\n[controller]\nkind = "none"\n')
    missing = tmp_path / "absent.csv"
    with pytest.raises(RigError, match="does not handle rig kind"):
        diagnose_logs([missing], [path])
    with pytest.raises(UsageError, match="3 rig files for 2 logs"):
        diagnose_logs([missing, missing], [path] * 3)
    assert not missing.exists()


def test_replicate_null_on_a_plant_rig_is_a_usage_error():
    rec, rig = _emps_piece()
    with pytest.raises(UsageError, match="block bootstrap"):
        diagnose(rec, rig, n_boot=2, null="replicates")


def test_delay_and_lag_grids_reach_their_range_on_slow_and_fast_logs():
    # every sample to 12 ms or 5 samples (a delay must exceed 1.5 samples, gate G1: 12 ms
    # is 2 samples of BAM's 189 Hz log), then ~2^(1/4) apart to one value beyond G6's
    # 50 ms (the grid ended at 5 samples, 26.5 ms, on BAM), at a cost of ~8 more values
    from types import SimpleNamespace

    from fricq.diagnose.catalogue import DELAY_MAX_S, EFFECTS

    for rate, fine in ((189.0, 5), (500.0, 6), (1000.0, 12), (2000.0, 24)):
        wd = SimpleNamespace(dt=1 / rate)
        for name, step in (("actuator_delay", 1.0), ("actuator_lag", 0.5)):
            grid = np.asarray(EFFECTS[name].grid(wd, None), dtype=float)
            assert EFFECTS[name].ranges[next(iter(EFFECTS[name].ranges))] == (0, DELAY_MAX_S)
            assert np.array_equal(grid[: int(fine / step)], np.arange(1, fine / step + 1) * step)
            ratios = grid[int(fine / step):] / grid[int(fine / step) - 1: -1]
            assert np.all(ratios > 1.0) and np.all(ratios < 1.35), (rate, name, ratios)
            assert grid[-1] * wd.dt > DELAY_MAX_S >= grid[-2] * wd.dt >= 0.8 * DELAY_MAX_S
            assert grid.size - int(fine / step) <= 10
    assert EFFECTS["actuator_delay"].grid(SimpleNamespace(dt=1 / 189), None)[-2] == 8


def test_half_rate_weak_form_of_a_joint_keeps_its_known_forces():
    from fricq.diagnose.calibrate import infer_sensor_chain
    from fricq.diagnose.rigs import plant_weak_data, with_known_forces

    rec, rig = _load("bam")
    wd = plant_weak_data(rec, rig, hold=infer_sensor_chain(rec, rig, frozenset()).hold_weight)
    again = with_known_forces(wd, rig)
    # back-EMF and gravity of the same smoothed motion, recomputed from the rig's formulas
    act, mech = rig.actuator, rig.mechanics
    assert np.allclose(again.known, -act.kt**2 / act.R * wd.v - mech.mgl * np.sin(wd.x))
    assert np.allclose(again.known, wd.known)


def test_half_rate_gain_check_of_a_joint_reads_a_positive_gain():
    # without the back-EMF and gravity load in the half-rate weak form the drive alone had
    # to explain BAM's swing and the gain read -0.26 (a drive pushing backwards). On
    # windows of at least 15 half-rate samples the smooth command (< 1 % of its variance
    # above a quarter of the log rate) reads the same gain at both rates
    cs = _diagnosed("bam").evidence["current_sampling"]
    assert cs["checked"] and cs["high_band_share"] < 0.01, cs
    assert cs["stable"] and min(cs["scale_half_rate"]) > 0.3, cs


def test_bump_quadrature_of_the_half_rate_windows():
    # the test function's own identity int phi'' t^2 / 2 = int phi (two integrations by
    # parts; phi, phi' vanish at the ends): on 9 samples (100 ms of a 189 Hz log read at
    # half rate) the sums miss it by 4 %, more than the gain check's 3 % allowance
    from fricq.diagnose.pipeline import HALF_RATE_MIN_WIDTH
    from fricq.diagnose.residuals import _bump

    def moment(width):
        phi, _dphi, ddphi = _bump(width, 0.01)
        t = (np.arange(width) - 0.5 * (width - 1)) * 0.01
        return float(np.sum(ddphi * t**2 / 2) / np.sum(phi))

    assert abs(moment(9) - 1.0) > 0.03
    assert abs(moment(HALF_RATE_MIN_WIDTH) - 1.0) < 0.005


def test_gain_read_off_the_duty_shrinks_by_the_share_the_joint_explains():
    # errors-in-variables: the force-constant scale read with the duty as regressor is the
    # one read the other way round times the squared correlation between the duty and the
    # joint's inertia and gravity terms (both beyond the friction and timing columns),
    # computed here by an independent least squares
    from fricq.diagnose.calibrate import infer_sensor_chain
    from fricq.diagnose.pipeline import SELECT_SHARE
    from fricq.diagnose.rigs import plant_mechanics, plant_weak_data
    from fricq.diagnose.select import build_equations

    rec, rig = _load("bam")
    cs = _diagnosed("bam").evidence["current_sampling"]
    wd = plant_weak_data(rec, rig, hold=infer_sensor_chain(rec, rig, None).hold_weight)
    until = wd.t[0] + SELECT_SHARE * (wd.t[-1] - wd.t[0])
    eq = build_equations(wd, plant_mechanics(rig), [], select_until=until)
    rows = eq.cart_rows
    F = eq.cart_X[rows]

    def beyond(z):
        return z - F @ np.linalg.lstsq(F, z, rcond=None)[0]

    d = beyond(wd.project(wd.i)[rows])
    m = beyond(rig.mechanics.J * wd.project(wd.x, "ddphi")[rows]
               + rig.mechanics.mgl * wd.project(np.sin(wd.x))[rows])
    share = float(d @ m) ** 2 / float(d @ d) / float(m @ m)
    assert 0.5 < share < 0.97
    assert cs["explained_share"] == pytest.approx(share, abs=2e-4)
    assert cs["scale_log"] == pytest.approx(cs["scale_forward"] * share, abs=1e-3)
    # so the effects read off the duty are not identified; the payload (off the motion) is
    assert set(cs["not_identified"]) == {"force_constant_error", "current_saturation"}


def test_gain_of_an_axis_that_explains_its_current_is_read_both_ways_alike():
    cs = _diagnosed("emps").evidence["current_sampling"]
    assert cs["explained_share"] > 0.97, cs
    assert cs["not_identified"] == [], cs


def test_planted_spring_on_a_bam_run_is_found_with_its_stiffness():
    # the benchmark's construction on the fixture run (kp 400): J and mgl calibrated on the
    # untouched record, a spring of rms torque 2 x its Coulomb level concealed in the duty
    # through the duty-to-torque gain kt vin / R (the back-EMF is the same on both sides)
    planted = pytest.importorskip("benchmarks.diagnose.planted")
    rec, rig = _load("bam")
    given = planted.stated_keys(FIX / "bam" / "rig.toml")
    rig, _meta = planted.calibrated([rec], rig, given)
    given = given | {"rig.J", "rig.mgl"}
    fc = diagnose(rec, rig, n_boot=0, given=given).baseline["weak_form"]
    fc = 0.5 * (abs(fc["Fc_pos"]) + abs(fc["Fc_neg"]))
    (rec2,), truth = planted.plant([rec], rig, "cable_spring", 2.0, fc, "bam-400")
    res = diagnose(rec2, rig, n_boot=N_BOOT, given=given)
    assert res.findings, res.verdict
    first = res.findings[0]
    p = first.parameters_for("cable_spring")
    assert p is not None, (first.effect, first.alternatives)
    assert p["k"] == pytest.approx(truth["k"], rel=0.30)


@pytest.mark.parametrize(("case", "saturated"), [("N0", False), ("S8", True)])
def test_gain_bracket_keeps_a_real_saturation_identifiable(tmp_path, case, saturated):
    # on the independent plant (benchmarks/plant2, shares no code with fricq) a drive that
    # really saturates lowers the explained share itself; clipped at a level of the
    # saturation grid the command is explained again, so the saturation stays open (the
    # force constant, read off the unclipped command, does not); the null refuses nothing
    from benchmarks.plant2 import write
    from fricq.diagnose.pipeline import _baseline, current_sampling
    from fricq.rig import stated_keys

    csv, _truth, rig_path = write(tmp_path, "heavy-500-obs1", case, seed=100, duration=20.0)
    base = _baseline(read_log(csv), load_rig(rig_path), None, stated_keys(rig_path))
    cs = current_sampling(base)
    if saturated:
        assert cs["explained_share"] < 0.97 < cs["explained_share_clipped"], cs
        assert cs["not_identified"] == ["force_constant_error"], cs
    else:
        assert cs["explained_share"] > 0.99, cs
        assert cs["not_identified"] == [], cs
