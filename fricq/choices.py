"""The names of the library's choices, importable without numpy.

``fricq <command> --help`` lists them, and the command modules import only this module
until their command runs (start-up, :mod:`fricq.cli`). The library takes its tuples from
here; the registries that map names to code (:data:`fricq.identify.METHODS`,
:data:`fricq.compensate.COMPENSATORS`, :data:`fricq.compensate.evaluate.INDICES`) are kept
equal to these names by ``tests/cli/test_vocabulary.py``.
"""

from __future__ import annotations

__all__ = ["COMPENSATORS", "DEFAULT_METHODS", "IDENTIFY_METHODS", "INDICES", "NULL_KINDS",
           "REFINE_MODES"]

#: The methods of ``fricq identify``, in the registry's order.
IDENTIFY_METHODS = ("ellipse", "karnopp_ls", "breakaway", "ramp")
#: The methods ``identify`` runs by default.
DEFAULT_METHODS = ("ellipse", "karnopp_ls", "breakaway")
#: ``identify --refine``: none, the k-step refinement with a Stribeck curve, without it.
REFINE_MODES = ("none", "kstep", "kstep_coulomb")
#: Where ``diagnose``'s gate G4 null may come from.
NULL_KINDS = ("auto", "replicates", "block_bootstrap")
#: The compensators of ``compensate`` and ``run`` (:data:`fricq.compensate.COMPENSATORS`).
COMPENSATORS = ("none", "coulomb", "karnopp", "lugre", "cr", "knocker")
#: The seed's performance indices ``compensate --tune`` minimises
#: (:data:`fricq.compensate.evaluate.INDICES`).
INDICES = ("angle_iae", "angle_var", "position_iae", "position_var", "control_norm")
