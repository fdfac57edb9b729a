"""The planted-effect benchmark's scorer (``benchmarks/diagnose/planted.py``): an effect
named as its exact confound is scored on the parameter the confound implies."""

import pytest

planted = pytest.importorskip("benchmarks.diagnose.planted")


def _summary(*findings: dict) -> dict:
    return {"findings": [{"alternatives": [], "alternative_parameters": {}, **f}
                         for f in findings], "fc_weak": 1.0}


def test_payload_named_as_a_force_constant_error_scores_the_implied_mass():
    # M = 95 kg read with a drive scale 0.8 is the record of M / 0.8 = 118.75 kg
    s = _summary({"effect": "force_constant_error", "parameters": {"scale": 0.8}})
    sc = planted.score("payload_mass", {"delta_M": 25.0}, s, None, inertia=95.0)
    assert sc["named_first"] and sc["named_first_new"]
    assert sc["value"] == pytest.approx(23.75)
    assert sc["error_pct"] == pytest.approx(-5.0)


def test_force_constant_error_named_as_a_payload_scores_the_implied_scale():
    s = _summary({"effect": "payload_mass", "parameters": {"delta_M": 0.25}})
    sc = planted.score("force_constant_error", {"one_minus_scale": 0.2}, s, None,
                       inertia=1.0)
    assert sc["named_first"]
    assert sc["value"] == pytest.approx(0.2)  # s = 1 / 1.25


def test_other_effects_are_not_confounds():
    s = _summary({"effect": "cable_spring", "parameters": {"k": 10.0, "x0": 0.0}})
    sc = planted.score("payload_mass", {"delta_M": 25.0}, s, None, inertia=95.0)
    assert not sc["named_first"] and sc["value"] is None
    # without the inertia the confound is named but its parameter is not scored
    s = _summary({"effect": "force_constant_error", "parameters": {"scale": 0.8}})
    sc = planted.score("payload_mass", {"delta_M": 25.0}, s, None)
    assert sc["named_first"] and sc["value"] is None
