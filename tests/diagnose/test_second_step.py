"""The steps after the first finding: a term the plant lacks must not follow a correct one.

Truth is the independent plant's (benchmarks/plant2, case S12: mu |F_drive| on top of its
Coulomb levels and a 0.3 ms current loop between the logged command and the force; it
shares no code with fricq). The load friction read off the logged command leaves a gain
error of about 5 % (its braking quadrant reads the command's rectified chatter, which the
current loop smooths away); its alternative, the force constant, may not follow it, and
nor may that one's exact twin, the payload (a 0.12-0.18 kg one did on 10 of 10 60 s seeds).
"""

from types import SimpleNamespace

import pytest

from fricq.diagnose.pipeline import _confounded
from tests.diagnose.plant2_records import diagnosis as _diagnosis

#: Terms the S12 plant does not hold that came after its load friction (payload 10/10 on
#: heavy-500-obs1, presliding on seed 103)
_NOT_IN_PLANT = {"payload_mass", "force_constant_error", "presliding", "stribeck"}


def test_no_false_term_follows_the_load_friction(tmp_path_factory):
    res, truth = _diagnosis(tmp_path_factory, "heavy-500-obs1", "S12")
    effects = [f.effect for f in res.findings]
    assert effects and effects[0] == "load_dependent_friction", effects
    assert res.findings[0].parameters["mu"] == pytest.approx(truth["parameters"]["mu"], rel=0.3)
    assert not _NOT_IN_PLANT & set(effects[1:]), effects


def _after(*effects: str) -> list:
    return [SimpleNamespace(effect=e) for e in effects]


def test_exact_twins_stand_in_for_each_other():
    # the force constant is the load friction's alternative: neither it nor the mass,
    # which reads the same column through the equation of motion, follows it, either way
    for first, second in (("load_dependent_friction", "payload_mass"),
                          ("load_dependent_friction", "force_constant_error"),
                          ("payload_mass", "load_dependent_friction"),
                          ("cable_spring", "payload_mass")):
        assert _confounded(second, _after(first)), (first, second)


def test_twins_do_not_block_what_is_no_alternative():
    # BAM's planted spring follows its load friction (the spring is no alternative of
    # it); a mass or a gain after a delay, a Stribeck term or cogging is not barred
    for first, second in (("load_dependent_friction", "cable_spring"),
                          ("actuator_delay", "payload_mass"),
                          ("stribeck", "payload_mass"),
                          ("cogging", "force_constant_error")):
        assert not _confounded(second, _after(first)), (first, second)
