"""numba start-up without SciPy: call :func:`light_numba_start` before the first compiled call.

The first compile or cache load of any numba function imports ``numba.np.arraymath``,
whose module-level BLAS probe (``numba.np.linalg.ensure_blas``) imports
``scipy.linalg.cython_blas``, i.e. all of ``scipy.linalg`` and the array-API layer it pulls
in: about 200 modules and 0.3-0.7 s on a 2-core machine, paid by every command that runs a
kernel, although the kernels use no BLAS. :func:`light_numba_start` runs that probe against
a placeholder module when the real ``cython_blas`` is on disk (SciPy is a dependency of
fricq, so the probe's answer is known), then removes the placeholder: a later ``import
scipy.linalg`` (or a kernel that does use BLAS) imports the real module as usual.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path

__all__ = ["light_numba_start"]

_PROBED = ("scipy.linalg", "scipy.linalg.cython_blas")


def light_numba_start() -> None:
    """Import ``numba.np.arraymath`` without importing ``scipy.linalg`` (idempotent)."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    try:
        import scipy  # numba imports it anyway (its version check)
    except ImportError:
        return
    linalg = Path(scipy.__file__).parent / "linalg"
    if not any(linalg.glob("cython_blas.*")):
        return  # let numba find out for itself
    for name in _PROBED:
        sys.modules[name] = types.ModuleType(name)
    try:
        import numba.np.arraymath  # noqa: F401  (its BLAS probe meets the placeholders)
    finally:
        for name in _PROBED:
            del sys.modules[name]
