"""Karnopp model compensation (seed section 4.2.2, the model of eqs. 2.21-2.23).

The compensator adds the Karnopp friction of the measured state::

    u_f = Fc_pos + Fv_pos v                  if v >= DV
    u_f = -Fc_neg + Fv_neg v                 if v <= -DV
    u_f = clamp(F_h, -Fs_neg, Fs_pos)        if |v| < DV

Inside the zero-velocity band the model's friction balances the force that would
accelerate the cart; the seed tests the motor force, fricq the holding force
``F_h = u_c + F_rod(theta, thetadot)``: the controller's push corrected by the rod's
reaction (docs/models.md, :func:`fricq.physics.holding_force`; the compensator's own
output is left out of ``F_h``, which would otherwise be an algebraic loop). So a push
below break-away is doubled and a larger one gets the full static level, which breaks the
cart away at the velocity reversal (seed Fig. 4.5).
"""

from __future__ import annotations

import numpy as np

from fricq.compensate.base import Compensator, friction_settings, number, parameter_array
from fricq.physics import _kernels as _ck
from fricq.rig import FrictionParams, Mechanics

__all__ = ["KarnoppCompensator"]

_KEYS = ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg")


class KarnoppCompensator(Compensator):
    """Seed eqs. 2.21-2.23 as a compensator, stick test on the holding force [N -> A]."""

    __slots__ = ()
    TUNABLE = {"Fc_pos": (0.25, 2.0), "Fc_neg": (0.25, 2.0), "Fs_pos": (0.25, 2.0),
               "Fs_neg": (0.25, 2.0)}

    @classmethod
    def from_model(cls, params: FrictionParams, mechanics: Mechanics, *,
                   Fs_pos: float | None = None, Fs_neg: float | None = None,
                   Fc_pos: float | None = None, Fc_neg: float | None = None,
                   Fv_pos: float | None = None, Fv_neg: float | None = None,
                   DV: float | None = None) -> KarnoppCompensator:
        """Build the compensator from a friction model.

        Parameters
        ----------
        params : FrictionParams
            The model (an identify result, or a rig's ``[friction]``).
        mechanics : Mechanics
            Rod mass, length, inertia, gravity and pivot friction for the rod's reaction in
            the stick test, and ``beta`` [N/A].
        Fs_pos, Fs_neg, Fc_pos, Fc_neg : float, optional
            Static and Coulomb levels [N] instead of the model's.
        Fv_pos, Fv_neg : float, optional
            Viscous coefficients [N s/m].
        DV : float, optional
            Half-width of the zero-velocity band [m/s].

        Returns
        -------
        KarnoppCompensator

        Raises
        ------
        UsageError
            If a value is negative or not a number.
        """
        given = {"Fs_pos": Fs_pos, "Fs_neg": Fs_neg, "Fc_pos": Fc_pos, "Fc_neg": Fc_neg,
                 "Fv_pos": Fv_pos, "Fv_neg": Fv_neg}
        s: dict[str, float] = friction_settings("karnopp", params, _KEYS, given)
        s["DV"] = number("karnopp", "DV", params.DV if DV is None else DV, minimum=0.0)
        cp = parameter_array(_ck.N_KARNOPP, s)
        mech = mechanics
        cp[_ck.KA_DV] = s["DV"]
        cp[_ck.KA_M], cp[_ck.KA_L], cp[_ck.KA_J], cp[_ck.KA_G] = mech.m, mech.L, mech.J, mech.g
        cp[_ck.KA_PIV_B], cp[_ck.KA_PIV_C] = mech.pivot_viscous, mech.pivot_coulomb
        return cls(name="karnopp", code=_ck.COMP_KARNOPP, cp=cp, cs=np.zeros(1),
                   beta=mechanics.beta, settings=s)
