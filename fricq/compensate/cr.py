"""Constant reinforcement (CR, Ivan & Lakshminarayanan 2009; seed section 4.3.1).

A constant push of the static level in the direction the controller wants::

    u_f = gamma sgn(Delta u_cf)                    (seed eq. 4.4, ``direction="delta"``)
    u_f = gamma sgn(u_c)                           (the seed's rig, ``direction="control"``)
    gamma = Is_pos beta = Fs_pos  if the sign is +,  -Fs_neg  if it is -   (eq. 4.5)

``u_cf`` is the controller output resampled to ``fs_filter`` (the seed: 100 Hz; here the
mean of each block of ticks) and low-passed by a Butterworth of order ``order`` and
cut-off ``wn`` normalised to the Nyquist of ``fs_filter`` (Table 4.2: 0.05-0.5, best 0.25);
``Delta u_cf`` is its sample-to-sample change, and the sign is held between samples.
``wn = 0`` takes ``Delta u_c`` tick to tick, unfiltered. The seed found on the rig that the
well-filtered ``Delta u_cf`` changes sign where ``u_c`` crosses zero and replaced it by
``u_c`` itself, with no filter to design: that variant is the default.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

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

__all__ = ["ConstantReinforcement"]


class ConstantReinforcement(Compensator):
    """Seed eqs. 4.4-4.5: ``u_f = Fs± sgn(u_c)`` or ``Fs± sgn(Delta u_cf)`` [N -> A]."""

    __slots__ = ()
    TUNABLE = {"Fs_pos": (0.25, 2.0), "Fs_neg": (0.25, 2.0)}

    @classmethod
    def from_model(cls, params: FrictionParams, mechanics: Mechanics, *,
                   Fs_pos: float | None = None, Fs_neg: float | None = None,
                   amplitude: float = 1.0, direction: str = "control", wn: float = 0.25,
                   fs_filter: float = 100.0, order: int = 4) -> ConstantReinforcement:
        """Build the compensator from a friction model (only ``Fs±`` is used).

        Parameters
        ----------
        params : FrictionParams
            The model; ``gamma = Fs± / beta``.
        mechanics : Mechanics
            Supplies ``beta`` [N/A].
        Fs_pos, Fs_neg : float, optional
            Static levels [N] instead of the model's.
        amplitude : float
            Factor on ``gamma`` (1 = the seed's choice).
        direction : {"control", "delta"}
            Sign of ``u_c`` (the seed's rig) or of ``Delta u_cf`` (eq. 4.4).
        wn : float
            ``delta`` only: filter cut-off normalised to the Nyquist of `fs_filter`,
            ``0 <= wn < 1``; 0 = no filter, tick-to-tick difference.
        fs_filter : float
            ``delta`` only: rate of the resampled controller output [Hz].
        order : int
            ``delta`` only: Butterworth order, 1 to 8.

        Returns
        -------
        ConstantReinforcement

        Raises
        ------
        UsageError
            If a value is out of range.
        """
        s, code = model_free_settings("cr", params, Fs_pos, Fs_neg, amplitude, direction)
        s["wn"] = number("cr", "wn", wn, minimum=0.0)
        s["fs_filter"] = number("cr", "fs_filter", fs_filter, minimum=0.0, strict=True)
        if s["wn"] >= 1.0:
            msg = f"must be below 1 (the Nyquist frequency), got {wn!r}"
            raise UsageError(msg, key="cr.wn")
        if isinstance(order, bool) or order not in range(1, 9):
            msg = f"must be an integer 1 to 8, got {order!r}"
            raise UsageError(msg, key="cr.order")
        s["order"] = int(order)
        sos = (scipy.signal.butter(s["order"], s["wn"], output="sos") if s["wn"] > 0
               else np.zeros((0, 6)))
        cp = parameter_array(_ck.CR_SOS + sos.size,
                             scaled_levels(s))
        cp[_ck.CR_DIR] = code
        cp[_ck.CR_PERIOD] = 1.0 / s["fs_filter"] if s["wn"] > 0 else 0.0
        cp[_ck.CR_NSEC] = sos.shape[0]
        cp[_ck.CR_SOS:] = sos.ravel()
        return cls(name="cr", code=_ck.COMP_CR, cp=cp, cs=np.zeros(_ck.CS_W + 2 * sos.shape[0]),
                   beta=mechanics.beta, settings=s)
