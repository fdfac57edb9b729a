"""Several records of one rig diagnosed together (``fricq diagnose LOG1 LOG2 ...``).

The pooling itself is checked on synthetic windows (no window or shooting segment spans
two records; every record gives three quarters to the selection); the diagnosis on the
two BAM fixture runs of one servo gain (``fixtures/realdata/bam``, see its ATTRIBUTION.md)
with a small ``n_boot``.
"""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.cli import main
from fricq.diagnose import diagnose
from fricq.diagnose.catalogue import EFFECTS, Context
from fricq.diagnose.pipeline import SELECT_SHARE, pool_records
from fricq.diagnose.residuals import weak_data, within_pieces
from fricq.diagnose.rigs import drive_gain
from fricq.diagnose.select import SEGMENT_LEAD, slide_segments
from fricq.errors import InputError, RigError
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import load_rig, stated_keys

ROOT = Path(__file__).resolve().parents[2]
BAM = ROOT / "fixtures" / "realdata" / "bam"
#: The fixture's two runs at servo gain 400 (sin_sin, sin_time_square)
BAM_LOGS = (BAM / "2026-01-15_10h29m14.json", BAM / "2026-01-15_10h29m37.json")
N_BOOT = 4


def _swing(seconds: float, freq: float, dt: float = 0.002) -> Recording:
    t = np.arange(int(seconds / dt)) * dt
    x = 0.05 * np.sin(2 * np.pi * freq * t)
    return Recording(t=t, i=np.cos(2 * np.pi * freq * t), x=x, theta=np.zeros_like(t))


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.floats(1.0, 3.0), st.floats(0.7, 2.0)), min_size=2,
                max_size=4))
def test_no_window_or_segment_spans_two_records(runs):
    wds = [weak_data(_swing(s, f), dt=0.002) for s, f in runs]
    pooled, t_sel = pool_records(wds)
    assert pooled.pieces is not None and pooled.pieces.size == 2 * len(runs) + 1
    assert pooled.pieces[-1] == pooled.t.size == sum(w.t.size for w in wds)
    piece = np.searchsorted(pooled.pieces, pooled.starts, side="right") - 1
    assert np.all(pooled.starts + pooled.width <= pooled.pieces[piece + 1])
    horizon = 30
    seg = slide_segments(pooled, horizon, t0=0.0, t1=float(pooled.t[-1]))
    k = np.searchsorted(pooled.pieces, seg, side="right") - 1
    assert np.all(seg - SEGMENT_LEAD >= pooled.pieces[k])
    assert np.all(seg + horizon <= pooled.pieces[k + 1])
    assert within_pieces(pooled, seg, horizon, SEGMENT_LEAD).all()
    # the selection part holds the first three quarters of every record, the held-out
    # part the last quarter of every record
    end = pooled.t[pooled.starts + pooled.width - 1]
    for j in range(len(wds)):
        mine = np.array([pooled.piece_origin[p][0] == j for p in piece])
        share = np.count_nonzero(mine & (end <= t_sel)) / np.count_nonzero(mine)
        assert share == pytest.approx(SELECT_SHARE, abs=0.08), (j, share)


def _bam():
    if not all(p.exists() for p in BAM_LOGS):
        pytest.skip("BAM fixture runs absent")
    rig = load_rig(BAM / "rig.toml")
    return [read_log(p, BAM / "map.toml") for p in BAM_LOGS], rig


@pytest.mark.parametrize("effect", ["actuator_delay", "actuator_lag"])
def test_a_delayed_current_never_reads_the_run_before(effect):
    # two runs whose currents differ by a constant: within each pooled piece the delayed
    # (lagged) current is the run's own, its first value held, not the other run's end
    a, b = _swing(1.5, 1.0), _swing(1.5, 1.0)
    b = replace(b, i=np.asarray(b.i) + 10.0)
    pooled, _ = pool_records([weak_data(a, dt=0.002), weak_data(b, dt=0.002)])
    ctx = Context(mech=None, Fc=1.0, current=np.asarray(pooled.i))  # type: ignore[arg-type]
    n = int(EFFECTS["actuator_delay"].grid(pooled, ctx)[-1])  # the grid's reach: 29 samples
    _, shifted = EFFECTS[effect].design(pooled, ctx, n)
    assert pooled.pieces is not None
    for p0, p1 in zip(pooled.pieces[:-1], pooled.pieces[1:], strict=True):
        own = pooled.i[p0:p1]
        assert np.min(shifted[p0:p1]) >= np.min(own) - 1e-12
        assert np.max(shifted[p0:p1]) <= np.max(own) + 1e-12
        if effect == "actuator_delay":
            assert np.allclose(shifted[p0:p0 + n], own[0])
            assert np.allclose(shifted[p0 + n:p1], own[:-n])


def test_one_record_in_a_list_is_the_one_record_diagnosis():
    recs, rig = _bam()
    a = diagnose(recs[0], rig, n_boot=0, closed_loop=False).to_dict()
    b = diagnose(recs[:1], rig, n_boot=0, closed_loop=False).to_dict()
    assert a["baseline"] == b["baseline"] and a["candidates"] == b["candidates"]
    assert a["verdict"] == b["verdict"]


def test_pooled_runs_find_a_spring_concealed_in_both_with_its_stiffness():
    # a spring -k (x - x0) concealed in both runs' duty through the duty-to-torque gain
    # kt vin / R (the back-EMF is the same on both sides): the motion came from the logged
    # duty, so a model that believes u' = u + k (x - x0) / g needs the spring to explain it
    # the joint's J and mgl calibrated on the two untouched runs, as the benchmark does
    planted_bench = pytest.importorskip("benchmarks.diagnose.planted")
    recs, rig = _bam()
    given_keys = stated_keys(BAM / "rig.toml")
    rig, _meta = planted_bench.calibrated(recs, rig, given_keys)
    given_keys = given_keys | {"rig.J", "rig.mgl"}
    base = diagnose(recs, rig, n_boot=0, closed_loop=False, given=given_keys)
    wf = base.baseline["weak_form"]
    fc = 0.5 * (abs(wf["Fc_pos"]) + abs(wf["Fc_neg"]))
    x = np.concatenate([r.x for r in recs])
    x0 = float(np.median(x))
    k = 2.0 * fc / float(np.sqrt(np.mean((x - x0) ** 2)))
    g = drive_gain(rig)
    planted = [replace(r, i=r.i + k * (r.x - x0) / g) for r in recs]
    res = diagnose(planted, rig, n_boot=N_BOOT, given=given_keys)
    d = res.to_dict()
    assert [r["source"] for r in d["baseline"]["records"]] == [r.source for r in recs]
    assert d["evidence"]["null"]["kind"] == "block_bootstrap"
    assert res.findings, res.verdict
    first = res.findings[0]
    p = first.parameters_for("cable_spring")
    assert p is not None, (first.effect, first.alternatives)
    assert p["k"] == pytest.approx(k, rel=0.30)
    # each window of the finding is given in its own log's time, with the log
    w = first.where
    assert len(w["records"]) == len(w["time_windows_s"])
    for (a, b), j in zip(w["time_windows_s"], w["records"], strict=True):
        assert 0.0 <= a <= b <= recs[j].duration + 1e-6
    cl = first.fit_after["closed_loop"]
    assert len(cl["records"]) == 2 and "fit_pct" in cl


def test_one_rig_per_log_is_the_one_rig_when_they_agree():
    recs, rig = _bam()
    a = diagnose(recs, rig, n_boot=0, closed_loop=False).to_dict()
    b = diagnose(recs, [rig, rig], n_boot=0, closed_loop=False).to_dict()
    assert a["baseline"] == b["baseline"] and a["candidates"] == b["candidates"]
    assert a["verdict"] == b["verdict"]


def test_each_log_is_re_created_under_its_own_servo_gain():
    # both fixture runs were logged at register gain 400 (the log's top-level kp): stating
    # a wrong gain for the second one leaves the weak form (the logged duty is the applied
    # one) and the first run's closed loop as they are, and re-creates the second worse
    planted_bench = pytest.importorskip("benchmarks.diagnose.planted")
    recs, rig = _bam()
    assert [json.loads(p.read_text())["kp"] for p in BAM_LOGS] == [400, 400]
    given_keys = stated_keys(BAM / "rig.toml")
    rig, _meta = planted_bench.calibrated(recs, rig, given_keys)
    given_keys = given_keys | {"rig.J", "rig.mgl"}
    x0 = float(np.median(np.concatenate([r.x for r in recs])))
    k = 0.17  # N m/rad: about twice the runs' Coulomb level over their rms swing
    planted = [replace(r, i=r.i + k * (r.x - x0) / drive_gain(rig)) for r in recs]
    per_kp = planted_bench.BAM_KP_PER_REGISTER
    cl = {}
    for kp in (400, 100):
        other = replace(rig, controller=replace(rig.controller, kp=kp * per_kp))
        res = diagnose(planted, [rig, other], n_boot=N_BOOT, given=given_keys)
        assert res.findings and res.findings[0].effect == "cable_spring", res.verdict
        assert res.findings[0].parameters["k"] == pytest.approx(k, rel=0.30)
        cl[kp] = [r["fit_pct"]["sim"] for r in res.findings[0].fit_after["closed_loop"]
                  ["records"]]
    assert cl[100][0] == cl[400][0]
    assert cl[400][1] > 50.0 > cl[100][1] + 30.0, cl


def test_rigs_that_differ_beyond_their_controller_are_refused():
    recs, rig = _bam()
    heavier = replace(rig, mechanics=replace(rig.mechanics, J=2.0 * rig.mechanics.J))
    with pytest.raises(RigError, match="mechanics: differs from the first .* only its controller"):
        diagnose(recs, [rig, heavier], n_boot=0, closed_loop=False)
    with pytest.raises(InputError, match="3 rigs for 2 recordings"):
        diagnose(recs, [rig, rig, rig], n_boot=0, closed_loop=False)


def test_pooled_records_of_different_rates_are_refused():
    recs, rig = _bam()
    slow = replace(recs[1], t=recs[1].t[0] + 2.0 * (recs[1].t - recs[1].t[0]),
                   source="slow.json")
    with pytest.raises(InputError, match="sample interval .* pool records of one log rate"):
        diagnose([recs[0], slow], rig, n_boot=0, closed_loop=False)


def test_cli_diagnoses_several_logs_together(tmp_path, capsys):
    _bam()
    out = tmp_path / "d.json"
    code = main(["diagnose", *map(str, BAM_LOGS), "--map", str(BAM / "map.toml"),
                 "--rig", str(BAM / "rig.toml"), "--boot", "0", "--json", str(out)])
    text, err = capsys.readouterr()
    assert code == 0, err
    d = json.loads(out.read_text())
    assert len(d["baseline"]["records"]) == 2
    assert all(p.name in d["source"] for p in BAM_LOGS)
    assert BAM_LOGS[1].name in text


def test_cli_takes_one_rig_per_log(tmp_path, capsys):
    # the second run's rig file states its gain again (the fixture's kp 400): the same
    # diagnosis as one --rig for both
    _bam()
    rig2 = tmp_path / "rig400.toml"
    rig2.write_text((BAM / "rig.toml").read_text())
    outs = []
    for rigs in ([BAM / "rig.toml"], [BAM / "rig.toml", rig2]):
        out = tmp_path / f"d{len(rigs)}.json"
        code = main(["diagnose", *map(str, BAM_LOGS), "--map", str(BAM / "map.toml"),
                     *[a for r in rigs for a in ("--rig", str(r))], "--boot", "0",
                     "--json", str(out)])
        assert code == 0, capsys.readouterr().err
        outs.append(json.loads(out.read_text()))
    assert outs[0]["candidates"] == outs[1]["candidates"]
    assert outs[0]["verdict"] == outs[1]["verdict"]


@pytest.mark.parametrize(("extra", "args", "code", "says"), [
    ("missing.json", ("--boot", "0"), 2, "missing.json"),
    (None, ("--boot", "4", "--null", "replicates"), 3, "--null"),
    (None, ("--boot", "0", *("--rig", str(BAM / "rig.toml")) * 2), 3, "3 rig files for 2 logs"),
])
def test_cli_refuses_a_bad_pool_in_one_line(tmp_path, capsys, extra, args, code, says):
    # a second log that does not exist is a bad file (2); replicates cannot stand for
    # runs of a joint, pooled or not (3): one line each, no traceback
    _bam()
    logs = [str(BAM_LOGS[0]), str(tmp_path / extra) if extra else str(BAM_LOGS[1])]
    got = main(["diagnose", *logs, "--map", str(BAM / "map.toml"),
                "--rig", str(BAM / "rig.toml"), *args])
    _out, err = capsys.readouterr()
    assert got == code, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error")]
    assert len(lines) == 1 and says in lines[0], err
    assert "Traceback" not in err
