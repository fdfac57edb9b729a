"""Short independent-plant records for the diagnosis tests, written and diagnosed once per
test session (benchmarks/plant2; the full table is ``benchmarks/diagnose/run_plant2.py``).

20 s records and 9 null replicates keep the tests fast; the diagnosis is the CLI's
(``read_log``, ``load_rig``, the keys the rig file states) without the closed-loop check.
"""

import json
from pathlib import Path
from typing import Any

from benchmarks.plant2 import write
from fricq.diagnose import diagnose
from fricq.io import read_log
from fricq.rig import load_rig, stated_keys

DURATION = 20.0
N_BOOT = 9
_CACHE: dict[tuple[Any, ...], Any] = {}


def files(tmp_path_factory: Any, combo: str, case: str, seed: int = 7
          ) -> tuple[Path, Path, Path]:
    """``(csv, truth json, rig toml)`` of one record."""
    key = ("files", combo, case, seed)
    if key not in _CACHE:
        d = tmp_path_factory.mktemp(f"{combo}_{case}")
        _CACHE[key] = write(d, combo, case, seed=seed, duration=DURATION)
    return _CACHE[key]


def diagnosis(tmp_path_factory: Any, combo: str, case: str, seed: int = 7
              ) -> tuple[Any, dict[str, Any]]:
    """``(DiagnosisResult, truth)`` of one record (read only: shared between tests)."""
    key = ("diag", combo, case, seed)
    if key not in _CACHE:
        csv, truth, rig_path = files(tmp_path_factory, combo, case, seed)
        res = diagnose(read_log(csv), load_rig(rig_path), n_boot=N_BOOT, seed=seed,
                       given=stated_keys(rig_path), closed_loop=False)
        _CACHE[key] = (res, json.loads(truth.read_text()))
    return _CACHE[key]
