"""LuGre model compensation with an observer (seed section 4.2.3, eqs. 4.2-4.3).

The observer of Canudas de Wit, Olsson, Astrom & Lischinsky (1995) is a copy of the LuGre
model (seed eqs. 2.24-2.26) driven by the measured velocity, with a correction ``k e``::

    dz/dt = v - |v| z / g(v) - k e
    g(v)  = [Fc + (Fs - Fc) exp(-(v / vs)^2)] / sigma0         (per direction)
    u_f   = sigma0 z + sigma1 dz/dt + Fv v                      (eps = Fv, the seed's Fv)

The seed takes the controller output as the error, ``e = -K X = u_c`` [N], low-passed by a
first-order Butterworth of normalised cut-off 0.2e-3: normalised to the Nyquist frequency
of the 2 kHz controller that is 0.2 Hz (``cutoff_hz``). So ``k`` is in m/(N s). Seed
choices: ``DV = 0.004 m/s``, ``vs = DV / 0.6``, ``sigma0 = 1100 N/m``,
``sigma1 = 2 sqrt(sigma0) = 66.33 N s/m``, ``k = 0.05`` (``k = 0.15`` was unstable on the
rig, Table 4.1(b)). ``Fs, Fc, Fv`` are the Karnopp model's.

``z`` is advanced by the exact solution of its equation for ``v`` and ``e`` held over the
tick (see :func:`fricq.physics._kernels.lugre_observer_step`).
"""

from __future__ import annotations

import math

import numpy as np

from fricq.compensate.base import Compensator, friction_settings, number, parameter_array
from fricq.physics import _kernels as _ck
from fricq.rig import FrictionParams, Mechanics

__all__ = ["LuGreObserver", "SEED_K_OBSERVER", "SEED_CUTOFF_HZ"]

#: Seed observer gain k [m/(N s)] (Table 4.1(b)).
SEED_K_OBSERVER = 0.05
#: Seed error filter: normalised cut-off 0.2e-3 at the 1 kHz Nyquist of 2 kHz [Hz].
SEED_CUTOFF_HZ = 0.2e-3 * 1000.0

_KEYS = ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg")


class LuGreObserver(Compensator):
    """Seed eqs. 4.2-4.3: LuGre friction estimate from an observer of ``z`` [N -> A]."""

    __slots__ = ()
    TUNABLE = {"sigma0": (0.1, 10.0), "k": (0.0, 3.0)}

    @classmethod
    def from_model(cls, params: FrictionParams, mechanics: Mechanics, *,
                   Fs_pos: float | None = None, Fs_neg: float | None = None,
                   Fc_pos: float | None = None, Fc_neg: float | None = None,
                   Fv_pos: float | None = None, Fv_neg: float | None = None,
                   vs: float | None = None, sigma0: float | None = None,
                   sigma1: float | None = None, k: float = SEED_K_OBSERVER,
                   cutoff_hz: float = SEED_CUTOFF_HZ) -> LuGreObserver:
        """Build the observer from a friction model.

        Parameters
        ----------
        params : FrictionParams
            The model; its ``vs``, ``sigma0`` and ``sigma1`` are used unless given (an
            identify model gets ``vs = DV / 0.6``, see :func:`fricq.compensate.load_model`).
        mechanics : Mechanics
            Supplies ``beta`` [N/A].
        Fs_pos, Fs_neg, Fc_pos, Fc_neg : float, optional
            Static and Coulomb levels [N]; ``Fc`` must be > 0 (``g(v)`` divides by it).
        Fv_pos, Fv_neg : float, optional
            Viscous coefficients [N s/m] (the seed's ``eps``).
        vs : float, optional
            Stribeck velocity [m/s], > 0.
        sigma0 : float, optional
            Bristle stiffness [N/m], > 0.
        sigma1 : float, optional
            Bristle damping [N s/m]. Default: the model's ratio ``sigma1 / sqrt(sigma0)``
            times ``sqrt(sigma0)``, so a new ``sigma0`` keeps the seed's
            ``sigma1 = 2 sqrt(sigma0)`` rule of Table 4.1(a).
        k : float
            Observer gain [m/(N s)].
        cutoff_hz : float
            Cut-off of the error filter [Hz], > 0 and below the controller's Nyquist.

        Returns
        -------
        LuGreObserver

        Raises
        ------
        UsageError
            If a value is out of range or not a number.
        """
        given = {"Fs_pos": Fs_pos, "Fs_neg": Fs_neg, "Fc_pos": Fc_pos, "Fc_neg": Fc_neg,
                 "Fv_pos": Fv_pos, "Fv_neg": Fv_neg}
        s: dict[str, float] = friction_settings("lugre", params, _KEYS, given)
        for key in ("Fc_pos", "Fc_neg"):
            number("lugre", key, s[key], minimum=0.0, strict=True)
        s["vs"] = number("lugre", "vs", params.vs if vs is None else vs, minimum=0.0,
                         strict=True)
        s0 = number("lugre", "sigma0", params.sigma0 if sigma0 is None else sigma0,
                    minimum=0.0, strict=True)
        if sigma1 is None:
            ratio = params.sigma1 / math.sqrt(params.sigma0) if params.sigma0 > 0 else 2.0
            sigma1 = ratio * math.sqrt(s0)
        s["sigma0"] = s0
        s["sigma1"] = number("lugre", "sigma1", sigma1, minimum=0.0)
        s["k"] = number("lugre", "k", k)
        s["cutoff_hz"] = number("lugre", "cutoff_hz", cutoff_hz, minimum=0.0, strict=True)
        cp = parameter_array(_ck.N_LUGRE, s)
        cp[_ck.LU_VS], cp[_ck.LU_S0], cp[_ck.LU_S1] = s["vs"], s["sigma0"], s["sigma1"]
        cp[_ck.LU_K], cp[_ck.LU_FC_HZ] = s["k"], s["cutoff_hz"]
        return cls(name="lugre", code=_ck.COMP_LUGRE, cp=cp, cs=np.zeros(_ck.N_LUGRE_STATE),
                   beta=mechanics.beta, settings=s)
