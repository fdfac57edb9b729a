"""Model validation: simulate the rig with a friction model and lay it over a recording.

:func:`validate` re-creates a recording's conditions (closed loop from its initial state, or
open loop driven by its current), and returns a :class:`ValidationResult` with the measures
a control engineer reads: fit % of x and theta, limit-cycle amplitude and period, stick
positions and stick fraction, and both trajectories for the figures. :func:`load_models`
reads the models from an identify output or a rig file; :func:`validate_log` does it all
from the files' paths (what ``fricq validate`` runs). See ``docs/validation.md``.
"""

from fricq.validate.compare import (
    Pair,
    ValidationResult,
    ValidationTrajectory,
    validate,
    validate_models,
)
from fricq.validate.files import ValidationRun, load_model_files, validate_log
from fricq.validate.measures import (
    StickPhases,
    amplitude,
    fit_percent,
    oscillation_period,
    stick_phases,
)
from fricq.validate.models import load_models

__all__ = [
    "Pair",
    "StickPhases",
    "ValidationResult",
    "ValidationRun",
    "ValidationTrajectory",
    "amplitude",
    "fit_percent",
    "load_model_files",
    "load_models",
    "oscillation_period",
    "stick_phases",
    "validate",
    "validate_log",
    "validate_models",
]
