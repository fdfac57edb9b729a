"""Pre-sliding against the input-path candidates on one footing (issue 13, B7l).

Truth is the replicate plant's (fricq.diagnose.generator): B7l holds a 3 ms current lag and
the plant's own stiff bristles (sigma0 = 1e5 N/m, creep a third of a count), B2 bristles of
sigma0 = 1e4 N/m and no lag.
"""

from dataclasses import replace

import pytest

from fricq.diagnose import pipeline
from fricq.diagnose.generator import benchmark_rig, generate
from fricq.diagnose.select import fit_one, presliding_given_input, run_step

_CACHE: dict = {}


def _step0(case, seed=3):
    if (case, seed) not in _CACHE:
        rec, truth = generate(case, seed=seed, duration=45.0)
        base = pipeline._baseline(rec, benchmark_rig(), None, None)
        fits = run_step(base.wd, base.eq, select_until=base.t_sel, q=base.q, Fs=base.Fs)
        _CACHE[case, seed] = (base, fits, truth)
    return _CACHE[case, seed]


def test_a_current_lag_is_not_read_as_soft_bristles():
    base, fits, truth = _step0("B7l")
    lag = fits["actuator_lag"]
    assert lag.passes()
    assert lag.params["tau"] == pytest.approx(truth["parameters"]["tau"], rel=0.35)
    # on its stick segments alone, against Karnopp, the lag passes for bristles softer
    # than the plant's (creep above one count) ...
    raw = fit_one("presliding", base.wd, base.eq, select_until=base.t_sel, q=base.q,
                  Fs=base.Fs)
    assert raw.passes(), raw.gates()
    assert raw.params["sigma0"] < 0.5e5
    # ... and with the lag in the predictor the compliance is gone: not identified (G6)
    pre = fits["presliding"]
    assert not pre.passes() and not pre.identified


def test_true_bristles_survive_a_lag_in_the_predictor():
    base, fits, truth = _step0("B2")
    pre = fits["presliding"]
    assert pre.passes()
    assert pre.params["sigma0"] == pytest.approx(truth["parameters"]["sigma0"], rel=0.5)
    # B7l's 3 ms lag (3 samples) made to pass its gates: the bristles (creep 3 counts)
    # still win on the stick segments with it in the predictor
    lag = fits["actuator_lag"]
    forced = replace(lag, nl=3.0, params={"tau": 3.0 * base.wd.dt}, gain=0.5, folds_won=8,
                     dbic=50.0, size=3.0 * base.wd.dt, at_edge=False)
    assert forced.passes()
    kept = presliding_given_input(pre, {**fits, "actuator_lag": forced}, base.wd, base.eq,
                                  select_until=base.t_sel, q=base.q, Fs=base.Fs)
    assert kept is pre


# --- the independent plant (benchmarks/plant2): an elasto-plastic contact ---------------

def _plant2_step0(combo, case, seed=3):
    key = ("plant2", combo, case, seed)
    if key not in _CACHE:
        import json
        import tempfile
        from pathlib import Path

        from benchmarks.plant2 import write
        from fricq.io import read_log
        from fricq.rig import load_rig, stated_keys

        d = Path(tempfile.mkdtemp())
        csv, truth_path, rig_path = write(d, combo, case, seed=seed, duration=45.0)
        base = pipeline._baseline(read_log(csv), load_rig(rig_path), None,
                                  stated_keys(rig_path))
        pre = fit_one("presliding", base.wd, base.eq, select_until=base.t_sel, q=base.q,
                      Fs=base.Fs)
        _CACHE[key] = (pre, json.loads(truth_path.read_text()))
    return _CACHE[key]


@pytest.mark.parametrize("combo", ["heavy-500-obs1", "light-1k-obs1"])
def test_plant2_contact_compliance_is_read(combo):
    # plant 2's contact: a critically damped spring to an anchor while stuck (sigma0 7e4
    # N/m heavy, 5.5e3 light: creeps of 3-6 counts); LuGre read it 5-60x too stiff
    pre, truth = _plant2_step0(combo, "S2")
    assert pre.passes(), pre.gates()
    assert pre.nl[0] == "anchor"
    # the tolerance (seeds 100-103 read -28 % .. +26 %)
    assert pre.params["sigma0"] == pytest.approx(truth["parameters"]["sigma0"], rel=0.5)
    # the finding says which law its sigma0 belongs to
    from fricq.diagnose.pipeline import _evidence_text

    assert "contact law: elasto-plastic" in _evidence_text(pre, 0.0, 19)


@pytest.mark.parametrize("combo", ["heavy-500-obs1", "light-1k-obs1"])
def test_plant2_rigid_contact_is_not_read_as_compliance(combo):
    # the null's contact is rigid: a creep of a count or more does not beat a rigid
    # contact held out (gate G2 refuses it, not the effect-size floor G1 alone)
    pre, _truth = _plant2_step0(combo, "N0")
    assert not pre.passes()
    assert not pre.gates()["cross_validation"]
