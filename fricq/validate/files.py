"""Validate models given by their files against a log file: what ``fricq validate`` runs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from fricq.io import read_log
from fricq.rig import FrictionParams, Rig, load_rig
from fricq.units import axis_units
from fricq.validate.compare import Mode, ValidationResult, validate_models
from fricq.validate.models import load_models

__all__ = ["ValidationRun", "load_model_files", "measure_units", "validate_log"]


@dataclass(frozen=True)
class ValidationRun:
    """Every model of :func:`validate_log` against one log.

    Attributes
    ----------
    source : str
        The log's file.
    rig : Rig
        The rig the models were simulated on.
    results : tuple of ValidationResult
        One per model, in the order the files list them.
    """

    source: str
    rig: Rig
    results: tuple[ValidationResult, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the log, the loop mode, the units of the measures (a rotary joint's
        positions are rad, its friction N m) and each model's measures by name."""
        return {"source": self.source, "mode": self.results[0].mode,
                "units": measure_units(self.rig),
                "models": {r.model: r.to_dict() for r in self.results}}


def measure_units(rig: Rig) -> dict[str, str]:
    """The unit of each number in :meth:`ValidationResult.to_dict` on `rig` (SI of its
    coordinate: m and N on a cart or an axis, rad and N m on a rotary joint)."""
    u = axis_units(rig.mechanics.kind)
    friction = {f.name: u.of(f.name) for f in fields(FrictionParams) if u.of(f.name)}
    return {**{k: u.position for k in ("amplitude_x", "stick_low_x", "stick_high_x",
                                        "rmse_x", "kstep_rmse_x")},
            "period_s": "s", "kstep_s": "s", "fit_x_pct": "%", "fit_theta_pct": "%",
            "stick_fraction": "1", **{f"friction.{k}": v for k, v in friction.items()}}


def load_model_files(paths: Sequence[Path | str]) -> dict[str, FrictionParams]:
    """The models of every file, in order; a name repeated across files is prefixed by
    its file's stem (``fit/karnopp_ls``)."""
    out: dict[str, FrictionParams] = {}
    for path in map(Path, paths):
        for name, model in load_models(path).items():
            key = name if name not in out else f"{path.name.split('.')[0]}/{name}"
            out[key] = model
    return out


def validate_log(log: Path | str, model_paths: Sequence[Path | str], *,
                 rig_path: Path | str | None = None, map_path: Path | str | None = None,
                 mode: Mode = "auto") -> ValidationRun:
    """Read the rig file, the model files and the log, and validate every model on it
    (:func:`fricq.validate.validate_models`).

    Parameters
    ----------
    log : path
        The recording (any format :func:`fricq.io.read_log` reads).
    model_paths : sequence of path
        identify JSON, friction JSON or rig TOML files.
    rig_path : path, optional
        Rig TOML file (None: the seed's rig).
    map_path : path, optional
        Mapping TOML for the log's columns and units.
    mode : {"auto", "closed", "open"}
        As for :func:`fricq.validate.validate`.

    Raises
    ------
    RigError, InputError
        For a rig or model file, or a log, that cannot be used.
    """
    rig = load_rig(rig_path)
    models = load_model_files(model_paths)
    rec = read_log(log, map_path)
    return ValidationRun(rec.source, rig, validate_models(rec, rig, models, mode=mode))
