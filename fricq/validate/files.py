"""Validate models given by their files against a log file: what ``fricq validate`` runs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fricq.io import read_log
from fricq.rig import FrictionParams, Rig, load_rig
from fricq.validate.compare import Mode, ValidationResult, validate_models
from fricq.validate.models import load_models

__all__ = ["ValidationRun", "load_model_files", "validate_log"]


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
        """JSON-ready: the log, the loop mode and each model's measures by name."""
        return {"source": self.source, "mode": self.results[0].mode,
                "models": {r.model: r.to_dict() for r in self.results}}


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
