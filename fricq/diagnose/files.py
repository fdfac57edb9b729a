"""Diagnose logs given by their files: what ``fricq diagnose`` runs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from fricq.diagnose.pipeline import DiagnosisResult, diagnose
from fricq.diagnose.rigs import check_diagnosable
from fricq.errors import RigError, UsageError
from fricq.io import read_log
from fricq.rig import load_rig, stated_keys
from fricq.validate import load_models

__all__ = ["diagnose_logs"]


def diagnose_logs(logs: Sequence[Path | str], rig_paths: Sequence[Path | str | None] = (None,),
                  *, map_path: Path | str | None = None, model_path: Path | str | None = None,
                  n_boot: int = 19, null: str = "auto",
                  progress: Callable[[float], None] | None = None) -> DiagnosisResult:
    """Read the rig files, the logs and the baseline model, and :func:`diagnose` them.

    Parameters
    ----------
    logs : sequence of path
        Log files of one rig (any format :func:`fricq.io.read_log` reads).
    rig_paths : sequence of path or None
        One rig TOML file (None: the seed's rig) for every log, or one per log, in order
        (logs of one rig under different controller settings).
    map_path : path, optional
        Mapping TOML for the logs' columns and units.
    model_path : path, optional
        Baseline friction model (identify JSON or rig TOML; its first model); default:
        identified from the logs.
    n_boot, null, progress
        As for :func:`diagnose`.

    Returns
    -------
    DiagnosisResult

    Raises
    ------
    UsageError
        If the number of rig files is neither one nor the number of logs.
    RigError
        For a rig kind the diagnosis does not handle (checked before any log is read) or
        a model file that holds no friction model.
    InputError
        For a log that cannot be read or diagnosed.
    """
    paths = tuple(rig_paths) or (None,)
    if len(paths) not in (1, len(logs)):
        msg = f"{len(paths)} rig files for {len(logs)} logs: give one, or one per log"
        raise UsageError(msg, key="--rig")
    rigs = [load_rig(p) for p in paths]
    for rig in rigs:
        check_diagnosable(rig)
    # a key counts as stated only where every rig file states it
    given = frozenset.intersection(*(stated_keys(p) for p in paths))
    recs = [read_log(log, map_path) for log in logs]
    model = None
    if model_path is not None:
        models = load_models(model_path)
        if not models:
            msg = "holds no friction model"
            raise RigError(msg, key=str(model_path))
        model = next(iter(models.values()))
    return diagnose(recs, rigs[0] if len(rigs) == 1 else rigs, model=model, n_boot=n_boot,
                    progress=progress, given=given, null=null)
