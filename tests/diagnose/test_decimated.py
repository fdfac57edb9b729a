"""Logs decimated from their control loop: is the logged current a measure of the gain?

Short (20 s) records of the independent plant (benchmarks/plant2, no code shared with
fricq), written as a user's rig writes them. Truth is the plant's own: a gain of 1 on the
null, the concealed scale on S9, its Coulomb levels. See docs/diagnose.md, "Decimated
logs".
"""


import pytest

from fricq.diagnose.pipeline import CURRENT_GAIN_EFFECTS, FLOOR_RATIO_OK
from tests.diagnose.plant2_records import diagnosis as _diagnosis


def test_gain_the_longer_windows_do_not_see_is_not_named(tmp_path_factory):
    # a 2 kHz loop logged at 500 Hz, no velocities, control period not stated: the 100 ms
    # windows misread the gain (a false force-constant error on 9 of 10 nulls), the
    # half-rate logs read the same misreading; windows twice as long read the true 1,
    # and where they read it above 1 the misreading's sign is wrong as well
    res, truth = _diagnosis(tmp_path_factory, "light-2k-dec4-obs2-novel", "N0")
    assert truth["effect"] is None
    cs = res.evidence["current_sampling"]
    assert cs["checked"] and cs["stable"], cs  # the half-rate test alone passes it
    assert abs(1.0 - cs["scale_log"]) > cs["allowed"], cs
    # the plant's gain within 5 % (20 s records, seeds 3, 7, 11, 23: 1.02-1.03)
    assert cs["scale_long_windows"] == pytest.approx(1.0, abs=0.05), cs
    assert set(CURRENT_GAIN_EFFECTS) <= set(cs["not_identified"]), cs
    assert res.verdict == "nothing_missing", [f.effect for f in res.findings]


@pytest.mark.parametrize("combo", ["light-2k-dec4-obs2-novel", "heavy-2k-dec2-obs2"])
def test_concealed_force_constant_error_stays_open(tmp_path_factory, combo):
    # an error of the drive is there in every band: the longer windows read it within
    # 30 % of the concealed one, so the force constant is not refused
    res, truth = _diagnosis(tmp_path_factory, combo, "S9")
    cs = res.evidence["current_sampling"]
    err = 1.0 - truth["parameters"]["scale"]
    assert 1.0 - cs["scale_long_windows"] == pytest.approx(err, rel=0.3), cs
    assert "force_constant_error" not in cs["not_identified"], cs


def test_aliased_null_is_judged_with_its_own_gain_uncertainty(tmp_path_factory):
    # a 1 kHz loop logged at 200 Hz: the half-rate logs move the gain, so the gain-type
    # effects are refused; the Coulomb comparison then allows the gain's measured move,
    # an allowance that holds the plant's true levels, and the k-step floor is read with
    # the command between samples held or interpolated (the log does not say which)
    res, truth = _diagnosis(tmp_path_factory, "light-1k-dec5-obs2", "N0")
    cs, ev = res.evidence["current_sampling"], res.evidence
    assert not cs["stable"] and set(cs["not_identified"]) == set(CURRENT_GAIN_EFFECTS), cs
    san = ev["sanity"]
    unc = san["gain_uncertainty"]
    assert unc == cs["gain_uncertainty"] > cs["allowed"]
    for k, c in san["coulomb_comparison"].items():
        allow = c["allowed"] + unc * max(abs(c["weak_form"]), abs(c["regression"]))
        true = truth["rig"][k]
        assert abs(c["weak_form"] - true) <= allow and abs(c["regression"] - true) <= allow
    assert ev["floor_ratio_interpolated"] is not None
    assert ev["floor_ratio"] == min(ev["floor_ratio_held"], ev["floor_ratio_interpolated"])
    assert ev["floor_ratio"] <= FLOOR_RATIO_OK, ev["final_fit"]
    # the longer windows read one gain, of 1 (the plant's): the gain-type candidates are
    # fitted there and none is named
    assert cs["long_windows_fit"], cs
    assert cs["scale_long_windows"] == pytest.approx(1.0, abs=cs["allowed"]), cs
    assert res.verdict == "nothing_missing", san["flags"]


def test_aliased_gain_error_is_named_on_the_longer_windows(tmp_path_factory):
    # the same log with an 8 % force-constant error: refused on the own windows (0.70 there),
    # but the windows twice and three times as long read one gain, so the gain-type
    # candidates are fitted and gated there: the error is named with its scale
    res, truth = _diagnosis(tmp_path_factory, "light-1k-dec5-obs2", "S9")
    cs = res.evidence["current_sampling"]
    assert set(cs["not_identified"]) == set(CURRENT_GAIN_EFFECTS), cs
    assert cs["long_windows_fit"], cs
    assert abs(cs["scale_longest_windows"] - cs["scale_long_windows"]) <= cs["allowed"], cs
    err = 1.0 - truth["parameters"]["scale"]
    assert res.findings and res.findings[0].effect == "force_constant_error", res.findings
    assert 1.0 - res.findings[0].parameters["scale"] == pytest.approx(err, rel=0.3)


def test_log_of_every_command_keeps_the_held_floor(tmp_path_factory):
    res, _truth = _diagnosis(tmp_path_factory, "light-1k-obs1", "N0")
    ev = res.evidence
    assert ev["floor_ratio_interpolated"] is None
    assert ev["floor_ratio"] == ev["floor_ratio_held"]
