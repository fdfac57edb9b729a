"""numba start-up without scipy.linalg (fricq._jit, issue 16 item 2: simulate start-up)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[2]

_PROBE = """
import sys
from fricq.physics.simulate import simulate
from fricq.rig import Rig
simulate(Rig(), duration=0.01)  # loads (or compiles) the kernel
assert "scipy.linalg" not in sys.modules, "kernel start-up imported scipy.linalg"
import numba.np.arraymath as am
assert am._HAVE_BLAS  # numba's own probe answer, as without the placeholder
import numpy as np
from numba import njit
dot = njit(lambda a, b: np.dot(a, b))
assert dot(np.ones(3), np.arange(3.0)) == 3.0  # a BLAS kernel still works
import scipy.linalg
assert scipy.linalg.solve(np.eye(2), np.ones(2)).tolist() == [1.0, 1.0]
print("ok")
"""


def test_kernels_start_without_scipy_linalg_and_blas_still_works() -> None:
    # FRICQ_AOT=0: the numba path (the compiled extension of fricq._aot imports no numba)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "FRICQ_AOT": "0"}
    run = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, capture_output=True,
                         text=True, env=env,
                         timeout=600, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip().endswith("ok")
