"""The fixture's BAM run as the planted benchmark diagnoses it (shared by the detection
limit tests)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import Rig, load_rig, stated_keys

FIX = Path(__file__).resolve().parents[2] / "fixtures" / "realdata"
#: sin_time_square at servo gain 400
BAM_LOG = FIX / "bam" / "2026-01-15_10h29m37.json"


def calibrated_bam_run() -> tuple[Recording, Rig, frozenset[str]]:
    """The run, its rig under the run's own servo gain with J and mgl calibrated on it
    (``benchmarks/diagnose/planted.py``'s ``calibrated``), and the keys it states."""
    from benchmarks.diagnose.planted import BAM_KP_PER_REGISTER, calibrated

    rig_path = FIX / "bam" / "rig.toml"
    rec = read_log(BAM_LOG, FIX / "bam" / "map.toml")
    rig = load_rig(rig_path)
    kp = float(json.loads(BAM_LOG.read_text())["kp"]) * BAM_KP_PER_REGISTER
    rig = replace(rig, controller=replace(rig.controller, kp=kp))
    given = stated_keys(rig_path)
    rig, _meta = calibrated([rec], rig, given)
    return rec, rig, given | {"rig.J", "rig.mgl"}
