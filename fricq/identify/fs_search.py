"""Static friction for the Karnopp model by simulation (seed eq. 3.11, alternative d).

With ``Fc±, Fv±, DV`` from the regression, search ``Fs±`` so that the cart velocity of a
Karnopp simulation driven by the measured push matches the measured velocity::

    Fs = argmin sum_t [v(t) - v_sim(lambda, DV, Fs, t)]^2

The cart alone is simulated (:func:`fricq.physics.simulate_cart_velocity`), driven by the
push ``F_e + F_rod`` of the recording at the analysis rate, restarted at rest where each
measured slow phase begins (multiple shooting: a free run over the whole record drifts out
of step after the first mistimed break-away, and the cost surface turns ragged). Each
direction's ``Fs`` is a bounded 1-D search, alternated twice because the two interact
through the stick phases.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import scipy.optimize

from fricq._typing import BoolArray, FloatArray, IntArray
from fricq.identify.base import Prepared
from fricq.physics import rod_terms, simulate_cart_velocity
from fricq.rig import FrictionParams, Mechanics

__all__ = ["search_static_friction"]


def search_static_friction(
    p: Prepared, mech: Mechanics, params: dict[str, float], *, max_ratio: float = 3.0,
    n_sub: int = 20, slow_fraction: float = 0.02, n_grid: int = 13,
    max_duration_s: float = 60.0,
) -> dict[str, Any]:
    """Return ``{"Fs_pos", "Fs_neg", "velocity_rmse", "n_sim_calls"}`` (N, m/s) and per
    side ``Fs_<side>_interval`` (95 %, N), ``Fs_<side>_supported`` (the interval excludes
    ``Fs = Fc``: the record shows static friction above the Coulomb level) and
    ``n_breakaways_<side>`` (the independent pieces the interval counts).

    Parameters
    ----------
    p : Prepared
        The recording prepared for the regression.
    mech : Mechanics
        The rig's mechanics.
    params : dict
        ``Fc_pos, Fc_neg, Fv_pos, Fv_neg, DV`` (and ``M`` if estimated).
    max_ratio : float
        Upper bound of the search, ``Fs <= max_ratio Fc``.
    slow_fraction : float
        A slow phase is where ``|v|`` is below this fraction of the top speed; the
        simulation restarts at rest where one begins.
    n_grid : int
        Grid points of the coarse search per direction.
    max_duration_s : float
        The search uses at most this much of the record [s], from its middle: about a
        hundred simulations run, and a minute of limit cycle holds dozens of break-aways.
    """
    n_max = int(max_duration_s * p.fs)
    if p.t.size > n_max:
        k0 = (p.t.size - n_max) // 2
        p = replace(p, **{name: getattr(p, name)[k0: k0 + n_max]
                          for name in ("t", "i", "x", "theta", "v", "a", "omega")})
    m_rod, f_rod = rod_terms(mech, p.theta, p.omega, pivot=False)
    push = mech.beta * p.i + f_rod
    m_eff = params.get("M", mech.M) + m_rod
    dt = 1.0 / p.fs
    fc = {s: max(params[f"Fc_{s}"], 1e-9) for s in ("pos", "neg")}
    fr = FrictionParams(model="karnopp", Fc_pos=fc["pos"], Fc_neg=fc["neg"],
                        Fs_pos=fc["pos"], Fs_neg=fc["neg"],
                        Fv_pos=max(params["Fv_pos"], 0.0), Fv_neg=max(params["Fv_neg"], 0.0),
                        DV=params["DV"])
    slow = np.abs(p.v) < slow_fraction * float(np.max(np.abs(p.v)))
    starts = np.flatnonzero(slow[1:] & ~slow[:-1]) + 1
    v_reset = np.full(p.v.size, np.nan)
    v_reset[starts] = 0.0
    calls = [0]

    def cost(f: FrictionParams) -> float:
        calls[0] += 1
        v_sim = simulate_cart_velocity(f, push, m_eff, dt=dt, n_sub=n_sub, v0=float(p.v[0]),
                                       v_reset=v_reset)
        return float(np.mean((p.v - v_sim) ** 2))

    profile: dict[str, tuple[FloatArray, FloatArray]] = {}
    for _ in range(2):
        for side in ("pos", "neg"):
            key = f"Fs_{side}"

            def along(fs: float, k: str = key, base: FrictionParams = fr) -> float:
                return cost(replace(base, **{k: fs}))  # type: ignore[arg-type]

            # a grid first: where Fs is too high the cart never breaks free and the cost is
            # flat, which a golden-section search cannot climb out of
            grid = np.linspace(fc[side], max_ratio * fc[side], n_grid)
            costs = np.array([along(g) for g in grid])
            best = int(np.argmin(costs))
            lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, n_grid - 1)]
            res = scipy.optimize.minimize_scalar(along, bounds=(lo, hi), method="bounded",
                                                 options={"xatol": 1e-3 * fc[side]})
            fr = replace(fr, **{key: float(res.x)})  # type: ignore[arg-type]
            profile[side] = (np.append(grid, float(res.x)), np.append(costs, float(res.fun)))
    out: dict[str, Any] = {"Fs_pos": fr.Fs_pos, "Fs_neg": fr.Fs_neg,
                           "velocity_rmse": float(np.sqrt(cost(fr))), "n_sim_calls": calls[0]}
    for side in ("pos", "neg"):
        n_eff = _breakaways(p.v, slow, starts, side)
        lo, hi, supported = _profile_interval(*profile[side], n_eff=n_eff, fc=fc[side])
        out |= {f"Fs_{side}_interval": [lo, hi], f"Fs_{side}_supported": supported,
                f"n_breakaways_{side}": n_eff}
    return out


#: chi-square(1) 95 % quantile: the likelihood-ratio bound of a one-parameter interval.
_CHI2_1_95 = 3.841


def _breakaways(v: FloatArray, slow: BoolArray, starts: IntArray, side: str) -> int:
    """Slow phases after which the motion leaves in direction `side`: the independent
    break-aways (each restart is one) that inform ``Fs`` of that side."""
    moving = np.flatnonzero(~slow)
    if moving.size == 0:
        return 0
    nxt = np.searchsorted(moving, starts)
    nxt = nxt[nxt < moving.size]
    sign = np.sign(v[moving[nxt]])
    return int(np.count_nonzero(sign > 0 if side == "pos" else sign < 0))


def _profile_interval(fs: FloatArray, cost: FloatArray, *, n_eff: int, fc: float
                      ) -> tuple[float, float, bool]:
    """95 % interval [N] of ``Fs`` from the cost profile, and whether it excludes ``Fc``.

    The mean squared velocity error is read as a Gaussian likelihood over `n_eff`
    independent pieces (the break-aways: the errors within one restart segment are one
    correlated lump): ``Fs`` values with ``n_eff ln(cost / cost_min) <= 3.84`` stay in.
    The interval reaches to the next grid point outside (the profile is sampled), and to
    ``Fc`` itself when the profile never leaves the bound on that side.
    """
    order = np.argsort(fs)
    fs, cost = fs[order], cost[order]
    c_min = float(np.min(cost))
    if n_eff < 2 or not c_min > 0:
        return float(fs[0]), float(fs[-1]), False
    inside = n_eff * np.log(cost / c_min) <= _CHI2_1_95
    idx = np.flatnonzero(inside)
    lo, hi = max(int(idx[0]) - 1, 0), min(int(idx[-1]) + 1, fs.size - 1)
    # a plain bool: a numpy one is not JSON (`identify --json` died on BAM and DFKI logs)
    supported = not bool(inside[0]) and bool(fs[0] <= fc * (1 + 1e-9))
    return float(fs[lo]) if supported else float(fc), float(fs[hi]), supported
