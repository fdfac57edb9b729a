"""The names of the library's choices, importable without numpy.

``fricq <command> --help`` lists them, and the command modules import only this module
until their command runs (start-up, :mod:`fricq.cli`). The library takes its tuples from
here; the one registry that maps names to code, :data:`fricq.identify.METHODS`, is kept
equal to :data:`IDENTIFY_METHODS` by ``tests/cli/test_vocabulary.py``.
"""

from __future__ import annotations

__all__ = ["DEFAULT_METHODS", "IDENTIFY_METHODS", "NULL_KINDS", "REFINE_MODES"]

#: The methods of ``fricq identify``, in the registry's order.
IDENTIFY_METHODS = ("ellipse", "karnopp_ls", "breakaway", "ramp")
#: The methods ``identify`` runs by default.
DEFAULT_METHODS = ("ellipse", "karnopp_ls", "breakaway")
#: ``identify --refine``: none, the k-step refinement with a Stribeck curve, without it.
REFINE_MODES = ("none", "kstep", "kstep_coulomb")
#: Where ``diagnose``'s gate G4 null may come from.
NULL_KINDS = ("auto", "replicates", "block_bootstrap")
