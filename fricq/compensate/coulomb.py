"""Coulomb model compensation (seed section 4.2.1, eq. 4.1).

The compensator adds the asymmetric Coulomb friction of the measured velocity::

    u_f = Fc_pos   if v > 0
    u_f = -Fc_neg  if v < 0
    u_f = 0        if v = 0

``v`` is the observer velocity, so ``u_f`` keeps the sign of the last motion while the
cart is stuck (the filtered derivative decays but does not vanish); the seed notes that
Coulomb compensation alone does not break the cart away.
"""

from __future__ import annotations

import numpy as np

from fricq.compensate.base import Compensator, friction_settings, parameter_array
from fricq.physics import _kernels as _ck
from fricq.rig import FrictionParams, Mechanics

__all__ = ["CoulombCompensator"]


class CoulombCompensator(Compensator):
    """Seed eq. 4.1: ``u_f = Fc± sgn(v)`` [N], returned by :meth:`step` in [A]."""

    __slots__ = ()
    TUNABLE = {"Fc_pos": (0.0, 2.0), "Fc_neg": (0.0, 2.0)}

    @classmethod
    def from_model(cls, params: FrictionParams, mechanics: Mechanics, *,
                   Fc_pos: float | None = None,
                   Fc_neg: float | None = None) -> CoulombCompensator:
        """Build the compensator from a friction model.

        Parameters
        ----------
        params : FrictionParams
            The model (an identify result, or a rig's ``[friction]``).
        mechanics : Mechanics
            Supplies ``beta`` [N/A].
        Fc_pos, Fc_neg : float, optional
            Coulomb levels [N] instead of the model's.

        Returns
        -------
        CoulombCompensator

        Raises
        ------
        UsageError
            If a level is negative or not a number.
        """
        s = friction_settings("coulomb", params, ("Fc_pos", "Fc_neg"),
                              {"Fc_pos": Fc_pos, "Fc_neg": Fc_neg})
        return cls(name="coulomb", code=_ck.COMP_COULOMB, cp=parameter_array(_ck.N_COULOMB, s),
                   cs=np.zeros(1),
                   beta=mechanics.beta, settings=s)
