"""Friction compensators (METHODS.md section 4) and their evaluation in simulation.

Each compensator is a small object around a numba kernel: ``reset()``, and ``step(x,
theta, v, omega, u_c, T)`` returning the compensation current [A] with no allocation and
no clock, so the simulator and a real-time runner run the same code. Build one from a
friction model with ``COMPENSATORS[name].from_model(params, mechanics, **options)`` or
:func:`make_compensator`. :mod:`.evaluate` compares them with the seed's indices.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

from fricq.compensate.base import DIRECTIONS, Compensator
from fricq.compensate.coulomb import CoulombCompensator
from fricq.compensate.cr import ConstantReinforcement
from fricq.compensate.karnopp import KarnoppCompensator
from fricq.compensate.knocker import Knocker
from fricq.compensate.lugre import LuGreObserver
from fricq.compensate.model import SEED_MODEL, load_model, model_from_dict
from fricq.compensate.none import NoCompensation
from fricq.errors import check_choice
from fricq.rig import FrictionParams, Mechanics

__all__ = [
    "COMPENSATORS",
    "DIRECTIONS",
    "Compensator",
    "ConstantReinforcement",
    "CoulombCompensator",
    "KarnoppCompensator",
    "Knocker",
    "LuGreObserver",
    "NoCompensation",
    "SEED_MODEL",
    "compensator_options",
    "load_model",
    "make_compensator",
    "model_from_dict",
]

#: Registered compensators: name -> class with ``from_model(params, mechanics, **options)``.
COMPENSATORS: dict[str, type[Compensator]] = {
    "none": NoCompensation,
    "coulomb": CoulombCompensator,
    "karnopp": KarnoppCompensator,
    "lugre": LuGreObserver,
    "cr": ConstantReinforcement,
    "knocker": Knocker,
}


def compensator_options(name: str) -> tuple[str, ...]:
    """The keyword options of compensator `name` (those of its ``from_model``)."""
    cls = _lookup(name)
    sig = inspect.signature(cls.from_model)  # type: ignore[attr-defined]
    return tuple(p.name for p in sig.parameters.values() if p.kind is p.KEYWORD_ONLY)


def make_compensator(name: str, params: FrictionParams, mechanics: Mechanics,
                     options: Mapping[str, Any] | None = None) -> Compensator:
    """Build compensator `name` from a friction model, checking the option names.

    Parameters
    ----------
    name : str
        A key of :data:`COMPENSATORS`.
    params : FrictionParams
        The friction model the compensator believes in.
    mechanics : Mechanics
        The rig's mechanics (``beta``; the rod for the Karnopp stick test).
    options : mapping, optional
        Keyword options of the compensator's ``from_model``.

    Raises
    ------
    UsageError
        On an unknown compensator or option name, or a bad option value.
    """
    options = dict(options or {})
    known = compensator_options(name)
    for key in options:
        check_choice("option", key, known, key=f"{name}.{key}")
    comp: Compensator = _lookup(name).from_model(  # type: ignore[attr-defined]
        params, mechanics, **options)
    return comp


def _lookup(name: str) -> type[Compensator]:
    return COMPENSATORS[check_choice("compensator", name, COMPENSATORS)]
