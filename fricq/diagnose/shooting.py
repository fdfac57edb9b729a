"""Short-horizon multiple shooting of the cart equation (DIAGNOSE.md 3.2, 3.5, 3.7).

Each segment of ``H`` samples is predicted from a *free* initial state ``(x0, v0)`` fitted
to the segment's own raw positions (two Gauss-Newton steps from a causal start), so nothing
is seeded from a non-causal smoothed state. The cart is driven by the measured push
``beta i + F_rod(theta, omega)`` with the effective mass ``M + M_rod(theta)`` of
:func:`fricq.physics.rod_terms`, and a Karnopp friction with exact stick. The cost is the
mean squared error in encoder counts; its floor under quantisation alone is 1/12.

With ``sigma0 > 0`` the friction is a LuGre bristle model instead (the ``presliding``
candidate): ``dz/dt = v - sigma0 |v| z / g(v)``, ``F = sigma0 z + sigma1 dz/dt + Fv v`` with
``g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2)``, ``sigma1 = 2 sqrt(sigma0 m)`` (critical damping
of the contact) and ``vs`` = :data:`LUGRE_VS`, integrated at :data:`LUGRE_SUBSTEPS` steps
per sample (z implicit, so stiff bristles stay stable).

With ``law="anchor"`` the contact is elasto-plastic instead: while stuck, a critically
damped spring ``F = sigma0 (x - a) + sigma1 v`` to an anchor ``a`` (v implicit), until
that force exceeds the break-away level; sliding, Karnopp's Coulomb and viscous friction;
stuck again where the velocity changes sign, the anchor set so that the spring holds Fc.
A segment that starts below :data:`LUGRE_VS` starts stuck, its spring holding the mean
push of the :data:`ANCHOR_SEED_S` before (the controller's chatter averaged out).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from fricq._typing import FloatArray
from fricq.diagnose.residuals import WeakData
from fricq.physics.cartpole import rod_terms
from fricq.rig import Mechanics

__all__ = ["CartModel", "fit_percent_kstep", "kstep_errors", "no_force", "segment_starts"]

#: Stribeck velocity of the LuGre predictor [m/s] (below the velocity resolution).
LUGRE_VS = 0.005
#: Integration steps per sample of the LuGre predictor.
LUGRE_SUBSTEPS = 4
#: Contact laws of the presliding predictor.
LAWS = ("lugre", "anchor")
#: Time over which the anchor law's stuck start averages the push [s].
ANCHOR_SEED_S = 0.01

ExtraForce = Callable[[FloatArray, FloatArray, np.ndarray], FloatArray]


def no_force(x: FloatArray, _v: FloatArray, _k: np.ndarray) -> FloatArray:
    """The default :attr:`CartModel.extra`: no additional force [N] (recognised by identity,
    so the predictors skip calling it)."""
    return np.zeros_like(x)


@dataclass(frozen=True, slots=True, eq=False)
class CartModel:
    """The cart equation a prediction uses.

    Attributes
    ----------
    Fc_pos, Fc_neg : float
        Coulomb friction per direction [N].
    Fv : float
        Viscous coefficient [N s/m] (for motion in +x; for -x too unless `Fv_neg`).
    Fs_pos, Fs_neg : float
        Break-away force per direction [N].
    current : ndarray, shape (n,)
        Applied current [A] (after delay, lag, saturation).
    beta_scale : float
        Factor on the rig's force constant [-].
    delta_M : float
        Extra cart mass [kg].
    pivot_b, pivot_c : float
        Extra pivot viscous [N m s/rad] and Coulomb [N m] torque.
    extra : callable
        ``extra(x, v, k) -> F`` [N], an additional resisting force at sample `k` (a state-
        dependent one: the predictors then step in numpy; prefer `force`).
    sigma0 : float or ndarray
        Contact stiffness [N/m] of a LuGre or elasto-plastic friction (`law`); 0 (default):
        Karnopp with exact stick. An array gives one stiffness per simulated segment (a
        whole profile in one run).
    Fv_neg : float, optional
        Viscous coefficient for motion in -x [N s/m] (default: `Fv`).
    force : ndarray, shape (n,), optional
        An additional resisting force per sample [N] that depends on time only (the
        accepted weak-form effects): the compiled predictors take it as an array.
    law : {"lugre", "anchor"}
        The contact law at ``sigma0 > 0``: LuGre bristles or an elasto-plastic contact
        (a spring to an anchor while stuck; see the module docstring).
    """

    Fc_pos: float
    Fc_neg: float
    Fv: float
    Fs_pos: float
    Fs_neg: float
    current: FloatArray
    beta_scale: float = 1.0
    delta_M: float = 0.0
    pivot_b: float = 0.0
    pivot_c: float = 0.0
    extra: ExtraForce = field(default=no_force)
    sigma0: float | FloatArray = 0.0
    Fv_neg: float | None = None
    force: FloatArray | None = None
    law: str = "lugre"

    def viscous(self, v: FloatArray) -> FloatArray:
        """Viscous force [N] at velocity `v` [m/s], per direction."""
        fv_neg = self.Fv if self.Fv_neg is None else self.Fv_neg
        return np.where(v >= 0, self.Fv, fv_neg) * v


def segment_starts(wd: WeakData, horizon: int, *, t0: float, t1: float,
                   stride: int | None = None) -> np.ndarray:
    """Segment starts in ``[t0, t1 - horizon]`` [s], every `stride` samples."""
    lead = 25
    k0 = max(lead, int(np.searchsorted(wd.t, t0)))
    k1 = int(np.searchsorted(wd.t, t1)) - horizon
    return np.arange(k0, max(k0, k1), stride or horizon)


#: The rod's terms of the last few records (key: ids; the entry holds the objects, so an
#: id is never reused while its entry lives).
_ROD_TERMS: dict[tuple[int, int], tuple[WeakData, Mechanics, FloatArray, FloatArray]] = {}


def _rod_terms(wd: WeakData, mech: Mechanics) -> tuple[FloatArray, FloatArray]:
    # every candidate of a step predicts the same record: the rod terms are computed once
    key = (id(wd), id(mech))
    hit = _ROD_TERMS.get(key)
    if hit is not None and hit[0] is wd and hit[1] is mech:
        return hit[2], hit[3]
    m_rod, f_rod = rod_terms(mech, wd.theta, wd.omega)
    if len(_ROD_TERMS) >= 8:
        _ROD_TERMS.clear()
    _ROD_TERMS[key] = (wd, mech, m_rod, f_rod)
    return m_rod, f_rod


def _push(wd: WeakData, mech: Mechanics, model: CartModel) -> tuple[FloatArray, FloatArray]:
    m_rod, f_rod = _rod_terms(wd, mech)
    if model.pivot_b or model.pivot_c:
        a = mech.J + mech.m * mech.L**2
        tau = model.pivot_b * wd.omega + model.pivot_c * np.sign(wd.omega)
        f_rod = f_rod - mech.m * mech.L * np.cos(wd.theta) * tau / a
    push = mech.beta * model.beta_scale * model.current + f_rod
    known = getattr(wd, "known", None)  # back-EMF and gravity of a one-coordinate rig
    if known is not None:
        push = push + known
    return push, mech.M + model.delta_M + m_rod


@njit(cache=True, nogil=True)
def _karnopp_kernel(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
                    f_app: FloatArray, m_eff: FloatArray, fc_pos: float, fc_neg: float,
                    fs_pos: float, fs_neg: float, fv_pos: float, fv_neg: float, dt: float,
                    out: FloatArray) -> None:  # pragma: no cover - compiled
    # segment by segment, the exact arithmetic of _simulate_numpy (stick held exactly)
    for s in range(starts.size):
        x, v = x0[s], v0[s]
        for j in range(horizon):
            out[s, j] = x
            k = starts[s] + j
            f = f_app[k]
            moving = v != 0.0
            ref = v if moving else f
            d = 1.0 if ref > 0.0 else (-1.0 if ref < 0.0 else 0.0)
            fc = fc_pos if d > 0 else fc_neg
            fs = fs_pos if d > 0 else fs_neg
            visc = (fv_pos if v >= 0 else fv_neg) * v
            v_new = v + dt * (f - fc * d - visc) / m_eff[k]
            if moving:
                sn = 1.0 if v_new > 0.0 else (-1.0 if v_new < 0.0 else 0.0)
                if sn != d:
                    v_new = 0.0
            elif not abs(f) > fs:
                v_new = 0.0
            x = x + 0.5 * dt * (v + v_new)
            v = v_new


@njit(cache=True, nogil=True)
def _lugre_kernel(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
                  f_app: FloatArray, m_eff: FloatArray, s0_seg: FloatArray, fc_pos: float,
                  fc_neg: float, fs_pos: float, fs_neg: float, fv_pos: float, fv_neg: float,
                  inv_vs: float, dt: float, substeps: int, out: FloatArray
                  ) -> None:  # pragma: no cover - compiled
    ds_pos, ds_neg = fs_pos - fc_pos, fs_neg - fc_neg
    h = dt / substeps
    for s in range(starts.size):
        x, v, s0 = x0[s], v0[s], s0_seg[s]
        r = v * inv_vs
        g = max((fc_pos if v >= 0 else fc_neg)
                + (ds_pos if v >= 0 else ds_neg) * np.exp(-(r * r)), 1e-6)
        sv = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
        z = sv * g / s0  # a sliding start: the bristles at their steady state
        for j in range(horizon):
            out[s, j] = x
            k = starts[s] + j
            m = m_eff[k]
            s1_h = 2.0 * np.sqrt(s0 * m) / h
            h_m = h / m
            f_k = f_app[k]
            for _ in range(substeps):
                r = v * inv_vs
                g = max((fc_pos if v >= 0 else fc_neg)
                        + (ds_pos if v >= 0 else ds_neg) * np.exp(-(r * r)), 1e-6)
                z_new = (z + h * v) / (1.0 + h * s0 * abs(v) / g)
                f = s0 * z_new + s1_h * (z_new - z) + (fv_pos if v >= 0 else fv_neg) * v
                v = v + h_m * (f_k - f)
                x = x + h * v
                z = z_new


@njit(cache=True, nogil=True)
def _anchor_kernel(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
                   f_app: FloatArray, m_eff: FloatArray, s0_seg: FloatArray, fc_pos: float,
                   fc_neg: float, fs_pos: float, fs_neg: float, fv_pos: float,
                   fv_neg: float, vs: float, dt: float, substeps: int, lead: int,
                   out: FloatArray) -> None:  # pragma: no cover - compiled
    # the arithmetic of _simulate_anchor, segment by segment
    h = dt / substeps
    for s in range(starts.size):
        x, v, s0 = x0[s], v0[s], s0_seg[s]
        stuck = abs(v) < vs
        p = 0.0
        for q in range(starts[s] - lead, starts[s]):
            p += f_app[q]
        p = min(max(p / lead, -fs_neg), fs_pos)
        a = x - p / s0
        for j in range(horizon):
            out[s, j] = x
            k = starts[s] + j
            m = m_eff[k]
            s1 = 2.0 * np.sqrt(s0 * m)
            f_k = f_app[k]
            for _ in range(substeps):
                if stuck:
                    v = (v + h * (f_k - s0 * (x - a)) / m) / (1.0 + h * s1 / m
                                                            + h * h * s0 / m)
                    x = x + h * v
                    f_t = s0 * (x - a) + s1 * v
                    stuck = not (f_t > fs_pos or f_t < -fs_neg)
                else:
                    sg = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else (1.0 if f_k > 0.0
                                                                     else -1.0))
                    fc = fc_pos if sg > 0.0 else fc_neg
                    fv = fv_pos if sg > 0.0 else fv_neg
                    v_new = (v + h * (f_k - sg * fc) / m) / (1.0 + h * fv / m)
                    if v_new * sg <= 0.0:
                        v_new = 0.0
                        stuck = True
                        a = x - sg * fc / s0
                    x = x + 0.5 * h * (v + v_new)
                    v = v_new


def _simulate(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
              push: FloatArray, m_eff: FloatArray, model: CartModel, dt: float
              ) -> FloatArray:
    """Predicted positions [m], shape ``(starts.size, horizon)``: all segments at once.

    A time-only extra force (`model.force`) goes into the compiled kernels; a state-
    dependent ``model.extra`` takes the numpy path.
    """
    if model.extra is not no_force:
        return _simulate_numpy(starts, horizon, x0, v0, push, m_eff, model, dt)
    f_app = push if model.force is None else push - model.force
    f_app = np.ascontiguousarray(f_app, dtype=float)
    m_eff = np.ascontiguousarray(m_eff, dtype=float)
    st = np.ascontiguousarray(starts, dtype=np.int64)
    x0 = np.ascontiguousarray(x0, dtype=float)
    v0 = np.ascontiguousarray(v0, dtype=float)
    fv_neg = model.Fv if model.Fv_neg is None else model.Fv_neg
    out = np.empty((st.size, horizon))
    s0 = np.asarray(model.sigma0, dtype=float)
    if np.any(s0 > 0) and model.law == "anchor":
        s0_seg = np.ascontiguousarray(np.broadcast_to(s0, st.shape), dtype=float)
        _anchor_kernel(st, horizon, x0, v0, f_app, m_eff, s0_seg, float(model.Fc_pos),
                       float(model.Fc_neg), float(model.Fs_pos), float(model.Fs_neg),
                       float(model.Fv), float(fv_neg), LUGRE_VS, float(dt), LUGRE_SUBSTEPS,
                       _anchor_lead(dt), out)
    elif np.any(s0 > 0):
        s0_seg = np.ascontiguousarray(np.broadcast_to(s0, st.shape), dtype=float)
        _lugre_kernel(st, horizon, x0, v0, f_app, m_eff, s0_seg, float(model.Fc_pos),
                      float(model.Fc_neg), float(model.Fs_pos), float(model.Fs_neg),
                      float(model.Fv), float(fv_neg), 1.0 / LUGRE_VS, float(dt),
                      LUGRE_SUBSTEPS, out)
    else:
        _karnopp_kernel(st, horizon, x0, v0, f_app, m_eff, float(model.Fc_pos),
                        float(model.Fc_neg), float(model.Fs_pos), float(model.Fs_neg),
                        float(model.Fv), float(fv_neg), float(dt), out)
    return out


def _simulate_numpy(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
                    push: FloatArray, m_eff: FloatArray, model: CartModel, dt: float
                    ) -> FloatArray:
    """The reference predictor in numpy (any `model.extra`; also checks the kernel)."""
    if np.any(np.asarray(model.sigma0) > 0):
        sim = _simulate_anchor if model.law == "anchor" else _simulate_lugre
        return sim(starts, horizon, x0, v0, push, m_eff, model, dt)
    x, v = x0.copy(), v0.copy()
    out = np.empty((starts.size, horizon))
    force = model.force
    for j in range(horizon):
        out[:, j] = x
        k = starts + j
        f_app = push[k] - model.extra(x, v, k)
        if force is not None:
            f_app = f_app - force[k]
        m = m_eff[k]
        moving = v != 0.0
        d = np.where(moving, np.sign(v), np.sign(f_app))
        fc = np.where(d > 0, model.Fc_pos, model.Fc_neg)
        fs = np.where(d > 0, model.Fs_pos, model.Fs_neg)
        v_new = v + dt * (f_app - fc * d - model.viscous(v)) / m
        breaks = ~moving & (np.abs(f_app) > fs)
        v_new = np.where(moving, np.where(np.sign(v_new) != d, 0.0, v_new),
                         np.where(breaks, v_new, 0.0))
        x = x + 0.5 * dt * (v + v_new)
        v = v_new
    return out


def _simulate_lugre(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
                    push: FloatArray, m_eff: FloatArray, model: CartModel, dt: float
                    ) -> FloatArray:
    s0 = model.sigma0
    x, v = x0.copy(), v0.copy()
    # the innermost loop of a diagnosis: scalars hoisted, g(v) written out
    fc_pos, fc_neg = model.Fc_pos, model.Fc_neg
    ds_pos, ds_neg = model.Fs_pos - fc_pos, model.Fs_neg - fc_neg
    inv_vs = 1.0 / LUGRE_VS
    has_extra = model.extra is not no_force

    def g(vel: FloatArray) -> FloatArray:
        up = vel >= 0
        e = np.exp(-((vel * inv_vs) ** 2))
        return np.maximum(np.where(up, fc_pos, fc_neg) + np.where(up, ds_pos, ds_neg) * e,
                          1e-6)

    z = np.sign(v) * g(v) / s0  # a sliding start: the bristles at their steady state
    h = dt / LUGRE_SUBSTEPS
    out = np.empty((starts.size, horizon))
    for j in range(horizon):
        out[:, j] = x
        k = starts + j
        m = m_eff[k]
        s1_h = 2.0 * np.sqrt(s0 * m) / h
        h_m = h / m
        f_app = _tick_force(push, model, x, v, k, has_extra)
        for _ in range(LUGRE_SUBSTEPS):
            z_new = (z + h * v) / (1.0 + h * s0 * np.abs(v) / g(v))
            f = s0 * z_new + s1_h * (z_new - z) + model.viscous(v)
            v = v + h_m * (f_app - f)
            x = x + h * v
            z = z_new
    return out


def _tick_force(push: FloatArray, model: CartModel, x: FloatArray, v: FloatArray,
                k: np.ndarray, has_extra: bool) -> FloatArray:
    """The applied force of the numpy predictors at samples `k` [N]: the push less the
    model's extra and known forces, sampled like the push, once per controller tick."""
    f = push[k] - model.extra(x, v, k) if has_extra else push[k]
    return f if model.force is None else f - model.force[k]


def _anchor_lead(dt: float) -> int:
    """Samples the anchor law's stuck start averages the push over (:data:`ANCHOR_SEED_S`)."""
    return max(1, int(round(ANCHOR_SEED_S / dt)))


def _simulate_anchor(starts: np.ndarray, horizon: int, x0: FloatArray, v0: FloatArray,
                     push: FloatArray, m_eff: FloatArray, model: CartModel, dt: float
                     ) -> FloatArray:
    """The elasto-plastic predictor (``law="anchor"``) in numpy, all segments at once."""
    s0 = np.broadcast_to(np.asarray(model.sigma0, dtype=float), starts.shape)
    fv_neg = model.Fv if model.Fv_neg is None else model.Fv_neg
    has_extra = model.extra is not no_force
    lead = _anchor_lead(dt)
    x, v = x0.astype(float), v0.astype(float)
    stuck = np.abs(v) < LUGRE_VS
    f0 = push if model.force is None else push - model.force
    p = np.zeros(starts.size)
    for q in range(lead, 0, -1):  # the kernel's order of summation
        p = p + f0[starts - q]
    p = np.minimum(np.maximum(p / lead, -model.Fs_neg), model.Fs_pos)
    a = x - p / s0
    h = dt / LUGRE_SUBSTEPS
    out = np.empty((starts.size, horizon))
    for j in range(horizon):
        out[:, j] = x
        k = starts + j
        m = m_eff[k]
        s1 = 2.0 * np.sqrt(s0 * m)
        f_k = _tick_force(push, model, x, v, k, has_extra)
        for _ in range(LUGRE_SUBSTEPS):
            # stuck: the spring to the anchor, implicit in v
            v_st = (v + h * (f_k - s0 * (x - a)) / m) / (1.0 + h * s1 / m + h * h * s0 / m)
            x_st = x + h * v_st
            f_t = s0 * (x_st - a) + s1 * v_st
            # sliding: Coulomb and viscous friction, stuck again at a sign change
            sg = np.where(v > 0, 1.0, np.where(v < 0, -1.0, np.where(f_k > 0, 1.0, -1.0)))
            fc = np.where(sg > 0, model.Fc_pos, model.Fc_neg)
            fv = np.where(sg > 0, model.Fv, fv_neg)
            v_sl = (v + h * (f_k - sg * fc) / m) / (1.0 + h * fv / m)
            stops = v_sl * sg <= 0.0
            v_sl = np.where(stops, 0.0, v_sl)
            x_sl = x + 0.5 * h * (v + v_sl)
            a = np.where(~stuck & stops, x - sg * fc / s0, a)
            x = np.where(stuck, x_st, x_sl)
            v = np.where(stuck, v_st, v_sl)
            stuck = np.where(stuck, ~((f_t > model.Fs_pos) | (f_t < -model.Fs_neg)), stops)
    return out


def kstep_errors(wd: WeakData, mech: Mechanics, model: CartModel, starts: np.ndarray,
                 horizon: int) -> tuple[FloatArray, FloatArray]:
    """Measured and predicted positions of each segment, free initial state.

    Returns
    -------
    y, y_hat : ndarray, shape (n_seg, horizon)
        Measured and predicted position [m].
    """
    push, m_eff = _push(wd, mech, model)
    idx = starts[:, None] + np.arange(horizon)[None, :]
    y = wd.x[idx]
    lag = 20
    v0 = (wd.x[starts] - wd.x[starts - lag]) / (lag * wd.dt)
    x0 = wd.x[starts].copy()
    for _ in range(2):
        base = _simulate(starts, horizon, x0, v0, push, m_eff, model, wd.dt)
        dv = 1e-3
        jac = (_simulate(starts, horizon, x0, v0 + dv, push, m_eff, model, wd.dt) - base) / dv
        # per segment: y - base ~ dx0 * 1 + dv0 * jac (2-parameter least squares)
        r = y - base
        a11 = float(horizon)
        a12 = jac.sum(axis=1)
        a22 = np.sum(jac * jac, axis=1)
        b1, b2 = r.sum(axis=1), np.sum(r * jac, axis=1)
        det = a11 * a22 - a12 * a12
        ok = det > 1e-12 * a11 * np.maximum(a22, 1e-30)
        dx0 = np.where(ok, (a22 * b1 - a12 * b2) / np.where(ok, det, 1.0), b1 / a11)
        dv0 = np.where(ok, (a11 * b2 - a12 * b1) / np.where(ok, det, 1.0), 0.0)
        # a step across a stick/slip switch can diverge: keep it only where it helps
        x1, v1 = x0 + dx0, v0 + dv0
        trial = _simulate(starts, horizon, x1, v1, push, m_eff, model, wd.dt)
        better = np.sum((y - trial) ** 2, axis=1) < np.sum(r * r, axis=1)
        x0, v0 = np.where(better, x1, x0), np.where(better, v1, v0)
    return y, _simulate(starts, horizon, x0, v0, push, m_eff, model, wd.dt)


def fit_percent_kstep(y: FloatArray, y_hat: FloatArray) -> float:
    """``100 (1 - ||y - y_hat|| / ||y - mean_seg(y)||)`` over all segments [%].

    Each segment is centred on its own mean, so the fit measures the motion *within* the
    horizon (against the global mean every prediction would score ~100 %).
    """
    spread = float(np.linalg.norm(y - y.mean(axis=1, keepdims=True)))
    return float(100.0 * (1.0 - float(np.linalg.norm(y - y_hat)) / max(spread, 1e-300)))
