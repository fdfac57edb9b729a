"""An independent, higher-fidelity plant for the concealed-effect benchmark (DIAGNOSE.md 4.1).

Used by the tests and ``benchmarks/diagnose`` only: it shares no kernel with
:mod:`fricq.physics`, so the diagnosis is not fitting its own generator (the "inverse crime").

Plant: the nonlinear cart-pendulum of DIAGNOSE.md 2.1 integrated by classical RK4 at
``n_sub`` sub-steps per controller tick, with a LuGre friction (stiff bristles,
``sigma0 = 1e5`` N/m, i.e. 8 um pre-sliding, a third of an encoder count) whose
steady-state curve is Karnopp-like: ``g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2)`` with a
Stribeck velocity of 2 mm/s, far below the velocity resolution. Sensor chain: quantised
encoders, backward-difference velocity through a first-order filter, the logged current is
the command plus white noise. The concealed effects are hooks in the same kernel;
``presliding`` sets the bristle stiffness (``sigma1 = 2 sqrt(sigma0 M)`` follows it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from fricq._typing import FloatArray
from fricq.io.recording import Recording
from fricq.physics.cartpole import lqr_gains
from fricq.rig import Controller, FrictionParams, Mechanics, Rig, Sensors

__all__ = ["CASES", "HOOKS", "BenchmarkCase", "benchmark_rig", "generate", "simulate_effects"]

# parameter-vector slots of the kernel
_P = {name: k for k, name in enumerate((
    "M", "m", "L", "J", "g", "beta", "Bp", "Fc_pos", "Fc_neg", "Fs", "vs", "b", "sigma0",
    "spring_k", "spring_x0", "tilt", "patch_lo", "patch_hi", "patch_gain", "piv_b", "piv_c",
    "delay", "lag", "i_max", "cog_a", "cog_p", "scale", "load_mu"))}


def benchmark_rig() -> Rig:
    """The IP02-like rig of DIAGNOSE.md 4.1 as the tool sees it (nominal values).

    Returns
    -------
    Rig
        M = 0.69 kg, m = 0.23 kg, L = 0.33 m, beta = 2.79 N/A, LQR gains at 1 kHz, a 4 A
        limit, 0.02 A current noise; friction: the asymmetric Karnopp of B0.
    """
    mech = Mechanics(M=0.69, m=0.23, L=0.33, J=7.88e-3, beta=2.79, pivot_viscous=0.0024)
    K = lqr_gains(mech, Q=(30.0, 200.0, 1.0, 2.0), R=1.0 / mech.beta**2)
    return Rig(mechanics=mech, sensors=Sensors(current_noise=0.02),
               controller=Controller(K=(float(K[0]), float(K[1]), float(K[2]), float(K[3])),
                                     sample_time=1e-3, current_limit=4.0),
               friction=FrictionParams(model="karnopp", Fs_pos=1.0, Fs_neg=1.0, Fc_pos=0.8,
                                       Fc_neg=0.75, Fv_pos=2.0, Fv_neg=2.0, DV=1e-4),
               source="<benchmark>")


@dataclass(frozen=True, slots=True)
class BenchmarkCase:
    """One concealed-effect case: the effect name and its true parameters [SI].

    Attributes
    ----------
    name : str
        Case label (B0, B1, ...).
    effect : str or None
        Catalogue name of the concealed effect, None for the null.
    parameters : dict
        Its true parameters in catalogue units.
    tolerance : dict
        Relative tolerance per parameter for the score.
    alternatives_ok : tuple of str
        Other names that count as a correct naming (exact confounds).
    """

    name: str
    effect: str | None
    parameters: dict[str, float] = field(default_factory=dict)
    tolerance: dict[str, float] = field(default_factory=dict)
    alternatives_ok: tuple[str, ...] = ()


#: The benchmark cases (DIAGNOSE.md 4.2), sized to stay concealed on this rig.
CASES: dict[str, BenchmarkCase] = {c.name: c for c in (
    BenchmarkCase("B0", None),
    BenchmarkCase("B1", "stribeck", {"vs": 0.02, "delta_F": 0.5},
                  {"vs": 0.4, "delta_F": 0.3}),
    # LuGre bristles 10x softer than the plant's default: Fc/sigma0 = 78 um = 3.4 counts;
    # tolerance 0.5: sigma0 in [0.5, 1.5] x true (within a factor of 2 downward)
    BenchmarkCase("B2", "presliding", {"sigma0": 1e4}, {"sigma0": 0.5}),
    BenchmarkCase("B3", "position_dependent_friction",
                  {"x_lo": 0.018, "x_hi": 0.042, "gain": 0.6},
                  {"gain": 0.3}),
    BenchmarkCase("B4", "cable_spring", {"k": 4.0, "x0": 0.015}, {"k": 0.3}),
    BenchmarkCase("B5", "rail_tilt", {"force": 0.158}, {"force": 0.3}),
    BenchmarkCase("B6", "pivot_friction", {"b": 0.0, "c": 1.0e-3}, {"c": 0.35}),
    BenchmarkCase("B7", "actuator_delay", {"delay": 0.004}, {"delay": 0.3}),
    BenchmarkCase("B7l", "actuator_lag", {"tau": 0.003}, {"tau": 0.35}, ("actuator_delay",)),
    BenchmarkCase("B8", "current_saturation", {"i_max": 1.6}, {"i_max": 0.1}),
    BenchmarkCase("B9", "force_constant_error", {"scale": 0.92}, {"scale": 0.03},
                  ("payload_mass",)),
    BenchmarkCase("B9m", "payload_mass", {"delta_M": 0.12}, {"delta_M": 0.35},
                  ("force_constant_error",)),
    BenchmarkCase("B10", "cogging", {"amplitude": 0.25, "pitch": 0.0127},
                  {"amplitude": 0.3, "pitch": 0.05}),
)}


def _param_vector(rig: Rig, effect: str | None, params: dict[str, float],
                  p: FloatArray | None = None) -> FloatArray:
    mech, fr = rig.mechanics, rig.friction
    if p is not None:
        return _add_effect(p, fr, effect, params)
    p = np.zeros(len(_P))
    for key, val in (("M", mech.M), ("m", mech.m), ("L", mech.L), ("J", mech.J),
                     ("g", mech.g), ("beta", mech.beta), ("Bp", mech.pivot_viscous),
                     ("Fc_pos", fr.Fc_pos), ("Fc_neg", fr.Fc_neg),
                     ("Fs", 0.5 * (fr.Fs_pos + fr.Fs_neg)), ("vs", 0.002),
                     ("b", 0.5 * (fr.Fv_pos + fr.Fv_neg)), ("sigma0", 1e5), ("scale", 1.0),
                     ("cog_p", 1.0)):
        p[_P[key]] = val
    return _add_effect(p, fr, effect, params)


def _add_effect(p: FloatArray, fr: FrictionParams, effect: str | None,
                params: dict[str, float]) -> FloatArray:
    if effect == "stribeck":
        p[_P["vs"]] = params["vs"]
        p[_P["Fs"]] = 0.5 * (fr.Fc_pos + fr.Fc_neg) + params["delta_F"]
    elif effect == "position_dependent_friction":
        p[_P["patch_lo"]], p[_P["patch_hi"]] = params["x_lo"], params["x_hi"]
        p[_P["patch_gain"]] = params["gain"]
    elif effect == "cable_spring":
        p[_P["spring_k"]], p[_P["spring_x0"]] = params["k"], params["x0"]
    elif effect == "rail_tilt":
        p[_P["tilt"]] = params["force"]
    elif effect == "pivot_friction":
        p[_P["piv_b"]], p[_P["piv_c"]] = max(params.get("b", 0.0), 0.0), params["c"]
    elif effect == "actuator_delay":
        p[_P["delay"]] = params["delay"]
    elif effect == "actuator_lag":
        p[_P["lag"]] = params["tau"]
    elif effect == "current_saturation":
        p[_P["i_max"]] = params["i_max"]
    elif effect == "force_constant_error":
        p[_P["scale"]] = params["scale"]
    elif effect == "payload_mass":
        p[_P["M"]] += params["delta_M"]
    elif effect == "cogging":
        p[_P["cog_a"]], p[_P["cog_p"]] = params["amplitude"], params["pitch"]
    elif effect == "presliding":
        p[_P["sigma0"]] = params["sigma0"]
    elif effect == "load_dependent_friction":
        p[_P["load_mu"]] = params["mu"]
    elif effect is not None:
        msg = f"the generator has no hook for {effect!r}"
        raise ValueError(msg)
    return p


#: Effects the plant has a hook for.
HOOKS = ("stribeck", "position_dependent_friction", "cable_spring", "rail_tilt",
         "pivot_friction", "actuator_delay", "actuator_lag", "current_saturation",
         "force_constant_error", "payload_mass", "cogging", "presliding",
         "load_dependent_friction")


def simulate_effects(rig: Rig, effects: list[tuple[str, dict[str, float]]], *,
                     duration: float, seed: int = 0, n_sub: int = 50) -> Recording:
    """Closed-loop run of `rig` (its friction as the Karnopp-like base) plus `effects`.

    Used for the closed-loop re-simulation before/after a finding: effects without a
    hook (see :data:`HOOKS`) are left out.
    """
    p = _param_vector(rig, None, {})
    for name, params in effects:
        if name in HOOKS:
            p = _param_vector(rig, name, params, p)
    return _simulate(rig, p, duration=duration, seed=seed, n_sub=n_sub, source="<model>")


def _simulate(rig: Rig, p: FloatArray, *, duration: float, seed: int, n_sub: int,
              source: str) -> Recording:
    T = rig.controller.sample_time
    n = int(round(duration / T)) + int(round(1.0 / T))
    rng = np.random.default_rng(seed)
    noise = rng.normal(0.0, rig.sensors.current_noise, n)
    x0 = np.array([rng.uniform(-0.01, 0.01), np.deg2rad(rng.uniform(-0.2, 0.2)), 0.0, 0.0])
    res = np.array([rig.sensors.x_resolution, rig.sensors.theta_resolution,
                    rig.sensors.velocity_filter_hz])
    limit = rig.controller.current_limit or 1e9
    out = np.zeros((7, n))
    _run(p, np.asarray(rig.controller.K, dtype=float), T, int(n_sub), n, res, float(limit),
         noise, x0, out)
    k0 = int(round(1.0 / T))
    t = np.arange(n - k0) * T
    return Recording(t=t, i=out[0, k0:], x=out[1, k0:], theta=out[2, k0:],
                     xdot=out[3, k0:], thetadot=out[4, k0:], source=source,
                     meta={"format": "simulation"})


@numba.njit(cache=True, nogil=True)
def _deriv(p: np.ndarray, s: np.ndarray, i_app: float, out: np.ndarray) -> None:
    x, th, v, om, z = s[0], s[1], s[2], s[3], s[4]
    M, m, L, J, g = p[0], p[1], p[2], p[3], p[4]
    beta = p[5] * p[26]
    fc = p[7] if v >= 0.0 else p[8]
    if p[18] != 0.0:  # a friction patch with 1 mm soft edges
        w = 0.5 * (math.tanh((x - p[16]) / 1e-3) - math.tanh((x - p[17]) / 1e-3))
        fc *= 1.0 + p[18] * w
    fs = p[9] * fc / (0.5 * (p[7] + p[8]))
    # load-dependent friction: the Coulomb and break-away levels rise by mu |beta i|
    lf = p[27] * abs(beta * i_app)
    gv = fc + lf + (fs - fc) * math.exp(-(v / p[10]) ** 2)
    sigma0 = p[12]
    sigma1 = 2.0 * math.sqrt(sigma0 * M)
    zdot = v - sigma0 * abs(v) * z / gv
    F = sigma0 * z + sigma1 * zdot + p[11] * v
    F_ext = -p[13] * (x - p[14]) + p[15]
    if p[24] != 0.0:
        F_ext += p[24] * math.sin(2.0 * math.pi * x / p[25])
    tau = p[6] * om + p[19] * om + p[20] * math.tanh(om / 1e-3)
    a = J + m * L * L
    mL = m * L
    sn, cs = math.sin(th), math.cos(th)
    # fricq's sign convention (fricq.physics.cartpole), solved as a 2x2 system:
    # [[M+m, -mL c], [-mL c, a]] [xdd, thdd] = [f1, f2]
    f1 = beta * i_app - F + F_ext - mL * sn * om * om
    f2 = mL * g * sn - tau
    det = (M + m) * a - mL * mL * cs * cs
    xdd = (a * f1 + mL * cs * f2) / det
    thdd = ((M + m) * f2 + mL * cs * f1) / det
    out[0], out[1], out[2], out[3], out[4] = v, om, xdd, thdd, zdot


@numba.njit(cache=True, nogil=True)
def _run(p: np.ndarray, K: np.ndarray, T: float, n_sub: int, n: int, res: np.ndarray,
         i_limit: float, noise: np.ndarray, x0: np.ndarray, out: np.ndarray) -> None:
    s = np.zeros(5)
    s[:4] = x0
    h = T / n_sub
    k1, k2, k3, k4, tmp = np.zeros(5), np.zeros(5), np.zeros(5), np.zeros(5), np.zeros(5)
    alpha = math.exp(-2.0 * math.pi * res[2] * T)
    vhat = omhat = 0.0
    xq_prev = round(s[0] / res[0]) * res[0]
    thq_prev = round(s[1] / res[1]) * res[1]
    n_hist = int(p[21] / h) + 2
    hist = np.zeros(n_hist)  # applied-current history on the sub-step grid
    i_lag = 0.0
    step = 0
    for k in range(n):
        xq = round(s[0] / res[0]) * res[0]
        thq = round(s[1] / res[1]) * res[1]
        if k > 0:
            vhat = alpha * vhat + (1.0 - alpha) * (xq - xq_prev) / T
            omhat = alpha * omhat + (1.0 - alpha) * (thq - thq_prev) / T
        xq_prev, thq_prev = xq, thq
        i_cmd = -(K[0] * xq + K[1] * thq + K[2] * vhat + K[3] * omhat) / p[5]
        i_cmd = min(max(i_cmd, -i_limit), i_limit)
        out[0, k], out[1, k], out[2, k] = i_cmd + noise[k], xq, thq
        out[3, k], out[4, k] = vhat, omhat
        out[5, k], out[6, k] = s[0], s[2]
        for _ in range(n_sub):
            hist[step % n_hist] = i_cmd
            lagged = hist[(step - int(p[21] / h)) % n_hist] if step >= int(p[21] / h) else 0.0
            if p[22] > 0.0:
                i_lag += (lagged - i_lag) * (1.0 - math.exp(-h / p[22]))
                i_app = i_lag
            else:
                i_app = lagged
            if p[23] > 0.0:
                i_app = min(max(i_app, -p[23]), p[23])
            _deriv(p, s, i_app, k1)
            for j in range(5):
                tmp[j] = s[j] + 0.5 * h * k1[j]
            _deriv(p, tmp, i_app, k2)
            for j in range(5):
                tmp[j] = s[j] + 0.5 * h * k2[j]
            _deriv(p, tmp, i_app, k3)
            for j in range(5):
                tmp[j] = s[j] + h * k3[j]
            _deriv(p, tmp, i_app, k4)
            for j in range(5):
                s[j] += h * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]) / 6.0
            step += 1


def generate(case: str | BenchmarkCase, *, seed: int = 0, duration: float = 60.0,
             rig: Rig | None = None, n_sub: int = 50,
             parameters: dict[str, float] | None = None) -> tuple[Recording, dict[str, Any]]:
    """Generate one benchmark recording and its truth.

    Parameters
    ----------
    case : str or BenchmarkCase
        A key of :data:`CASES` or a case.
    seed : int
        Seed of the current noise and the initial lean.
    duration : float
        Record length [s].
    rig : Rig, optional
        Nominal rig (default :func:`benchmark_rig`).
    n_sub : int
        RK4 steps per controller tick.
    parameters : dict, optional
        Override the case's effect parameters.

    Returns
    -------
    recording : Recording
        The logged signals (commanded current with noise, quantised encoders, filtered
        velocities); the first second is dropped.
    truth : dict
        ``{"case", "effect", "parameters", "seed"}``.
    """
    bc = CASES[case] if isinstance(case, str) else case
    rig = rig or benchmark_rig()
    params = dict(bc.parameters if parameters is None else parameters)
    p = _param_vector(rig, bc.effect, params)
    rec = _simulate(rig, p, duration=duration, seed=seed, n_sub=n_sub,
                    source=f"<{bc.name} seed {seed}>")
    truth = {"case": bc.name, "effect": bc.effect, "parameters": params, "seed": seed}
    return rec, truth
