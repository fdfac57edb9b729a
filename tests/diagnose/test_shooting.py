"""The compiled multiple-shooting predictors against their numpy reference."""

from dataclasses import replace

import numpy as np
import pytest

from benchmarks.plant2 import write
from fricq.diagnose import shooting
from fricq.diagnose.residuals import weak_data
from fricq.diagnose.select import build_equations, cart_model, slide_segments
from fricq.io import read_log
from fricq.rig import load_rig


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    csv, _truth, rig_path = write(tmp_path_factory.mktemp("shoot"), "light-1k-obs1", "S10",
                                  seed=3, duration=8.0)
    rig = load_rig(rig_path)
    wd = weak_data(read_log(csv))
    eq = build_equations(wd, rig.mechanics, [], select_until=6.0)
    return wd, eq, rig.mechanics


@pytest.mark.parametrize("variant", ["karnopp", "time_force", "lugre", "anchor"])
def test_compiled_predictor_matches_the_numpy_reference(record, variant):
    wd, eq, mech = record
    model = cart_model(eq, wd, Fs=(1.3 * eq.ctx.Fc, 1.2 * eq.ctx.Fc))
    starts = slide_segments(wd, 60, t0=0.0, t1=6.0)
    assert starts.size > 10
    if variant == "time_force":
        model = replace(model, force=0.2 * np.sin(7.0 * wd.t))
    elif variant == "lugre":
        model = replace(model, sigma0=np.geomspace(1e3, 1e5, starts.size))
    elif variant == "anchor":
        # half the segments start stuck (the stuck start), stiff springs included
        model = replace(model, sigma0=np.geomspace(1e3, 1e7, starts.size), law="anchor",
                        force=0.2 * np.sin(7.0 * wd.t))
    push, m_eff = shooting._push(wd, mech, model)
    x0 = wd.x[starts]
    v0 = (wd.x[starts] - wd.x[starts - 20]) / (20 * wd.dt)
    if variant == "anchor":
        v0[::2] = 0.0
    fast = shooting._simulate(starts, 60, x0, v0, push, m_eff, model, wd.dt)
    ref = shooting._simulate_numpy(starts, 60, x0, v0, push, m_eff, model, wd.dt)
    # the same arithmetic in the same order: equal to rounding
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
    # and the segments do move (a comparison of two still predictions would prove nothing)
    assert np.median(np.ptp(ref if variant != "anchor" else ref[1::2], axis=1)) > 1e-3


def test_window_sums_equal_the_correlation(record):
    wd, _eq, _mech = record
    sig = np.sin(3.0 * wd.t) + wd.x
    for kernel, w in (("phi", wd.phi), ("ddphi", wd.ddphi)):
        full = np.correlate(sig, w, mode="valid")[wd.starts]
        np.testing.assert_allclose(wd.project(sig, kernel), full, rtol=1e-10,
                                   atol=1e-12 * np.max(np.abs(full)))
