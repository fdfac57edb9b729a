"""Friction models of METHODS.md section 2, asymmetric, behind one interface.

Every model is a :class:`FrictionModel` built from a :class:`~fricq.rig.FrictionParams`.
The force laws themselves live once, in :mod:`fricq.physics._kernels`, so the simulator,
the identification code and the compensators evaluate the same equations.

Sign convention: the friction force ``F`` opposes motion and enters the cart equation as
``(M + m) xdd = F_e - ... - F``; a positive ``F`` opposes motion in +x. Parameters are
positive magnitudes per direction (``_pos`` for motion in +x, ``_neg`` in -x).

Stick test (Karnopp and every model with static friction). At rest the contact supplies
the force that keeps the cart still. Solving the rod equation for ``thetadd`` and
substituting it into the cart equation gives ``M_eff xdd = F_req - F`` with::

    M_eff = (M + m) - m^2 L^2 cos^2(theta) / (J + m L^2)
    F_req = F_e - m L sin(theta) thetadot^2
            + m L cos(theta) (m L g sin(theta) - tau_pivot) / (J + m L^2)

so ``F_req`` — the motor force corrected by the rod's reaction — is the friction that
keeps ``xdd = 0``. The seed tests the motor force ``F_e`` alone; with the rod leaning or
swinging that misjudges the break-away, so fricq uses ``F_req`` (see
:func:`fricq.physics.cartpole.holding_force`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fricq._typing import FloatArray
from fricq.rig import FRICTION_MODELS, FrictionParams

__all__ = [
    "FrictionModel",
    "FrictionParams",
    "friction_model",
    "friction_vector",
]


def friction_vector(params: FrictionParams) -> FloatArray:
    """Return the kernel parameter vector of `params` (layout in ``_kernels``)."""
    return np.array(
        [params.Fs_pos, params.Fs_neg, params.Fc_pos, params.Fc_neg, params.Fv_pos,
         params.Fv_neg, params.DV, params.vs, params.sigma0, params.sigma1],
        dtype=np.float64,
    )


@dataclass(frozen=True, slots=True)
class FrictionModel:
    """A friction law with its parameters.

    Models (``params.model``), with ``s = sgn(v)`` and per-direction parameters:

    - ``coulomb``: ``F = Fc s + Fv v``; at rest any force up to ``Fc`` is held
      (set ``Fv = 0`` for the textbook model).
    - ``coulomb_static``: as coulomb while sliding; at rest the contact holds up to
      ``Fs`` and breaks away at ``Fs sgn(F_req)`` (seed eq. 2.17).
    - ``stribeck``: ``F = [Fc + (Fs - Fc) exp(-(v/vs)^2)] s + Fv v``; stick as above
      (seed eqs. 2.19-2.20).
    - ``karnopp``: ``F = Fc s + Fv v`` for ``|v| >= DV``; inside the band the contact
      supplies the holding force clamped to ``[-Fs_neg, Fs_pos]`` (seed eqs. 2.21-2.23).
    - ``lugre``: ``dz/dt = v - |v| z / g(v)``, ``g(v) = [Fc + (Fs-Fc) exp(-(v/vs)^2)]/sigma0``,
      ``F = sigma0 z + sigma1 dz/dt + Fv v`` (seed eqs. 2.24-2.26); its steady state is the
      Stribeck curve.

    Units: ``v`` [m/s], forces [N].
    """

    params: FrictionParams

    @property
    def code(self) -> int:
        """Kernel code of the model."""
        return FRICTION_MODELS.index(self.params.model)

    @property
    def is_dynamic(self) -> bool:
        """True for models with an internal state (LuGre)."""
        return self.params.model == "lugre"

    def vector(self) -> FloatArray:
        """Kernel parameter vector."""
        return friction_vector(self.params)

    def force(self, v: FloatArray, f_req: FloatArray | float = 0.0) -> FloatArray:
        """Friction force [N] at velocity `v` [m/s] given the holding force `f_req` [N].

        For LuGre this is the steady-state (sliding) force and ``f_req`` is ignored.

        Parameters
        ----------
        v : ndarray of float, shape (n,)
            Cart velocity [m/s].
        f_req : ndarray of float, shape (n,), or float
            Friction that would keep the cart still [N] (used at rest).
        """
        v = np.ascontiguousarray(v, dtype=np.float64).ravel()
        f = np.ascontiguousarray(np.broadcast_to(f_req, v.shape), dtype=np.float64)
        from fricq.physics import _kernels as _k  # numba: only when a force is computed

        return _k.friction_curve(self.code, self.vector(), v, f)

    def sliding(self, v: FloatArray) -> FloatArray:
        """Force-velocity curve while sliding [N]; ``v`` [m/s] must be non-zero."""
        v = np.ascontiguousarray(v, dtype=np.float64).ravel()
        from fricq.physics import _kernels as _k

        p = self.vector()
        return np.array([_k.sliding_force(self.code, p, float(vk)) for vk in v])

    def static_limit(self, direction: float) -> float:
        """Break-away force [N] for a push in the sign of `direction`."""
        from fricq.physics import _kernels as _k

        return float(_k.static_limit(self.code, self.vector(), float(direction)))


def friction_model(params: FrictionParams) -> FrictionModel:
    """Return the :class:`FrictionModel` of `params`."""
    return FrictionModel(params)
