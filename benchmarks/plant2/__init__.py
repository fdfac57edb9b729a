"""An independent benchmark plant for ``fricq diagnose`` (see docs/diagnose.md).

It lives under ``benchmarks/``, outside the ``fricq`` package, and imports nothing from
``fricq``: the library can never use it to make its own null or reference, and it can
never borrow the library's plant.
"""

from benchmarks.plant2.cases import CASES, COMBOS, Case, Combo, make, write
from benchmarks.plant2.plant import Chain, PlantRig, simulate

__all__ = ["CASES", "COMBOS", "Case", "Chain", "Combo", "PlantRig", "make", "simulate", "write"]
