"""The combined ``model`` of ``identify`` against simulation truth (seed Table 3.3)."""

import dataclasses

import numpy as np
import pytest

from fricq.identify import identify
from fricq.physics import simulate
from fricq.rig import Rig, Sensors


@pytest.mark.parametrize("seed", [1, 2])
def test_coulomb_static_log_gives_fc_and_fs_better_than_the_seeds_ellipse(seed):
    # the seed's ellipse on its Coulomb + static simulation: Fc +1.7-2.9 %, Fs +8.4-13.8 %;
    # here Fc from the regression and Fs from the dated break-aways, with 0.65 N of current
    # noise and a quantised cart encoder
    fr = dataclasses.replace(Rig().friction, model="coulomb_static", Fv_pos=0.0, Fv_neg=0.0)
    rig = Rig(friction=fr, sensors=Sensors(theta_resolution=0.0, velocity_filter_hz=0.0,
                                           current_noise=0.02))
    rec = simulate(rig, duration=90.0, seed=seed,
                   x0=(0, np.deg2rad(0.1 + 0.2 * seed), 0, 0)).to_recording()
    rep = identify(rec, rig, fs_search=False)
    model = rep.answer
    assert model.parameters["Fs_pos"].source == "breakaway"
    assert model.parameters["Fc_pos"].source == "karnopp_ls"
    assert model.value("Fc_pos") == pytest.approx(5.0, rel=0.02)
    assert model.value("Fc_neg") == pytest.approx(9.0, rel=0.02)
    assert model.value("Fs_pos") == pytest.approx(6.0, rel=0.05)
    assert model.value("Fs_neg") == pytest.approx(10.0, rel=0.05)
    assert abs(model.value("Fv_pos")) < 0.5 and abs(model.value("Fv_neg")) < 0.5  # true 0
