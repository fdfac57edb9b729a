"""What every compensator shares: the object, option checks and the simulator link check.

A compensator is a frozen object around three things the numba kernel
:func:`fricq.physics._kernels.compensator_step` needs: an integer ``code``, a
parameter array ``cp`` and a state array ``cs`` (layouts in that module). The same kernel
runs inside the simulator, once per controller tick, and behind :meth:`Compensator.step`
for a real-time runner, so both execute the same equations. The kernel works in newtons;
:meth:`~Compensator.step` returns amperes (``u_f / beta``), as the motor command is a current.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import UsageError
from fricq.physics import _kernels as _ck

__all__ = ["DIRECTIONS", "Compensator"]

#: Direction rules of the model-free compensators: sign of ``u_c`` or of its change.
DIRECTIONS = {"control": _ck.DIR_CONTROL, "delta": _ck.DIR_DELTA}



@dataclass(frozen=True, slots=True, eq=False)
class Compensator:
    """A friction compensator: kernel code, parameters and state.

    Build one with a subclass's ``from_model(params, mechanics, **options)``; the
    attributes are the kernel's view of it.

    Attributes
    ----------
    name : str
        Registry name (``none``, ``coulomb``, ``karnopp``, ``lugre``, ``cr``, ``knocker``).
    code : int
        Kernel code (``fricq.physics._kernels``).
    cp : ndarray of float
        Parameters in the kernel layout (SI, forces [N]); never reallocated.
    cs : ndarray of float
        State, changed in place by every tick; :meth:`reset` zeroes it.
    beta : float
        Current-to-force constant [N/A] that :meth:`step` divides by.
    settings : dict of str to float or str
        The resolved parameters in SI (what the compensator uses), JSON-ready.
    """

    name: str
    code: int
    cp: FloatArray
    cs: FloatArray
    beta: float
    settings: dict[str, Any]

    #: Parameters :func:`fricq.compensate.tune` varies by default: name -> (low, high)
    #: factors of the resolved setting.
    TUNABLE: ClassVar[dict[str, tuple[float, float]]] = {}

    def reset(self) -> None:
        """Return the compensator to rest (observer state, filters, pulse clock zeroed)."""
        self.cs[:] = 0.0

    def step(self, x: float, theta: float, v: float, omega: float, u_c: float,
             T: float) -> float:
        """Compensation current for one controller tick [A].

        Parameters
        ----------
        x, theta : float
            Measured cart position [m] and rod angle [rad] (0 = upright).
        v, omega : float
            Observer velocities [m/s], [rad/s].
        u_c : float
            Controller force ``-K X`` [N].
        T : float
            Controller period [s] (the only notion of time; no clock is read).

        Returns
        -------
        float
            ``u_f / beta`` [A], to add to the controller's current ``u_c / beta``.
        """
        return float(_ck.compensator_step(self.code, self.cp, self.cs, x, theta, v, omega,
                                          u_c, T)) / self.beta

    def kernel_args(self) -> tuple[int, FloatArray, FloatArray]:
        """``(code, cp, cs)`` for the simulator kernel, after :meth:`reset`.

        Each simulation starts the compensator from rest.
        """
        self.reset()
        return self.code, self.cp, self.cs

    def to_dict(self) -> dict[str, Any]:
        """Name and resolved settings, JSON-ready."""
        return {"name": self.name, **self.settings}


def number(name: str, key: str, value: Any, *, minimum: float | None = None,
           strict: bool = False) -> float:
    """Return `value` as a finite float, or raise a :class:`UsageError` naming ``name.key``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        msg = f"expected a number, got {value!r}"
        raise UsageError(msg, key=f"{name}.{key}")
    out = float(value)
    if not math.isfinite(out):
        msg = f"must be finite, got {value!r}"
        raise UsageError(msg, key=f"{name}.{key}")
    if minimum is not None and (out <= minimum if strict else out < minimum):
        msg = f"must be {'>' if strict else '>='} {minimum:g}, got {value!r}"
        raise UsageError(msg, key=f"{name}.{key}")
    return out


def direction_code(name: str, value: Any) -> float:
    """Kernel code of a direction rule (``control`` or ``delta``)."""
    if value not in DIRECTIONS:
        msg = f"unknown direction {value!r} (known: {', '.join(DIRECTIONS)})"
        raise UsageError(msg, key=f"{name}.direction")
    return DIRECTIONS[value]


def friction_settings(name: str, params: Any, keys: tuple[str, ...],
                      overrides: dict[str, Any]) -> dict[str, float]:
    """The friction parameters `keys` of `params`, each replaced by a non-None override.

    Raises
    ------
    UsageError
        If a value is not a finite number >= 0.
    """
    out = {}
    for key in keys:
        value = overrides.get(key)
        out[key] = number(name, key, getattr(params, key) if value is None else value,
                          minimum=0.0)
    return out


def model_free_settings(name: str, params: Any, Fs_pos: float | None, Fs_neg: float | None,
                        amplitude: float, direction: str) -> tuple[dict[str, Any], float]:
    """Settings shared by CR and the knocker, and the kernel code of `direction`.

    Returns the settings ``Fs_pos, Fs_neg`` [N] (the model's unless given), ``amplitude``
    and ``direction``, and the direction's kernel code.
    """
    s: dict[str, Any] = friction_settings(name, params, ("Fs_pos", "Fs_neg"),
                                          {"Fs_pos": Fs_pos, "Fs_neg": Fs_neg})
    s["amplitude"] = number(name, "amplitude", amplitude, minimum=0.0)
    code = direction_code(name, direction)
    s["direction"] = direction
    return s, code


def scaled_levels(settings: dict[str, Any]) -> dict[str, float]:
    """``Fs±`` times ``amplitude``: the pushes of CR and the knocker [N]."""
    return {k: settings[k] * settings["amplitude"] for k in ("Fs_pos", "Fs_neg")}


_HEAD = {"Fs_pos": _ck.C_FS_POS, "Fs_neg": _ck.C_FS_NEG, "Fc_pos": _ck.C_FC_POS,
         "Fc_neg": _ck.C_FC_NEG, "Fv_pos": _ck.C_FV_POS, "Fv_neg": _ck.C_FV_NEG}


def parameter_array(size: int, settings: dict[str, Any]) -> FloatArray:
    """A zero ``cp`` of `size` with the friction levels of `settings` at their ``C_*`` slots."""
    cp = np.zeros(size)
    for key, slot in _HEAD.items():
        if key in settings:
            cp[slot] = settings[key]
    return cp
