"""A second, independent cart-pendulum plant for benchmarking ``fricq diagnose``.

Written from the equations, sharing no code with :mod:`fricq.physics` or
:mod:`fricq.diagnose.generator` (it imports nothing from ``fricq``), so the diagnosis can
never be scored on data made by the plant that also makes its null:

* integrator: semi-implicit (symplectic) Euler at ``h <= 50 us`` sub-steps, with
  *time-stepping* Coulomb friction (the stick force is whatever holds the cart this step,
  up to the break-away level; a sign change of the velocity ends in stick), not Karnopp's
  zero-velocity band nor LuGre bristles; the viscous term is implicit;
* its own friction: a narrow exponential hump ``Fc + (Fs - Fc) exp(-|v| / 0.5 mm/s)``
  per direction, asymmetric viscous;
* its own sensor chain, run at the control rate: floor-type encoders with a random phase,
  a first-order (Tustin) or a second-order tracking velocity observer, a first-order
  current loop, a command log decimated 1-5x from the control rate, white noise on the
  logged current;
* hooks for every catalogue effect (pre-sliding as an elasto-plastic contact, backlash as
  a motor-side mass behind a gap) and one effect outside the catalogue, a periodic
  external force ``A sin(2 pi f t + phase)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.linalg import solve_continuous_are

__all__ = ["Chain", "PlantRig", "lqr", "simulate"]


@dataclass(frozen=True, slots=True)
class PlantRig:
    """Mechanics, encoders, gains and the true friction of one rig [SI].

    ``K`` are state-feedback gains in newtons on ``[x, theta, xdot, thetadot]``; the
    command is ``i = -K X / beta`` (fricq's convention: theta = 0 upright, the cart
    equation ``(M+m) xdd - m L cos(theta) thdd + m L sin(theta) thd^2 = F``).
    """

    name: str
    M: float
    m: float
    L: float
    J: float
    beta: float
    K: tuple[float, float, float, float]
    x_res: float
    th_res: float
    Fc_pos: float
    Fc_neg: float
    Fs_pos: float
    Fs_neg: float
    Fv_pos: float
    Fv_neg: float
    pivot_viscous: float = 0.0
    current_limit: float = 0.0
    g: float = 9.81


@dataclass(frozen=True, slots=True)
class Chain:
    """Controller and sensor chain.

    Attributes
    ----------
    control_hz : float
        Controller rate [Hz].
    decimation : int
        Log every ``decimation``-th control tick.
    observer_order : {1, 2}
        First-order filtered derivative (Tustin) or a second-order tracking observer.
    observer_hz : float
        Observer bandwidth [Hz].
    zeta : float
        Damping of the second-order observer.
    current_lag_s : float
        Time constant of the current loop [s] (part of every record, null included).
    current_noise : float
        Standard deviation of white noise on the logged current [A].
    log_velocities : bool
        Write the observer's xdot, thetadot columns.
    """

    name: str
    control_hz: float
    decimation: int
    observer_order: int
    observer_hz: float
    zeta: float = 0.8
    current_lag_s: float = 2e-4
    current_noise: float = 0.005
    log_velocities: bool = True


def lqr(M: float, m: float, L: float, J: float, beta: float, g: float = 9.81,
        q: tuple[float, float, float, float] = (30.0, 200.0, 1.0, 2.0), r: float = 1.0
        ) -> tuple[float, float, float, float]:
    """Continuous LQR gains in newtons for the upright linearisation (own derivation)."""
    a = J + m * L * L
    det = (M + m) * a - (m * L) ** 2
    # linearised: (M+m) xdd - mL thdd = F ; a thdd - mL xdd = mLg th
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 1] = (m * L) ** 2 * g / det
    A[3, 1] = (M + m) * m * L * g / det
    B = np.array([[0.0], [0.0], [a / det], [m * L / det]])
    P = solve_continuous_are(A, B, np.diag(q), np.array([[r / beta**2]]))
    K = (B.T @ P) / (r / beta**2)
    return tuple(float(k) for k in K.ravel())  # type: ignore[return-value]


# slots of the effect vector handed to the kernel
EFFECT_SLOTS = ("stribeck_dF", "stribeck_vs", "patch_lo", "patch_hi", "patch_gain",
                "spring_k", "spring_x0", "tilt", "pivot_c", "delay", "lag", "i_max",
                "scale", "delta_M", "cog_a", "cog_p", "sigma0", "backlash", "ext_a",
                "ext_f", "ext_phase", "load_mu")
_S = {k: j for j, k in enumerate(EFFECT_SLOTS)}


def effect_vector(effect: str | None, params: dict[str, float]) -> np.ndarray:
    """Kernel slots for one concealed effect (catalogue names and parameters)."""
    e = np.zeros(len(EFFECT_SLOTS))
    e[_S["scale"]] = 1.0
    p = params
    if effect is None:
        pass
    elif effect == "stribeck":
        e[_S["stribeck_dF"]], e[_S["stribeck_vs"]] = p["delta_F"], p["vs"]
    elif effect == "position_dependent_friction":
        e[_S["patch_lo"]], e[_S["patch_hi"]], e[_S["patch_gain"]] = (p["x_lo"], p["x_hi"],
                                                                    p["gain"])
    elif effect == "cable_spring":
        e[_S["spring_k"]], e[_S["spring_x0"]] = p["k"], p["x0"]
    elif effect == "rail_tilt":
        e[_S["tilt"]] = p["force"]
    elif effect == "pivot_friction":
        e[_S["pivot_c"]] = p["c"]
    elif effect == "actuator_delay":
        e[_S["delay"]] = p["delay"]
    elif effect == "actuator_lag":
        e[_S["lag"]] = p["tau"]
    elif effect == "current_saturation":
        e[_S["i_max"]] = p["i_max"]
    elif effect == "force_constant_error":
        e[_S["scale"]] = p["scale"]
    elif effect == "payload_mass":
        e[_S["delta_M"]] = p["delta_M"]
    elif effect == "cogging":
        e[_S["cog_a"]], e[_S["cog_p"]] = p["amplitude"], p["pitch"]
    elif effect == "presliding":
        e[_S["sigma0"]] = p["sigma0"]
    elif effect == "backlash":
        e[_S["backlash"]] = p["width"]
    elif effect == "load_dependent_friction":
        e[_S["load_mu"]] = p["mu"]
    elif effect == "periodic_force":
        e[_S["ext_a"]], e[_S["ext_f"]] = p["amplitude"], p["frequency"]
        e[_S["ext_phase"]] = p.get("phase", 0.0)
    else:
        msg = f"plant2 has no hook for {effect!r}"
        raise ValueError(msg)
    return e


def simulate(rig: PlantRig, chain: Chain, *, effect: str | None = None,
             params: dict[str, float] | None = None, duration: float = 60.0, seed: int = 0
             ) -> dict[str, np.ndarray]:
    """Closed-loop run; returns the *logged* columns ``t, i, x, theta[, xdot, thetadot]``.

    The first 2 s (the limit cycle forming) are not logged.
    """
    rng = np.random.default_rng(seed)
    Tc = 1.0 / chain.control_hz
    n_sub = max(1, int(math.ceil(Tc / 5e-5)))
    lead = 2.0
    n = int(round((duration + lead) / Tc)) + 1
    rp = np.array([rig.M, rig.m, rig.L, rig.J, rig.g, rig.beta, rig.pivot_viscous,
                   rig.Fc_pos, rig.Fc_neg, rig.Fs_pos, rig.Fs_neg, rig.Fv_pos, rig.Fv_neg,
                   rig.x_res, rig.th_res, rig.current_limit or 1e9])
    cp = np.array([Tc, float(n_sub), float(chain.observer_order),
                   2.0 * math.pi * chain.observer_hz, chain.zeta, chain.current_lag_s])
    ev = effect_vector(effect, params or {})
    x0 = np.array([rng.uniform(-0.01, 0.01), math.radians(rng.uniform(-0.3, 0.3))])
    enc_phase = rng.uniform(0.0, 1.0, 2)  # where the encoder edges sit
    out = np.zeros((5, n))
    _run(rp, np.asarray(rig.K, dtype=float), cp, ev, n, x0, enc_phase, out)
    k0 = int(round(lead / Tc))
    keep = np.arange(k0, n, chain.decimation)
    cols = {"t": (keep - k0) * Tc,
            "i": out[0, keep] + rng.normal(0.0, chain.current_noise, keep.size),
            "x": out[1, keep], "theta": out[2, keep]}
    if chain.log_velocities:
        cols["xdot"], cols["thetadot"] = out[3, keep], out[4, keep]
    return cols


@numba.njit(cache=True)
def _quantise(v: float, q: float, phase: float) -> float:
    # a floor-type incremental encoder whose edges sit at (k + phase) q
    return (math.floor(v / q - phase) + phase) * q if q > 0.0 else v


@numba.njit(cache=True)
def _run(rp: np.ndarray, K: np.ndarray, cp: np.ndarray, ev: np.ndarray, n: int,
         x0: np.ndarray, enc: np.ndarray, out: np.ndarray) -> None:
    M, m, L, J, g, beta, Bp = rp[0], rp[1], rp[2], rp[3], rp[4], rp[5], rp[6]
    Fc_p, Fc_n, Fs_p, Fs_n, Fv_p, Fv_n = rp[7], rp[8], rp[9], rp[10], rp[11], rp[12]
    xq_res, thq_res, ilim = rp[13], rp[14], rp[15]
    Tc, n_sub, order, wo, zeta, tau_c = cp[0], int(cp[1]), int(cp[2]), cp[3], cp[4], cp[5]
    dF, vs, p_lo, p_hi, p_gain = ev[0], ev[1], ev[2], ev[3], ev[4]
    k_sp, x0_sp, tilt, piv_c, delay, lag = ev[5], ev[6], ev[7], ev[8], ev[9], ev[10]
    i_max, scale, dM, cog_a, cog_p, sigma0 = ev[11], ev[12], ev[13], ev[14], ev[15], ev[16]
    gap, ext_a, ext_f, ext_ph, load_mu = ev[17], ev[18], ev[19], ev[20], ev[21]
    Mc = M + dM
    h = Tc / n_sub
    a = J + m * L * L
    mL = m * L
    x, th, v, om = x0[0], x0[1], 0.0, 0.0
    stuck = True
    anchor = x  # elasto-plastic contact anchor (pre-sliding)
    # backlash: a motor-side mass (a fifth of the cart) behind a gap of `gap`
    mm = 0.2 * Mc
    xm, vm = x, 0.0
    k_gap = 1.0e6
    c_gap = 2.0 * math.sqrt(k_gap * mm)
    n_hist = int(delay / h) + 2
    hist = np.zeros(n_hist)
    i_cl = 0.0  # current-loop state
    i_lg = 0.0  # extra lag (hook)
    xh = _quantise(x, xq_res, enc[0])
    thh = _quantise(th, thq_res, enc[1])
    vh = omh = 0.0
    xq_prev, thq_prev = xh, thh
    # Tustin first-order filtered derivative coefficients
    ad = (2.0 - wo * Tc) / (2.0 + wo * Tc)
    bd = 2.0 * wo / (2.0 + wo * Tc)
    step = 0
    t = 0.0
    for k in range(n):
        xq = _quantise(x, xq_res, enc[0])
        thq = _quantise(th, thq_res, enc[1])
        if order == 1:
            if k > 0:
                vh = ad * vh + bd * (xq - xq_prev)
                omh = ad * omh + bd * (thq - thq_prev)
        else:
            # second-order tracking observer, e = y - yhat (forward Euler at Tc)
            ex, et = xq - xh, thq - thh
            xh += Tc * (vh + 2.0 * zeta * wo * ex)
            vh += Tc * wo * wo * ex
            thh += Tc * (omh + 2.0 * zeta * wo * et)
            omh += Tc * wo * wo * et
        xq_prev, thq_prev = xq, thq
        i_cmd = -(K[0] * xq + K[1] * thq + K[2] * vh + K[3] * omh) / beta
        i_cmd = min(max(i_cmd, -ilim), ilim)
        out[0, k], out[1, k], out[2, k], out[3, k], out[4, k] = i_cmd, xq, thq, vh, omh
        for _ in range(n_sub):
            hist[step % n_hist] = i_cmd
            nd = int(delay / h)
            i_in = hist[(step - nd) % n_hist] if step >= nd else 0.0
            i_cl += (i_in - i_cl) * (h / (tau_c + h)) if tau_c > 0.0 else i_in - i_cl
            i_app = i_cl
            if lag > 0.0:
                i_lg += (i_app - i_lg) * (h / (lag + h))
                i_app = i_lg
            if i_max > 0.0:
                i_app = min(max(i_app, -i_max), i_max)
            F_drive = beta * scale * i_app
            sn, cs = math.sin(th), math.cos(th)
            F_ext = -k_sp * (x - x0_sp) + tilt
            if cog_a != 0.0:
                F_ext += cog_a * math.sin(2.0 * math.pi * x / cog_p)
            if ext_a != 0.0:
                F_ext += ext_a * math.sin(2.0 * math.pi * ext_f * t + ext_ph)
            if gap > 0.0:
                # drive acts on the motor mass; the cart is pushed only across the gap
                d = xm - x
                half = 0.5 * gap
                pen = d - half if d > half else (d + half if d < -half else 0.0)
                F_c = k_gap * pen + (c_gap * (vm - v) if pen != 0.0 else 0.0)
                # a mesh only pushes: the damper of a Kelvin-Voigt contact would pull the
                # separating sides together (2.5-6.5 % of the engaged time did, holding
                # the gap shut through drive reversals), so the force stays compressive
                if pen * F_c < 0.0:
                    F_c = 0.0
                vm += h * (F_drive - F_c) / mm
                xm += h * vm
                F_push = F_c
            else:
                F_push = F_drive
            # load-dependent friction: the Coulomb and break-away levels rise by mu times
            # the force the pinion transmits to the cart (gear-mesh friction under load)
            lf = load_mu * abs(F_push)
            tau = Bp * om + piv_c * math.tanh(om / 2e-3)
            f1 = F_push + F_ext - mL * sn * om * om
            f2 = mL * g * sn - tau
            det = (Mc + m) * a - mL * mL * cs * cs
            xdd0 = (a * f1 + mL * cs * f2) / det
            c = a / det  # d xdd / d F_friction (with the minus sign taken out)
            patch = 1.0
            if p_gain != 0.0:
                patch += p_gain * 0.5 * (math.tanh((x - p_lo) / 5e-4)
                                         - math.tanh((x - p_hi) / 5e-4))
            if sigma0 > 0.0 and stuck:
                # elasto-plastic contact: a spring to the anchor, critically damped
                s1 = 2.0 * math.sqrt(sigma0 * (Mc + m))
                F_t = sigma0 * (x - anchor) + s1 * v
                v_new = v + h * (xdd0 - c * F_t)
                lim = (Fs_p if F_t > 0.0 else Fs_n) * patch + lf
                if abs(F_t) > lim:
                    stuck = False
                F = F_t
            else:
                v_free = v + h * xdd0
                if stuck:
                    F_hold = v_free / (h * c)
                    lim = (Fs_n if F_hold < 0.0 else Fs_p) * patch + lf
                    if abs(F_hold) <= lim:
                        v_new = 0.0
                        F = F_hold
                    else:
                        stuck = False
                        sg = 1.0 if F_hold > 0.0 else -1.0
                        F = sg * lim
                        v_new = v_free - h * c * F
                else:
                    sg = 1.0 if v > 0.0 else -1.0
                    fc = (Fc_p if sg > 0.0 else Fc_n) * patch + lf
                    fs = (Fs_p if sg > 0.0 else Fs_n) * patch + lf
                    fv = Fv_p if sg > 0.0 else Fv_n
                    av = abs(v)
                    Fcoul = fc + (fs - fc) * math.exp(-av / 5e-4)
                    if dF > 0.0:
                        Fcoul += dF * math.exp(-(av / vs) ** 2)
                    v_new = (v_free - h * c * sg * Fcoul) / (1.0 + h * c * fv)
                    if v_new * sg <= 0.0:
                        v_new = 0.0
                        stuck = True
                        anchor = x - sg * fc * patch / sigma0 if sigma0 > 0.0 else x
                    F = (v_free - v_new) / (h * c)
            thdd = ((Mc + m) * f2 + mL * cs * (f1 - F)) / det
            v = v_new
            om += h * thdd
            x += h * v
            th += h * om
            t += h
            step += 1
