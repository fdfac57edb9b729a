"""Unit conversions at the edges: everything inside fricq is SI.

Each table maps a unit name accepted in mapping files to the factor that turns a value in
that unit into SI. ``counts`` needs an encoder resolution and is handled by
:func:`to_si`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import RigError

__all__ = ["ANGULAR", "LINEAR", "UNITS", "AxisUnits", "axis_units", "to_si"]

@dataclass(frozen=True, slots=True)
class AxisUnits:
    """Names of the SI units a result is stated in, by the rig's coordinate.

    The numbers are the same SI quantities either way; a rotary joint's coordinate is an
    angle, so its "force" is a torque and its "mass" an inertia.
    """

    force: str = "N"
    damping: str = "N s/m"
    speed: str = "m/s"
    position: str = "m"
    mass: str = "kg"
    stiffness: str = "N/m"

    def of(self, name: str) -> str:
        """Unit of friction parameter `name` (``Fc_pos`` -> ``N``; ``""`` if unknown)."""
        family = name.split("_")[0]
        return {"Fc": self.force, "Fs": self.force, "offset": self.force,
                "Fv": self.damping, "DV": self.speed, "vs": self.speed, "M": self.mass,
                "mgl": "N m", "sigma0": self.stiffness, "sigma1": self.damping
                }.get(family, "")


#: A linear axis or a cart (``[rig] kind = "cart"`` or ``"axis"``).
LINEAR = AxisUnits()
#: A rotary joint (``[rig] kind = "rotary"``).
ANGULAR = AxisUnits(force="N m", damping="N m s/rad", speed="rad/s", position="rad",
                    mass="kg m^2", stiffness="N m/rad")


def axis_units(kind: str) -> AxisUnits:
    """:data:`ANGULAR` for a ``rotary`` rig kind, else :data:`LINEAR`."""
    return ANGULAR if kind == "rotary" else LINEAR


#: Accepted units per canonical signal, with the factor to SI (None: needs a resolution).
UNITS: dict[str, dict[str, float | None]] = {
    "t": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    # "rad"/"deg": the coordinate of a rotary joint (rig kind "rotary") is an angle
    "x": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "counts": None, "rad": 1.0,
          "deg": math.pi / 180.0},
    "theta": {"rad": 1.0, "deg": math.pi / 180.0, "counts": None},
    # "V" keeps the number: a voltage-driven axis has beta in N/V instead of N/A.
    # a PWM duty (voltage actuator, input "duty") and a logged torque or force (beta = 1)
    # keep their numbers too
    "i": {"A": 1.0, "mA": 1e-3, "V": 1.0, "duty": 1.0, "N m": 1.0, "N": 1.0},
    "xdot": {"m/s": 1.0, "mm/s": 1e-3, "rad/s": 1.0, "deg/s": math.pi / 180.0},
    "thetadot": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "x_ref": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "counts": None, "rad": 1.0,
              "deg": math.pi / 180.0},
    # drive switched on: a bool, or a number 0 / 1 (fricq.io._assemble refuses others)
    "enable": {"bool": 1.0},
}


def to_si(
    values: FloatArray, signal: str, unit: str, *, resolution: float | None = None
) -> FloatArray:
    """Convert `values` of canonical `signal` from `unit` to SI.

    Parameters
    ----------
    values : ndarray of float, shape (n,)
        Raw values in `unit`.
    signal : str
        Canonical signal name (``t``, ``i``, ``x``, ``theta``, ``xdot``, ``thetadot``).
    unit : str
        One of ``UNITS[signal]``.
    resolution : float, optional
        SI units per count, required when `unit` is ``counts``.

    Returns
    -------
    ndarray of float, shape (n,)
        Values in SI units (s, A, m, rad, m/s, rad/s).

    Raises
    ------
    RigError
        If the unit is unknown for that signal, or ``counts`` lacks a positive resolution.
    """
    table = UNITS.get(signal)
    if table is None or unit not in table:
        known = ", ".join(table) if table else "none"
        msg = f"unknown unit {unit!r} for {signal} (known: {known})"
        raise RigError(msg, key=f"units.{signal}")
    factor = table[unit]
    if factor is None:
        if resolution is None or not (resolution > 0 and math.isfinite(resolution)):
            msg = f"unit 'counts' needs a positive {signal}_resolution in [options]"
            raise RigError(msg, key=f"units.{signal}")
        factor = resolution
    return np.asarray(values, dtype=np.float64) * factor
