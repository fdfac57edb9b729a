"""numba kernels of the simulator and the friction laws (arrays and scalars only).

The public wrappers in :mod:`fricq.physics.friction` and :mod:`fricq.physics.simulate`
validate inputs, unpack dataclasses and wrap outputs; nothing here checks its arguments.

Friction parameter vector layout (``P_*`` indices), all SI::

    [Fs_pos, Fs_neg, Fc_pos, Fc_neg, Fv_pos, Fv_neg, DV, vs, sigma0, sigma1]
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from fricq._jit import light_numba_start

light_numba_start()  # before the first kernel loads: no scipy.linalg import

# Friction model codes (order of fricq.rig.FRICTION_MODELS).
COULOMB, COULOMB_STATIC, STRIBECK, KARNOPP, LUGRE = 0, 1, 2, 3, 4
P_FS_POS, P_FS_NEG, P_FC_POS, P_FC_NEG, P_FV_POS, P_FV_NEG, P_DV, P_VS, P_S0, P_S1 = range(10)
N_FRICTION_PARAMS = 10

# Mechanics vector layout.
R_M, R_MROD, R_L, R_J, R_G, R_BETA, R_PIV_B, R_PIV_C = range(8)
# Sensor vector layout.
S_XRES, S_THRES, S_VEL_HZ = range(3)
# Input modes.
MODE_CLOSED, MODE_OPEN, MODE_RAMP = 0, 1, 2
# Ramp vector layout: rate [A/s], travel [m], rest [s], max current [A], first direction.
RAMP_RATE, RAMP_TRAVEL, RAMP_REST, RAMP_IMAX, RAMP_DIR0 = range(5)
# Output channels of the simulator kernel, per controller tick.
(OUT_I, OUT_X, OUT_TH, OUT_XD, OUT_THD, OUT_XT, OUT_THT, OUT_VT, OUT_OMT, OUT_F, OUT_UC,
 OUT_UF) = range(12)
N_OUT = 12


@njit(cache=True, inline="always")
def _sign(v: float) -> float:
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, error_model="numpy")
def sliding_force(code: int, p: np.ndarray, v: float) -> float:
    """Friction force of a static model while sliding at velocity ``v != 0`` [N]."""
    if v > 0.0:
        fs, fc, fv, s = p[P_FS_POS], p[P_FC_POS], p[P_FV_POS], 1.0
    else:
        fs, fc, fv, s = p[P_FS_NEG], p[P_FC_NEG], p[P_FV_NEG], -1.0
    if code == STRIBECK or code == LUGRE:
        r = v / p[P_VS]
        return (fc + (fs - fc) * math.exp(-r * r)) * s + fv * v
    return fc * s + fv * v


@njit(cache=True, error_model="numpy")
def static_limit(code: int, p: np.ndarray, direction: float) -> float:
    """Largest friction the contact can hold at rest, for a push in ``direction`` [N]."""
    if code == COULOMB:
        return p[P_FC_POS] if direction > 0.0 else p[P_FC_NEG]
    return p[P_FS_POS] if direction > 0.0 else p[P_FS_NEG]


@njit(cache=True, error_model="numpy")
def static_friction(code: int, p: np.ndarray, v: float, f_hold: float) -> float:
    """Friction of a static model given the force ``f_hold`` that would stop the cart [N].

    ``f_hold`` is the friction that would bring the velocity to exactly zero within the
    current sub-step (the net non-friction force including the rod reaction, plus the
    momentum term). Inside the stick region (``v == 0``, or ``|v| < DV`` for Karnopp) the
    contact supplies ``f_hold`` while it does not exceed the static limit; beyond it, it
    supplies the static limit. Outside, the sliding law applies.
    """
    band = p[P_DV] if code == KARNOPP else 0.0
    if v == 0.0 or abs(v) < band:
        limit = static_limit(code, p, f_hold)
        if abs(f_hold) <= limit:
            return f_hold
        return limit * _sign(f_hold)
    return sliding_force(code, p, v)


@njit(cache=True, error_model="numpy")
def lugre_g(p: np.ndarray, v: float) -> float:
    """LuGre ``g(v) = [Fc + (Fs - Fc) exp(-(v/vs)^2)] / sigma0`` [m], per direction."""
    if v >= 0.0:
        fs, fc = p[P_FS_POS], p[P_FC_POS]
    else:
        fs, fc = p[P_FS_NEG], p[P_FC_NEG]
    r = v / p[P_VS]
    return (fc + (fs - fc) * math.exp(-r * r)) / p[P_S0]


@njit(cache=True, error_model="numpy")
def lugre_step(p: np.ndarray, z: float, v: float, h: float) -> float:
    """Advance the LuGre bristle state ``z`` [m] over ``h`` [s] at constant ``v``.

    ``dz/dt = v - |v| z / g(v)`` is linear in ``z`` for fixed ``v``; the exact solution
    ``z_ss + (z - z_ss) exp(-|v| h / g)`` with ``z_ss = g sgn(v)`` stays stable for stiff
    bristles where explicit Euler would not.
    """
    if v == 0.0:
        return z
    g = lugre_g(p, v)
    z_ss = g * _sign(v)
    return z_ss + (z - z_ss) * math.exp(-abs(v) * h / g)


@njit(cache=True, error_model="numpy")
def lugre_force(p: np.ndarray, z: float, v: float) -> float:
    """LuGre friction ``sigma0 z + sigma1 dz/dt + Fv v`` [N]."""
    g = lugre_g(p, v)
    zdot = v - abs(v) * z / g
    fv = p[P_FV_POS] if v >= 0.0 else p[P_FV_NEG]
    return p[P_S0] * z + p[P_S1] * zdot + fv * v


@njit(cache=True, error_model="numpy")
def friction_curve(code: int, p: np.ndarray, v: np.ndarray, f_hold: np.ndarray) -> np.ndarray:
    """Vectorised static friction (LuGre: its steady-state curve) [N]."""
    out = np.empty(v.size)
    for k in range(v.size):
        if code == LUGRE:
            out[k] = sliding_force(code, p, v[k]) if v[k] != 0.0 else 0.0
        else:
            out[k] = static_friction(code, p, v[k], f_hold[k])
    return out


@njit(cache=True, error_model="numpy")
def _quantize(value: float, res: float) -> float:
    if res > 0.0:
        return res * math.floor(value / res + 0.5)
    return value


@njit(cache=True, error_model="numpy")
def _wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


# ---- compensator kernels -------------------------------------------------------------
# compensator_step is called once per controller tick by simulate_kernel and by the
# compensator objects of fricq.compensate (the simulator and the real-time runner run the same
# code). cp holds a compensator's parameters, cs its state; both are owned by the object.
# They live in this file because numba's on-disk cache of simulate_kernel is keyed by this
# file alone: a kernel it calls from another module could change without invalidating it.
#
# Parameter (``cp``) and state (``cs``) layouts, per code (METHODS.md section 4)::
#
#     COULOMB   cp [Fs_pos, Fs_neg, Fc_pos, Fc_neg, Fv_pos, Fv_neg]   cs unused
#     KARNOPP   cp [Fs_pos, Fs_neg, Fc_pos, Fc_neg, Fv_pos, Fv_neg, DV,
#                   m, L, J, g, pivot_viscous, pivot_coulomb]          cs unused
#     LUGRE     cp [Fs_pos, Fs_neg, Fc_pos, Fc_neg, Fv_pos, Fv_neg, vs,
#                   sigma0, sigma1, k, cutoff_hz]                      cs [z, e, u_prev,
#                                                                          T, b, a1]
#     CR        cp [Fs_pos, Fs_neg, direction, period, n_sections,
#                   sos (6 per section)...]                            cs [dir, y_prev, acc,
#                                                                          n_acc, w (2/sec)]
#     KNOCKER   cp [Fs_pos, Fs_neg, direction, tau, hk]                cs [n, u_start, u_ref,
#                                                                          started]
#
# ``direction`` is ``DIR_CONTROL`` (sign of ``u_c``) or ``DIR_DELTA`` (sign of its change).


#: Compensator codes.
COMP_NONE, COMP_COULOMB, COMP_KARNOPP, COMP_LUGRE, COMP_CR, COMP_KNOCKER = 0, 1, 2, 3, 4, 5
#: Direction rules of the model-free compensators.
DIR_CONTROL, DIR_DELTA = 0.0, 1.0

# Shared head of the friction parameters of the model-based layouts (Coulomb: all of it).
C_FS_POS, C_FS_NEG, C_FC_POS, C_FC_NEG, C_FV_POS, C_FV_NEG = range(6)
N_COULOMB = 6
# Karnopp: band and rod mechanics.
KA_DV, KA_M, KA_L, KA_J, KA_G, KA_PIV_B, KA_PIV_C = range(6, 13)
N_KARNOPP = 13
# LuGre observer.
LU_VS, LU_S0, LU_S1, LU_K, LU_FC_HZ = range(6, 11)
N_LUGRE = 11
LS_Z, LS_E, LS_UPREV, LS_T, LS_B, LS_A1 = range(6)
N_LUGRE_STATE = 6
# Constant reinforcement (the two static levels are the shared head's first two).
CR_DIR, CR_PERIOD, CR_NSEC, CR_SOS = 2, 3, 4, 5
CS_DIR, CS_YPREV, CS_ACC, CS_NACC, CS_W = range(5)
# Knocker.
KN_DIR, KN_TAU, KN_HK = 2, 3, 4
N_KNOCKER = 5
KS_N, KS_USTART, KS_UREF, KS_STARTED = range(4)
N_KNOCKER_STATE = 4


@njit(cache=True, inline="always")
def _sgn(v: float) -> float:
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, inline="always")
def _signed(cp: np.ndarray, d: float, i_pos: int, i_neg: int) -> float:
    """``cp[i_pos]`` for ``d > 0``, ``-cp[i_neg]`` for ``d < 0``, 0 for ``d = 0`` [N]."""
    if d > 0.0:
        return cp[i_pos]
    if d < 0.0:
        return -cp[i_neg]
    return 0.0


@njit(cache=True, inline="always")
def _level(cp: np.ndarray, d: float) -> float:
    """The static level in the direction of ``d``: ``Fs_pos``, ``-Fs_neg`` or 0 [N]."""
    return _signed(cp, d, C_FS_POS, C_FS_NEG)


@njit(cache=True, error_model="numpy")
def coulomb_step(cp: np.ndarray, v: float) -> float:
    """Seed eq. 4.1: ``u_f = Fc_pos`` for ``v > 0``, ``-Fc_neg`` for ``v < 0``, else 0."""
    return _signed(cp, v, C_FC_POS, C_FC_NEG)


@njit(cache=True, error_model="numpy")
def rod_reaction(m: float, L: float, J: float, g: float, piv_b: float, piv_c: float,
                 th: float, om: float) -> float:
    """``F_rod`` [N] of :func:`fricq.physics.cartpole.rod_terms` (pivot term kept)."""
    if m <= 0.0:
        return 0.0
    a = J + m * L * L
    mL = m * L
    s, c = math.sin(th), math.cos(th)
    tau = piv_b * om + piv_c * _sgn(om)
    return -mL * s * om * om + mL * c * (mL * g * s - tau) / a


@njit(cache=True, error_model="numpy")
def karnopp_step(cp: np.ndarray, th: float, om: float, v: float, u_c: float) -> float:
    """Seed eqs. 2.21-2.23 as a friction estimate [N].

    Outside the band ``|v| >= DV``: ``Fc sgn(v) + Fv v`` per direction. Inside, the holding
    force ``F_h = u_c + F_rod(th, om)`` (the controller's push corrected by the rod's
    reaction, docs/models.md) clamped to ``[-Fs_neg, Fs_pos]``.
    """
    if v >= cp[KA_DV]:
        return cp[C_FC_POS] + cp[C_FV_POS] * v
    if v <= -cp[KA_DV]:
        return -cp[C_FC_NEG] + cp[C_FV_NEG] * v
    f_h = u_c + rod_reaction(cp[KA_M], cp[KA_L], cp[KA_J], cp[KA_G], cp[KA_PIV_B],
                             cp[KA_PIV_C], th, om)
    if f_h >= cp[C_FS_POS]:
        return cp[C_FS_POS]
    if f_h <= -cp[C_FS_NEG]:
        return -cp[C_FS_NEG]
    return f_h


@njit(cache=True, error_model="numpy")
def lugre_observer_step(cp: np.ndarray, cs: np.ndarray, v: float, u_c: float, T: float) -> float:
    """Seed eqs. 4.2-4.3, the LuGre observer of Canudas de Wit et al. (1995) [N].

    ``e`` is ``u_c`` through a first-order Butterworth low-pass of cut-off ``cutoff_hz``
    (bilinear transform with pre-warping, as MATLAB's ``butter(1, Wn)``; zero initial
    state; the coefficients are kept in ``cs`` for the last ``T`` seen)::

        dz/dt = v - |v| z / g(v) - k e,   F = sigma0 z + sigma1 dz/dt + Fv v

    ``F`` uses ``z`` at the start of the tick; ``z`` then advances by the exact solution
    for ``v, e`` held over ``T``, stable for stiff bristles and for ``v -> 0``.
    """
    if cs[LS_T] != T:
        kk = math.tan(math.pi * cp[LU_FC_HZ] * T)
        cs[LS_T], cs[LS_B], cs[LS_A1] = T, kk / (1.0 + kk), (kk - 1.0) / (kk + 1.0)
    e = cs[LS_B] * (u_c + cs[LS_UPREV]) - cs[LS_A1] * cs[LS_E]
    cs[LS_E] = e
    cs[LS_UPREV] = u_c
    if v >= 0.0:
        fs, fc, fv = cp[C_FS_POS], cp[C_FC_POS], cp[C_FV_POS]
    else:
        fs, fc, fv = cp[C_FS_NEG], cp[C_FC_NEG], cp[C_FV_NEG]
    r = v / cp[LU_VS]
    g = (fc + (fs - fc) * math.exp(-r * r)) / cp[LU_S0]
    z = cs[LS_Z]
    ke = cp[LU_K] * e
    zdot = v - abs(v) * z / g - ke
    f = cp[LU_S0] * z + cp[LU_S1] * zdot + fv * v
    # exact step z(T) = z E + (v - k e) T phi, E = exp(-a), phi = (1 - E) / a, a = |v| T / g:
    # the textbook form z_ss + (z - z_ss) E with z_ss = g (v - k e) / |v| overflows as the
    # observer velocity decays towards zero (z_ss -> inf, 1 - E -> 0)
    a = abs(v) * T / g
    phi = -math.expm1(-a) / a if a > 1e-9 else 1.0 - 0.5 * a
    cs[LS_Z] = z * math.exp(-a) + (v - ke) * T * phi
    return f


@njit(cache=True, error_model="numpy")
def _sos_filter(cp: np.ndarray, cs: np.ndarray, x: float) -> float:
    """One sample through the second-order sections of ``cp`` (direct form II transposed,
    the recursion of ``scipy.signal.sosfilt``), states in ``cs``."""
    for j in range(int(cp[CR_NSEC])):
        c = CR_SOS + 6 * j
        w = CS_W + 2 * j
        y = cp[c] * x + cs[w]
        cs[w] = cp[c + 1] * x - cp[c + 4] * y + cs[w + 1]
        cs[w + 1] = cp[c + 2] * x - cp[c + 5] * y
        x = y
    return x


@njit(cache=True, error_model="numpy")
def cr_step(cp: np.ndarray, cs: np.ndarray, u_c: float, T: float) -> float:
    """Seed eqs. 4.4-4.5, constant reinforcement [N]: ``u_f = Fs_pos`` or ``-Fs_neg`` by
    the sign of ``u_c`` (``DIR_CONTROL``) or of ``Delta u_cf`` (``DIR_DELTA``).

    ``u_cf`` is ``u_c`` resampled to ``1 / period`` (the mean of each block of ticks) and
    low-passed by the sections in ``cp``; the sign of its sample-to-sample change is held
    between samples. With no sections and a zero period, ``Delta u_c`` is taken tick to tick.
    """
    if cp[CR_DIR] == DIR_CONTROL:
        return _level(cp, u_c)
    if cp[CR_PERIOD] <= 0.0:
        d = u_c - cs[CS_YPREV]
        cs[CS_YPREV] = u_c
        cs[CS_DIR] = _sgn(d)
        return _level(cp, cs[CS_DIR])
    cs[CS_ACC] += u_c
    cs[CS_NACC] += 1.0
    if cs[CS_NACC] * T >= cp[CR_PERIOD] - 0.5 * T:
        y = _sos_filter(cp, cs, cs[CS_ACC] / cs[CS_NACC])
        cs[CS_DIR] = _sgn(y - cs[CS_YPREV])
        cs[CS_YPREV] = y
        cs[CS_ACC] = 0.0
        cs[CS_NACC] = 0.0
    return _level(cp, cs[CS_DIR])


@njit(cache=True, error_model="numpy")
def knocker_step(cp: np.ndarray, cs: np.ndarray, u_c: float, T: float) -> float:
    """Seed eqs. 4.6-4.8, Hagglund's knocker (2002) [N].

    A pulse starts every ``hk`` seconds (the first at the first tick) and lasts ``tau``;
    during a pulse ``u_f = Fs_pos`` or ``-Fs_neg`` by the sign of ``u_c`` (``DIR_CONTROL``,
    the seed's rig) or of ``u_c(t) - u_c(t_p)``, ``t_p`` the previous pulse's start
    (``DIR_DELTA``, Hagglund; the first pulse has no reference and stays off).
    """
    if cs[KS_STARTED] == 0.0:
        cs[KS_STARTED] = 1.0
        cs[KS_USTART] = u_c
        cs[KS_UREF] = u_c
    elif cs[KS_N] * T >= cp[KN_HK] - 0.5 * T:
        cs[KS_N] = 0.0
        cs[KS_UREF] = cs[KS_USTART]
        cs[KS_USTART] = u_c
    on = cs[KS_N] * T < cp[KN_TAU] - 0.5 * T
    cs[KS_N] += 1.0
    if not on:
        return 0.0
    if cp[KN_DIR] == DIR_CONTROL:
        return _level(cp, u_c)
    return _level(cp, u_c - cs[KS_UREF])


@njit(cache=True, error_model="numpy")
def compensator_step(
    code: int, cp: np.ndarray, cs: np.ndarray, x: float, th: float, v: float, om: float,
    u_c: float, T: float,
) -> float:
    """Compensation force [N] of compensator ``code`` for one controller tick.

    Inputs are the measured state ``x`` [m], ``th`` [rad], ``v`` [m/s], ``om`` [rad/s],
    the controller force ``u_c`` [N] and the period ``T`` [s]. Code 0 is "none". No
    allocation, no clock: time enters only through ``T``.
    """
    if code == COMP_COULOMB:
        return coulomb_step(cp, v)
    if code == COMP_KARNOPP:
        return karnopp_step(cp, th, om, v, u_c)
    if code == COMP_LUGRE:
        return lugre_observer_step(cp, cs, v, u_c, T)
    if code == COMP_CR:
        return cr_step(cp, cs, u_c, T)
    if code == COMP_KNOCKER:
        return knocker_step(cp, cs, u_c, T)
    return 0.0


# Simulator state vector layout: plant, observer, ramp state machine, tick counter.
(ST_X, ST_TH, ST_V, ST_OM, ST_Z, ST_VHAT, ST_OMHAT, ST_XPREV, ST_THPREV, ST_RDIR, ST_RPHASE,
 ST_RT0, ST_RX0, ST_TICK) = range(14)
N_STATE = 14


@njit(cache=True, error_model="numpy")
def init_state(x0: np.ndarray, sens: np.ndarray, ramp: np.ndarray, has_rod: bool,
               out: np.ndarray) -> None:
    """Fill simulator state ``out`` from the plant state ``x0 = [x, th, xdot, thdot, z]``."""
    for j in range(5):
        out[j] = x0[j]
    out[ST_VHAT], out[ST_OMHAT] = x0[2], x0[3]
    out[ST_XPREV] = _quantize(x0[0], sens[S_XRES])
    out[ST_THPREV] = _quantize(_wrap(x0[1]), sens[S_THRES]) if has_rod else 0.0
    out[ST_RDIR] = ramp[RAMP_DIR0]
    out[ST_RPHASE] = 0.0
    out[ST_RT0] = 0.0
    out[ST_RX0] = out[ST_XPREV]
    out[ST_TICK] = 0.0


# nogil: fricq.physics.simulate formats and writes finished chunks in other threads while
# the next chunk runs
@njit(cache=True, error_model="numpy", nogil=True)
def simulate_kernel(
    mech: np.ndarray, code: int, fp: np.ndarray, sens: np.ndarray, K: np.ndarray,
    T: float, n_sub: int, n_ticks: int, st: np.ndarray, mode: int,
    i_open: np.ndarray, ramp: np.ndarray, i_limit: float, noise: np.ndarray,
    comp_code: int, cp: np.ndarray, cs: np.ndarray, out: np.ndarray,
) -> None:
    """Simulate the cart-pendulum for ``n_ticks`` controller periods, filling ``out``.

    ``st`` is the simulator state (``ST_*`` layout, from :func:`init_state`), updated in
    place so consecutive calls continue one run exactly. Each tick: sample the sensors
    (nearest-count quantisation, filtered-derivative velocities), compute the command for
    the mode (state feedback plus compensator, a given current, or the ramp state
    machine), hold it for ``n_sub`` semi-implicit Euler sub-steps of the nonlinear plant
    with friction. ``out[:, k]`` receives the channels ``OUT_*`` at tick ``k``, sampled at
    the start of the tick.
    """
    M, mr, L, J, g = mech[R_M], mech[R_MROD], mech[R_L], mech[R_J], mech[R_G]
    beta, piv_b, piv_c = mech[R_BETA], mech[R_PIV_B], mech[R_PIV_C]
    has_rod = mr > 0.0
    a = J + mr * L * L
    mL = mr * L
    h = T / n_sub
    x, th, v, om, z = st[ST_X], st[ST_TH], st[ST_V], st[ST_OM], st[ST_Z]
    vhat, omhat, x_prev, th_prev = st[ST_VHAT], st[ST_OMHAT], st[ST_XPREV], st[ST_THPREV]
    r_dir, r_phase, r_t0, r_x0 = st[ST_RDIR], st[ST_RPHASE], st[ST_RT0], st[ST_RX0]
    tick0 = st[ST_TICK]
    xres, thres, vel_hz = sens[S_XRES], sens[S_THRES], sens[S_VEL_HZ]
    alpha = math.exp(-2.0 * math.pi * vel_hz * T) if vel_hz > 0.0 else 0.0
    for k in range(n_ticks):
        t = (tick0 + k) * T
        xm = _quantize(x, xres)
        thm = _quantize(_wrap(th), thres) if has_rod else 0.0
        if vel_hz <= 0.0:
            vhat, omhat = v, om
        elif tick0 + k > 0:
            vhat = alpha * vhat + (1.0 - alpha) * (xm - x_prev) / T
            omhat = alpha * omhat + (1.0 - alpha) * _wrap(thm - th_prev) / T
        x_prev, th_prev = xm, thm
        u_c = 0.0
        u_f = 0.0
        if mode == MODE_CLOSED:
            u_c = -(K[0] * xm + K[1] * thm + K[2] * vhat + K[3] * omhat)
            u_f = compensator_step(comp_code, cp, cs, xm, thm, vhat, omhat, u_c, T)
            i_cmd = (u_c + u_f) / beta
        elif mode == MODE_OPEN:
            i_cmd = i_open[k]
        else:
            if r_phase == 0.0:
                i_cmd = r_dir * min(ramp[RAMP_RATE] * (t - r_t0), ramp[RAMP_IMAX])
                if abs(xm - r_x0) >= ramp[RAMP_TRAVEL]:
                    r_phase, r_t0, i_cmd = 1.0, t, 0.0
            else:
                i_cmd = 0.0
                if t - r_t0 >= ramp[RAMP_REST]:
                    r_phase, r_t0, r_x0, r_dir = 0.0, t, xm, -r_dir
        if i_limit > 0.0:
            i_cmd = min(max(i_cmd, -i_limit), i_limit)
        F_e = beta * i_cmd
        out[OUT_I, k] = i_cmd + noise[k]
        out[OUT_X, k] = xm
        out[OUT_TH, k] = thm
        out[OUT_XD, k] = vhat
        out[OUT_THD, k] = omhat
        out[OUT_XT, k] = x
        out[OUT_THT, k] = _wrap(th)
        out[OUT_VT, k] = v
        out[OUT_OMT, k] = om
        out[OUT_UC, k] = u_c
        out[OUT_UF, k] = u_f
        f_sum = 0.0
        for _ in range(n_sub):
            if has_rod:
                s, c = math.sin(th), math.cos(th)
                tau_p = piv_b * om + piv_c * _sign(om)
                G = mL * g * s - tau_p
                M_eff = (M + mr) - mL * mL * c * c / a
                F_req = F_e - mL * s * om * om + mL * c * G / a
            else:
                c, G = 0.0, 0.0
                M_eff = M
                F_req = F_e
            if code == LUGRE:
                F = lugre_force(fp, z, v)
                z = lugre_step(fp, z, v, h)
            else:
                F = static_friction(code, fp, v, F_req + M_eff * v / h)
            xdd = (F_req - F) / M_eff
            v_new = v + h * xdd
            if code != LUGRE and v * v_new < 0.0:
                # the velocity reverses inside the sub-step: stop at zero and let the next
                # sub-step's stick test decide (zero-crossing detection)
                v_new = 0.0
            if has_rod:
                om += h * (G + mL * c * xdd) / a
                th += h * om
            v = v_new
            x += h * v
            f_sum += F
        out[OUT_F, k] = f_sum / n_sub
    st[ST_X], st[ST_TH], st[ST_V], st[ST_OM], st[ST_Z] = x, th, v, om, z
    st[ST_VHAT], st[ST_OMHAT], st[ST_XPREV], st[ST_THPREV] = vhat, omhat, x_prev, th_prev
    st[ST_RDIR], st[ST_RPHASE], st[ST_RT0], st[ST_RX0] = r_dir, r_phase, r_t0, r_x0
    st[ST_TICK] = tick0 + n_ticks


@njit(cache=True, parallel=True)
def simulate_batch_kernel(
    mechs: np.ndarray, code: int, fps: np.ndarray, sens: np.ndarray, K: np.ndarray,
    T: float, n_sub: int, n_ticks: int, states: np.ndarray, mode: int,
    i_open: np.ndarray, ramp: np.ndarray, i_limit: float, noise: np.ndarray,
    out: np.ndarray,
) -> None:
    """Run :func:`simulate_kernel` for each row of ``mechs`` (mechanics) and ``fps``
    (friction parameter sets) in parallel threads. Shapes: ``states`` (n_sets, N_STATE),
    ``i_open`` and ``noise``
    (n_sets, n_ticks), ``out`` (n_sets, N_OUT, n_ticks). No compensator."""
    for j in prange(fps.shape[0]):
        cp = np.zeros(1)
        cs = np.zeros(1)
        simulate_kernel(mechs[j], code, fps[j], sens, K, T, n_sub, n_ticks, states[j], mode,
                        i_open[j], ramp, i_limit, noise[j], 0, cp, cs, out[j])


@njit(cache=True, error_model="numpy")
def cart_velocity_kernel(code: int, fp: np.ndarray, push: np.ndarray, m_eff: np.ndarray,
                         dt: float, n_sub: int, v0: float, v_reset: np.ndarray,
                         out: np.ndarray) -> None:
    """Cart velocity driven by a measured push (seed eq. 3.11), friction model ``code``.

    ``m_eff[k] vdot = push[k] - F`` with the push ``F_e + F_rod`` [N] held over each sample
    ``dt`` [s] and ``n_sub`` sub-steps; the rod is not simulated (its measured reaction is
    in ``push``), so the cart alone is stable open loop. ``out[k]`` is the velocity at the
    start of sample ``k`` [m/s]; where ``v_reset[k]`` is not NaN the velocity is set to it
    first (multiple shooting). LuGre is not supported here (static models only).
    """
    h = dt / n_sub
    v = v0
    for k in range(push.size):
        if not math.isnan(v_reset[k]):
            v = v_reset[k]
        out[k] = v
        for _ in range(n_sub):
            F = static_friction(code, fp, v, push[k] + m_eff[k] * v / h)
            v_new = v + h * (push[k] - F) / m_eff[k]
            if v * v_new < 0.0:
                v_new = 0.0
            v = v_new


# ---- one-coordinate plant (fricq.physics.plant) -----------------------------------------
# In this file, not in plant.py, for the reason the compensator kernels are: numba's on-disk
# cache of a kernel is keyed by its own file, and this one calls the friction laws and
# compensator_step above (a cached copy in plant.py would keep an old compensator).

# Plant vector layout.
(PL_INERTIA, PL_MGL, PL_VOLT, PL_BETA, PL_KT, PL_R, PL_VGAIN, PL_PID, PL_KP, PL_KI, PL_KD,
 PL_ULIM, PL_XRES, PL_ALPHA) = range(14)
N_PLANT = 14
# Output rows of the plant kernel, per controller tick.
PO_U, PO_X, PO_XD, PO_XT, PO_VT, PO_F, PO_DRIVE, PO_UF = range(8)
N_PLANT_OUT = 8


@njit(cache=True, error_model="numpy")
def plant_kernel(pl: np.ndarray, code: int, fp: np.ndarray, T: float, n_sub: int,
                 n: int, state: np.ndarray, u_log: np.ndarray, x_ref: np.ndarray,
                 enable: np.ndarray, comp_code: int, cp: np.ndarray, cs: np.ndarray,
                 out: np.ndarray) -> None:
    """Simulate ``n`` controller periods of the one-coordinate plant, filling ``out``.

    ``state`` = ``[x, v, z, vhat, x_prev, integral, started]``, updated in place. Under a
    ``pid`` controller, compensator ``comp_code`` (``cp, cs``, :func:`compensator_step`)
    adds its force, converted to command units, to the pid command before the clip.
    ``enable[k] > 0`` where the drive is on in tick ``k``; in a tick where it is off the
    command is 0 and the drive applies no force (no back-EMF: the bridge is open), the pid
    integrator holds its value (no wind-up while nothing acts) and the compensator is not
    stepped.
    """
    inertia, mgl = pl[PL_INERTIA], pl[PL_MGL]
    volt, beta, kt, R, vgain = pl[PL_VOLT] > 0.0, pl[PL_BETA], pl[PL_KT], pl[PL_R], pl[PL_VGAIN]
    pid, kp, ki, kd = pl[PL_PID] > 0.0, pl[PL_KP], pl[PL_KI], pl[PL_KD]
    ulim, xres, alpha = pl[PL_ULIM], pl[PL_XRES], pl[PL_ALPHA]
    # force per unit of command [N or N m per A, V or duty]. A voltage drive's is its
    # stall torque kt vgain / R: the controller's request u_c and the compensator's extra
    # command leave the back-EMF -kt^2 v / R out, which stays the plant's velocity damping
    # (the winding's current is what the command changes; the loop and the back-EMF are the
    # same with or without the compensator)
    per_cmd = kt * vgain / R if volt else beta
    x, v, z, vhat, x_prev, integ = state[0], state[1], state[2], state[3], state[4], state[5]
    started = state[6] > 0.0
    h = T / n_sub
    for k in range(n):
        xm = _quantize(x, xres)
        if alpha < 0.0:
            vhat = v
        elif started:
            vhat = alpha * vhat + (1.0 - alpha) * (xm - x_prev) / T
        x_prev = xm
        started = True
        du = 0.0
        on = enable[k] > 0.0
        if not on:
            u = 0.0
        elif pid:
            e = x_ref[k] - xm
            integ += e * T
            u = kp * e + ki * integ - kd * vhat
            if comp_code != COMP_NONE:
                # one coordinate, no rod: the compensator sees angle and rate 0
                du = compensator_step(comp_code, cp, cs, xm, 0.0, vhat, 0.0, per_cmd * u,
                                      T) / per_cmd
                u += du
        else:
            u = u_log[k]
        if ulim > 0.0:
            u = min(max(u, -ulim), ulim)
        out[PO_U, k] = u
        out[PO_X, k] = xm
        out[PO_XD, k] = vhat
        out[PO_XT, k] = x
        out[PO_VT, k] = v
        out[PO_UF, k] = du
        f_sum = 0.0
        d_sum = 0.0
        for _ in range(n_sub):
            if not on:
                drive = 0.0
            elif volt:
                drive = kt * (u * vgain - kt * v) / R
            else:
                drive = beta * u
            F_req = drive - mgl * math.sin(x)
            if code == LUGRE:
                F = lugre_force(fp, z, v)
                z = lugre_step(fp, z, v, h)
            else:
                F = static_friction(code, fp, v, F_req + inertia * v / h)
            v_new = v + h * (F_req - F) / inertia
            if code != LUGRE and v * v_new < 0.0:
                v_new = 0.0  # reversal inside the sub-step: the next stick test decides
            v = v_new
            x += h * v
            f_sum += F
            d_sum += drive
        out[PO_F, k] = f_sum / n_sub
        out[PO_DRIVE, k] = d_sum / n_sub
    state[0], state[1], state[2], state[3], state[4], state[5] = x, v, z, vhat, x_prev, integ
    state[6] = 1.0
