"""The diagnosis figures label a joint's residual as a torque over an angle."""

from pathlib import Path

from fricq.diagnose.pipeline import DiagnosisResult
from fricq.diagnose.plots import axis_labels
from fricq.diagnose.rigs import units
from fricq.rig import load_rig

FIXTURES = Path(__file__).parents[2] / "fixtures" / "realdata"


def _result(rig_path: Path) -> DiagnosisResult:
    rig = load_rig(rig_path)
    return DiagnosisResult(source="log.csv", verdict="unexplained",
                           baseline={"rig_kind": rig.kind, "units": units(rig)},
                           findings=(), minimum_detectable={}, evidence={})


def test_rotary_joint_is_labelled_in_newton_metres_and_radians():
    assert axis_labels(_result(FIXTURES / "bam" / "rig.toml")) == ("joint", "N m", "rad/s",
                                                                  "rad")


def test_linear_axis_is_labelled_in_newtons_and_metres():
    assert axis_labels(_result(FIXTURES / "emps" / "rig.toml")) == ("axis", "N", "m/s", "m")
