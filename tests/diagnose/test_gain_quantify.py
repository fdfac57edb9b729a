"""The drive gain and the mass as reported, against the planted truth (issue 13, B9).

Under state feedback the counted rod angle's edges are in the control law too, so the cart
equation's ``int phi'' sin(theta)`` carries an error correlated with the current: read
against it, the replicate plant's 8 % force-constant error came out 2.4-3.7 % off in
``1 - scale`` (benchmarks/diagnose/results_gain_reading_atten.json). The reported value is
read on the rod-free cart equation (``select.rod_free_target``). Truth: the replicate
plant's planted scale and mass (fricq.diagnose.generator) and the independent plant's
(benchmarks/plant2).
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from fricq.diagnose import pipeline
from fricq.diagnose.generator import benchmark_rig, generate
from fricq.diagnose.select import _fit_candidate, rod_free_params, rod_free_target
from fricq.io import read_log
from fricq.rig import load_rig, stated_keys


def _reported(base, name):
    fit = _fit_candidate(name, base.wd, base.eq)
    return fit.params, rod_free_params(fit, base.wd, base.eq)


def test_replicate_force_constant_reads_its_planted_scale():
    rec, truth = generate("B9", seed=102)
    base = pipeline._baseline(rec, benchmark_rig(), None, None)
    sel, rep = _reported(base, "force_constant_error")
    one_minus = 1.0 - truth["parameters"]["scale"]
    # measured: selection 3.6 % off (the case's tolerance is 3 %), reported 0.3 %
    assert 1.0 - rep["scale"] == pytest.approx(one_minus, rel=0.015)
    assert abs(1.0 - rep["scale"] - one_minus) < abs(1.0 - sel["scale"] - one_minus)


def test_replicate_payload_reads_its_planted_mass():
    rec, truth = generate("B9m", seed=100)
    base = pipeline._baseline(rec, benchmark_rig(), None, None)
    _sel, rep = _reported(base, "payload_mass")
    # measured: selection +4.9 %, reported -1.3 %
    assert rep["delta_M"] == pytest.approx(truth["parameters"]["delta_M"], rel=0.03)


@pytest.mark.parametrize(("case", "key"), [("S9", "scale"), ("S9m", "delta_M")])
def test_independent_plant_reads_the_planted_gain_and_mass(tmp_path, case, key):
    # the heavy cart at 500 Hz, 20 s: the selection reads 1 - scale 6.6 % off and the mass
    # +4.6 %, the reported values 0.5 % and -0.8 % (measured, seed 100)
    from benchmarks.plant2 import write

    csv, truth_path, rig_path = write(tmp_path, "heavy-500-obs1", case, seed=100,
                                      duration=20.0)
    true = json.loads(truth_path.read_text())["parameters"][key]
    base = pipeline._baseline(read_log(csv), load_rig(rig_path), None,
                              stated_keys(rig_path))
    name = "force_constant_error" if key == "scale" else "payload_mass"
    _sel, rep = _reported(base, name)
    if key == "scale":
        assert 1.0 - rep["scale"] == pytest.approx(1.0 - true, rel=0.03)
    else:
        assert rep["delta_M"] == pytest.approx(true, rel=0.03)


def test_no_rod_is_the_cart_target():
    rec, _ = generate("B0", seed=100, duration=10.0)
    base = pipeline._baseline(rec, benchmark_rig(), None, None)
    mech = replace(base.mech, m=0.0)
    np.testing.assert_array_equal(rod_free_target(base.wd, mech, base.wd.i),
                                  base.wd.cart_target(mech, base.wd.i))
