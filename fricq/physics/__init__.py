"""Physics core: friction models, cart-pendulum mechanics and the simulator.

The names below load on first use (PEP 562), so ``from fricq.physics.cartpole import ...``
does not pull in numba and the simulator: ``fricq rig show`` starts in a fraction of a
second.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from fricq._lazy import lazy_exports

if TYPE_CHECKING:
    from fricq.physics.cartpole import (
        closed_loop_poles,
        hanging_period,
        holding_force,
        linearise,
        lqr_gains,
        place_gains,
        rod_terms,
    )
    from fricq.physics.friction import FrictionModel, FrictionParams, friction_model
    from fricq.physics.simulate import (
        BatchResult,
        RampProfile,
        SimulationResult,
        simulate,
        simulate_batch,
        simulate_cart_velocity,
    )

_WHERE = {
    "closed_loop_poles": "cartpole", "hanging_period": "cartpole",
    "holding_force": "cartpole", "linearise": "cartpole", "lqr_gains": "cartpole",
    "place_gains": "cartpole", "rod_terms": "cartpole",
    "FrictionModel": "friction", "FrictionParams": "friction", "friction_model": "friction",
    "BatchResult": "simulate", "RampProfile": "simulate", "SimulationResult": "simulate",
    "simulate": "simulate", "simulate_batch": "simulate",
    "simulate_cart_velocity": "simulate",
}

__all__ = [
    "BatchResult",
    "FrictionModel",
    "FrictionParams",
    "RampProfile",
    "SimulationResult",
    "closed_loop_poles",
    "friction_model",
    "hanging_period",
    "holding_force",
    "linearise",
    "lqr_gains",
    "place_gains",
    "rod_terms",
    "simulate",
    "simulate_batch",
    "simulate_cart_velocity",
]


__getattr__, __dir__ = lazy_exports(__name__, _WHERE, __all__)


class _Physics(types.ModuleType):
    # ``simulate`` names both a submodule and its main function; importing the submodule
    # binds the module over the package attribute. Keep the function there, as the eager
    # ``from fricq.physics.simulate import simulate`` of earlier versions did.
    @property
    def simulate(self) -> Any:
        return importlib.import_module("fricq.physics.simulate").simulate

    @simulate.setter
    def simulate(self, _value: Any) -> None:
        pass


sys.modules[__name__].__class__ = _Physics
