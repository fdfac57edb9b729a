"""The knocker (Hagglund 2002; seed section 4.3.2, eqs. 4.6-4.8).

Short pulses of the static level, one every ``hk`` seconds, each ``tau`` long::

    u_f = a sgn(u_c(t) - u_c(t_p))   for t_p + hk <= t < t_p + hk + tau   (``direction="delta"``)
    u_f = a sgn(u_c(t))              during the pulses                   (``direction="control"``)
    u_f = 0                          between pulses
    a = Fs_pos if the sign is +,  -Fs_neg if it is -                     (eq. 4.8, a = Is± beta)

``t_p`` is the start of the previous pulse (the seed's eq. 4.7 prints the window as
``t <= t_p + hk + tau``; Hagglund's definition above is what the seed's Fig. 4.10 shows).
Pulses start every ``hk`` from the first tick; the sign is taken at every tick of a pulse,
so it may flip inside one (seed Fig. 4.11(d)). The seed applied the pulses in the direction
of ``u_c`` on the rig, with ``tau = 0.05 s`` (100 samples) and ``hk = 0.10 s``;
Hagglund's rule is ``hk = n tau`` with ``2 <= n <= 5`` (Table 4.3(a)).
"""

from __future__ import annotations

import numpy as np

from fricq.compensate.base import (
    Compensator,
    model_free_settings,
    number,
    parameter_array,
    scaled_levels,
)
from fricq.errors import UsageError
from fricq.physics import _kernels as _ck
from fricq.rig import FrictionParams, Mechanics

__all__ = ["Knocker", "SEED_TAU", "SEED_HK"]

#: Seed pulse width [s] and period [s].
SEED_TAU = 0.05
SEED_HK = 0.10


class Knocker(Compensator):
    """Seed eqs. 4.6-4.8: pulses of ``Fs±`` of width ``tau`` every ``hk`` [N -> A]."""

    __slots__ = ()
    TUNABLE = {"tau": (0.2, 4.0), "n": (0.5, 2.5), "amplitude": (0.5, 2.0)}

    @classmethod
    def from_model(cls, params: FrictionParams, mechanics: Mechanics, *,
                   Fs_pos: float | None = None, Fs_neg: float | None = None,
                   amplitude: float = 1.0, tau: float = SEED_TAU, hk: float | None = None,
                   n: float | None = None, direction: str = "control") -> Knocker:
        """Build the knocker from a friction model (only ``Fs±`` is used).

        Parameters
        ----------
        params : FrictionParams
            The model; ``a = Fs± / beta``.
        mechanics : Mechanics
            Supplies ``beta`` [N/A].
        Fs_pos, Fs_neg : float, optional
            Static levels [N] instead of the model's.
        amplitude : float
            Factor on ``a`` (Table 4.3(b): 0.6 to 1.4).
        tau : float
            Pulse width [s], > 0.
        hk : float, optional
            Time between pulse starts [s], >= `tau`; default ``n tau``, or the seed's
            0.10 s when `n` is not given either.
        n : float, optional
            ``hk / tau`` (Hagglund: 2 to 5); exclusive with `hk`.
        direction : {"control", "delta"}
            Sign of ``u_c`` (the seed's rig) or of ``u_c(t) - u_c(t_p)`` (Hagglund).

        Returns
        -------
        Knocker

        Raises
        ------
        UsageError
            If a value is out of range, or both `hk` and `n` are given.
        """
        s, code = model_free_settings("knocker", params, Fs_pos, Fs_neg, amplitude,
                                      direction)
        s["tau"] = number("knocker", "tau", tau, minimum=0.0, strict=True)
        if hk is not None and n is not None:
            msg = "give hk or n (hk = n tau), not both"
            raise UsageError(msg, key="knocker.hk")
        if n is not None:
            hk = number("knocker", "n", n, minimum=1.0) * s["tau"]
        s["hk"] = number("knocker", "hk", SEED_HK if hk is None else hk, minimum=s["tau"])
        s["n"] = s["hk"] / s["tau"]
        cp = parameter_array(_ck.N_KNOCKER,
                             scaled_levels(s))
        cp[_ck.KN_DIR], cp[_ck.KN_TAU], cp[_ck.KN_HK] = code, s["tau"], s["hk"]
        return cls(name="knocker", code=_ck.COMP_KNOCKER, cp=cp,
                   cs=np.zeros(_ck.N_KNOCKER_STATE), beta=mechanics.beta, settings=s)
