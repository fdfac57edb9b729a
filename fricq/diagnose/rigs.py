"""Rig kinds beyond the cart in ``fricq diagnose`` (issue 14): a plain axis, a rotary joint.

The diagnosis machinery (:mod:`fricq.diagnose.residuals`, :mod:`fricq.diagnose.select`,
:mod:`fricq.diagnose.shooting`) works on the cart equation of a current-driven rig. A
one-coordinate rig (``docs/models.md``)::

    inertia xdd = D(u) + K(x, v) - F(v) - F_extra

is put into that form without changing its physics:

* the **drive command** ``D(u)`` takes the place of ``beta i`` (``beta = 1``, so the
  "current" is a force [N] or torque [N m]): ``beta u`` for a current-driven actuator,
  ``kt V(u) / R`` for a voltage-driven one (``V = u`` or ``u supply`` for a PWM duty);
* the **known forces** ``K = -kt^2 v / R - mgl sin(x)`` (the back-EMF of a voltage drive,
  the gravity load of a rotary joint) are functions of the measured motion, added to the
  weak-form target (:meth:`PlantWeakData.cart_target`) and to the multiple-shooting push
  (read at the measured state, like the cart's rod reaction);
* the inertia (the axis mass, the joint's ``J``) takes the place of ``M + m``; there is no
  rod (its angle is zero, so the rod equation is empty and ``pivot_friction`` never
  reaches its effect-size floor).

Keeping ``K`` out of the command matters for the input-path effects: an actuator delay,
lag, saturation or force-constant error acts on what the amplifier is told (``D``), not on
the back-EMF or on gravity. The identify baseline is :func:`fricq.identify.identify`,
which sees the same rig through :func:`fricq.physics.plant.force_view` (``D + K`` as the
force of an axis of the rig's inertia; the inertia and gravity load are the rig file's).

Units: on an axis forces are N and positions m; on a rotary joint torques are N m and
angles rad (:func:`units`). The catalogue's parameters keep their names and take these
units (a "spring" on a joint is N m/rad, a "payload" kg m^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from fricq._typing import FloatArray
from fricq.diagnose.residuals import WeakData, weak_data
from fricq.errors import RigError
from fricq.io.recording import Recording
from fricq.physics.plant import measured_velocity
from fricq.rig import FrictionParams, Mechanics, Rig
from fricq.units import axis_units

__all__ = ["DIAGNOSABLE_KINDS", "PlantWeakData", "applied_command", "check_diagnosable",
           "drive_command", "is_plant", "known_force", "plant_closed_loop", "plant_mechanics",
           "plant_weak_data", "simulate_plant_effects", "units", "with_known_forces",
           "without_rod"]

#: Rig kinds (``mechanics/actuator/controller``) the diagnosis handles.
DIAGNOSABLE_KINDS = ("cart/current/state_feedback",
                     *(f"{m}/{a}/{c}" for m in ("axis", "rotary")
                       for a in ("current", "voltage") for c in ("pid", "none")))
#: Integration sub-steps per controller period of the closed-loop re-simulation.
N_SUB = 4
#: Effects the closed-loop re-simulation of a one-coordinate rig cannot hold.
_NOT_SIMULATED = ("presliding", "pivot_friction", "backlash", "rail_tilt", "cogging")


def check_diagnosable(rig: Rig) -> None:
    """Refuse a rig kind the diagnosis does not handle, in one line.

    Raises
    ------
    RigError
        For any kind outside :data:`DIAGNOSABLE_KINDS` (e.g. a cart without its state
        feedback, or an axis under state feedback: no replicate plant holds them).
    """
    if rig.kind not in DIAGNOSABLE_KINDS:
        msg = (f"diagnose does not handle rig kind {rig.kind} (it handles "
               "cart/current/state_feedback and an axis or rotary joint, current- or "
               "voltage-driven, under pid or none)")
        raise RigError(msg, key="rig.kind", source=rig.source)


def is_plant(rig: Rig) -> bool:
    """True for a one-coordinate rig (axis or rotary joint), diagnosed by this module."""
    return rig.mechanics.kind != "cart"


def units(rig: Rig) -> dict[str, str]:
    """The units of the diagnosis of `rig`: force, position, velocity, inertia, and the
    coefficients of a viscous term and of a spring (:func:`fricq.units.axis_units`)."""
    u = axis_units(rig.mechanics.kind)
    return {"force": u.force, "position": u.position, "velocity": u.speed,
            "inertia": u.mass, "viscous": u.damping, "stiffness": u.stiffness}


def drive_command(rig: Rig, u: Any) -> Any:
    """The command part of the drive force [N or N m] for the logged command `u`.

    ``beta u`` (current-driven) or ``kt V / R`` (voltage-driven, ``V = u`` or
    ``u supply``); the back-EMF is in :func:`known_force`.
    """
    act = rig.actuator
    if act.kind == "current":
        return rig.mechanics.beta * u
    volts = u * act.supply if act.input == "duty" else u
    return act.kt * volts / act.R


def drive_gain(rig: Rig) -> float:
    """``d D / d u``: force per unit of logged command [N/A, N m/duty, ...]."""
    return float(drive_command(rig, 1.0))


def back_emf(rig: Rig, v: Any) -> Any:
    """The back-EMF torque ``-kt^2 v / R`` of a voltage drive [N m] (zero otherwise)."""
    act = rig.actuator
    if act.kind == "voltage":
        return -act.kt * act.kt / act.R * np.asarray(v, dtype=float)
    return np.zeros_like(np.asarray(v, dtype=float))


def known_force(rig: Rig, x: Any, v: Any) -> Any:
    """The modelled forces besides drive command and friction [N or N m]: the back-EMF
    ``-kt^2 v / R`` of a voltage drive and the gravity load ``-mgl sin(x)`` of a joint."""
    mech = rig.mechanics
    f = np.zeros_like(np.asarray(x, dtype=float)) + back_emf(rig, v)
    if mech.kind == "rotary" and mech.mgl != 0.0:
        f = f - mech.mgl * np.sin(np.asarray(x, dtype=float))
    return f


def plant_mechanics(rig: Rig) -> Mechanics:
    """The cart-equation mechanics of a one-coordinate rig: its inertia as the mass, no
    rod, ``beta = 1`` (the "current" is the drive command in N or N m)."""
    mech = rig.mechanics
    return Mechanics(kind="axis", M=mech.inertia, m=0.0, J=0.0, g=mech.g, beta=1.0)


@dataclass(frozen=True, slots=True, eq=False)
class PlantWeakData(WeakData):
    """:class:`WeakData` of a one-coordinate rig, with the known forces.

    Attributes
    ----------
    known : ndarray, shape (n,), optional
        Known force at each sample [N or N m] (:func:`known_force` of the smoothed
        motion), added to the cart target and to the multiple-shooting push.
    """

    known: FloatArray | None = None
    #: The back-EMF part of ``known`` [N m] (:func:`back_emf`): with the drive command the
    #: torque the motor transmits (``load_dependent_friction``)
    emf: FloatArray | None = None

    def cart_target(self, mech: Mechanics, i: FloatArray | None = None) -> FloatArray:
        """``y_k = int phi (D + K) - int phi'' inertia x`` [N s or N m s]."""
        y = WeakData.cart_target(self, mech, i)
        return y + self.project(self.known) if self.known is not None else y


def applied_command(rec: Recording, rig: Rig) -> Recording:
    """`rec` with its command as applied: ``u(t - d)`` for the rig's ``[sensors]
    command_delay`` ``d`` [s] (linear between samples, the first and last value held
    beyond the log); `rec` itself for ``d = 0``."""
    d = rig.sensors.command_delay
    if d == 0.0:
        return rec
    t = np.asarray(rec.t, dtype=float)
    return replace(rec, i=np.interp(t - d, t, np.asarray(rec.i, dtype=float)))


def plant_recording(rec: Recording, rig: Rig) -> Recording:
    """`rec` with the drive command [N or N m] as its current (as applied:
    :func:`applied_command`) and a zero rod angle."""
    zero = np.zeros_like(np.asarray(rec.x, dtype=float))
    u = np.asarray(applied_command(rec, rig).i)
    return replace(rec, i=np.ascontiguousarray(drive_command(rig, u), dtype=np.float64),
                   theta=zero, thetadot=zero)


def plant_weak_data(rec: Recording, rig: Rig, *, hold: float, dt: float | None = None
                    ) -> PlantWeakData:
    """Weak-form windows of a one-coordinate rig's log (see the module docstring); `dt`
    as for :func:`fricq.diagnose.residuals.weak_data`.

    Raises
    ------
    InputError
        As :func:`fricq.diagnose.residuals.weak_data` (too short, hardly moving).
    """
    wd = weak_data(plant_recording(rec, rig), hold=hold, dt=dt)
    return PlantWeakData(**{f.name: getattr(wd, f.name) for f in fields(WeakData)},
                         known=np.asarray(known_force(rig, wd.x, wd.v), dtype=np.float64),
                         emf=np.asarray(back_emf(rig, wd.v), dtype=np.float64))


def with_known_forces(wd: WeakData, rig: Rig) -> WeakData:
    """`wd` (windows of a log whose current is already the drive command [N or N m]) with
    `rig`'s known forces of its own smoothed motion; `wd` itself for a cart.

    For a weak form built again from a log already in the plant's form (the half-rate
    versions of :func:`fricq.diagnose.pipeline.current_sampling`): without the back-EMF
    and the gravity load the drive command alone would have to explain the motion.
    """
    if not is_plant(rig):
        return wd
    return PlantWeakData(**{f.name: getattr(wd, f.name) for f in fields(WeakData)},
                         known=np.asarray(known_force(rig, wd.x, wd.v), dtype=np.float64),
                         emf=np.asarray(back_emf(rig, wd.v), dtype=np.float64))


# --- closed-loop re-simulation with the accepted effects --------------------------------

def _effect_forces(effects: list[tuple[str, dict[str, float]]], Fc: float
                   ) -> tuple[list[Any], dict[str, float], list[str]]:
    """Resisting-force terms ``f(x, v)`` and actuator/inertia changes of `effects`."""
    terms: list[Any] = []
    act: dict[str, float] = {}
    skipped: list[str] = []
    for name, p in effects:
        if name == "stribeck":
            terms.append(lambda x, v, p=p: p["delta_F"] * math.exp(-(v / p["vs"]) ** 2)
                         * np.sign(v))
        elif name == "position_dependent_friction":
            terms.append(lambda x, v, p=p: p["gain"] * Fc * float(p["x_lo"] <= x <= p["x_hi"])
                         * np.sign(v))
        elif name == "cable_spring":
            terms.append(lambda x, v, p=p: p["k"] * (x - p["x0"]))
        elif name in ("actuator_delay", "actuator_lag", "current_saturation",
                      "payload_mass", "force_constant_error", "load_dependent_friction"):
            act[name] = float(next(iter(p.values())))
        else:
            skipped.append(name)
    return terms, act, skipped


def simulate_plant_effects(rig: Rig, rec: Recording, friction: FrictionParams,
                           effects: list[tuple[str, dict[str, float]]], *, Fc: float,
                           n_sub: int = N_SUB) -> tuple[FloatArray, FloatArray, list[str]]:
    """Re-create `rec` on a one-coordinate rig with a Karnopp friction and catalogue effects.

    The rig's controller runs as :func:`fricq.physics.plant.simulate_plant` runs it (``pid``
    on the logged ``x_ref`` with its limit, or the logged command replayed for ``none``,
    held for one controller period); the effects enter where the catalogue puts them
    (forces along the axis, a changed inertia, the drive command delayed, lagged, clipped
    or scaled, Coulomb levels raised by the transmitted torque). Python loop: about a
    second for 25 000 ticks.

    Parameters
    ----------
    rig : Rig
        The rig as loaded (its own kinds and units).
    rec : Recording
        The log: initial state, ``x_ref`` or the command to replay, time span.
    friction : FrictionParams
        Karnopp friction [N or N m].
    effects : list of (name, parameters)
        Accepted catalogue effects in the diagnosis' units (forces on the drive command).
    Fc : float
        Mean Coulomb level the friction patch scales [N or N m].

    Returns
    -------
    t, x : ndarray
        Tick times [s] and simulated position [m or rad] (quantised like the rig's encoder).
    skipped : list of str
        Effects this simulation cannot hold (left out).
    """
    ctrl, mech = rig.controller, rig.mechanics
    T = ctrl.sample_time
    n = int(math.floor((rec.t[-1] - rec.t[0]) / T + 1e-9)) + 1
    ticks = rec.t[0] + np.arange(n) * T
    pid = ctrl.kind == "pid"
    ref = np.interp(ticks, rec.t, rec.x_ref) if pid and rec.x_ref is not None else None
    u_log = np.interp(ticks, rec.t, rec.i)
    terms, act, skipped = _effect_forces(effects, Fc)
    inertia = mech.inertia + act.get("payload_mass", 0.0)
    scale = act.get("force_constant_error", 1.0)
    delay = int(round(act.get("actuator_delay", 0.0) / T))
    tau = act.get("actuator_lag", 0.0)
    a_lag = math.exp(-T / tau) if tau > 0 else 0.0
    d_max = act.get("current_saturation", math.inf)
    mu_load = act.get("load_dependent_friction", 0.0)
    gain, vt = drive_gain(rig), rig.actuator
    bemf = vt.kt * vt.kt / vt.R if vt.kind == "voltage" else 0.0
    mgl = mech.mgl if mech.kind == "rotary" else 0.0
    fc = (friction.Fc_pos, friction.Fc_neg)
    fs = (max(friction.Fs_pos, fc[0]), max(friction.Fs_neg, fc[1]))
    fv = (friction.Fv_pos, friction.Fv_neg)
    band = friction.DV if friction.model == "karnopp" else 0.0
    xres, lim = rig.sensors.x_resolution, ctrl.current_limit
    hz = rig.sensors.velocity_filter_hz
    alpha = math.exp(-2.0 * math.pi * hz * T) if hz > 0 else -1.0
    x, v = float(rec.x[0]), float(measured_velocity(rec)[0])
    vhat, x_prev, integ, d_lag = v, x, 0.0, None
    h = T / n_sub
    hist = np.zeros(n)
    out = np.empty(n)
    for k in range(n):
        xm = xres * math.floor(x / xres + 0.5) if xres > 0 else x
        if alpha < 0:
            vhat = v
        elif k > 0:
            vhat = alpha * vhat + (1.0 - alpha) * (xm - x_prev) / T
        x_prev = xm
        out[k] = xm
        if ref is not None:
            e = ref[k] - xm
            integ += e * T
            u = ctrl.kp * e + ctrl.ki * integ - ctrl.kd * vhat
        else:
            u = u_log[k]
        if lim > 0:
            u = min(max(u, -lim), lim)
        hist[k] = gain * u
        d = hist[k - delay] if k >= delay else hist[0]
        d_lag = d if d_lag is None else a_lag * d_lag + (1.0 - a_lag) * d
        drive = scale * min(max(d_lag, -d_max), d_max)
        for _ in range(n_sub):
            extra = sum(f(x, v) for f in terms) if terms else 0.0
            f_req = drive - bemf * v - mgl * math.sin(x) - extra
            # a load-dependent friction raises the Coulomb and break-away levels by mu
            # times the gear load |F_ext - F_drive| (catalogue.gear_load): the motor's
            # torque (drive command and back-EMF) against a joint's gravity load
            c_load = mu_load * abs(-mgl * math.sin(x) - drive + bemf * v)
            if v == 0.0 or abs(v) < band:
                # stick: the contact holds up to the break-away force of that direction
                hold = f_req + inertia * v / h
                lim_s = (fs[0] if hold > 0 else fs[1]) + c_load
                F = hold if abs(hold) <= lim_s else math.copysign(lim_s, hold)
            else:
                j = 0 if v > 0 else 1
                F = math.copysign(fc[j] + c_load, v) + fv[j] * v
            v_new = v + h * (f_req - F) / inertia
            if v * v_new < 0.0:
                v_new = 0.0
            v = v_new
            x += h * v
    return ticks, out, skipped


def plant_closed_loop(rec: Recording, rig: Rig, friction: FrictionParams,
                      effects: list[tuple[str, dict[str, float]]], *, Fc: float,
                      x_step: float) -> dict[str, Any]:
    """The closed-loop check of a one-coordinate rig: the run re-created under the rig's
    controller (:func:`simulate_plant_effects`), position RMSE and fit % against the log.

    ``fit_pct`` is ``100 (1 - ||x - x_sim|| / ||x - mean(x)||)``; the recording's own
    entries are its encoder step (the floor of the RMSE) and 100 %.
    """
    if rig.controller.kind == "pid" and rec.x_ref is None:
        return {"not_run": "the log of a pid rig has no x_ref: the loop cannot be re-created"}
    sens = replace(rig.sensors, x_resolution=x_step)
    t, x_sim, skipped = simulate_plant_effects(replace(rig, sensors=sens), rec, friction,
                                               effects, Fc=Fc)
    x_real = np.interp(t, rec.t, rec.x)
    if not np.all(np.isfinite(x_sim)):
        return {"diverged": True, "not_simulated": skipped}
    err = x_real - x_sim
    spread = float(np.linalg.norm(x_real - x_real.mean()))
    rmse = float(np.sqrt(np.mean(err**2)))
    fit = 100.0 * (1.0 - float(np.linalg.norm(err)) / max(spread, 1e-300))
    out: dict[str, Any] = {
        "position_rmse": {"real": round(float(x_step), 9), "sim": round(rmse, 9)},
        "fit_pct": {"real": 100.0, "sim": round(fit, 4)},
        "controller": rig.controller.kind,
    }
    if skipped:
        out["not_simulated"] = skipped
    return out


def without_rod(candidates: dict[str, dict[str, Any]], minimum: dict[str, dict[str, Any]],
                evidence: dict[str, Any], fits: dict[str, Any]
                ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]],
                           dict[str, Any]]:
    """The report of a one-coordinate rig without the rod equation's effects.

    Its rod equation is empty (zero angle), so a rod effect's fit is 0 = 0: a "gain" of 1
    that never passes the effect-size gate, and no minimum detectable value. They are
    dropped from the candidates, marked not applicable, and the strongest rejected
    candidate is taken among the others (`fits`: the last step's
    :class:`~fricq.diagnose.select.CandidateFit` by name).
    """
    from fricq.diagnose.catalogue import EFFECTS

    rod = {n for n, e in EFFECTS.items() if e.equation == "rod"}
    cands = {n: c for n, c in candidates.items() if n not in rod}
    mins = {n: ({"detectable": False, "note": "no rod on this rig"} if n in rod else v)
            for n, v in minimum.items()}
    rejected = [f for n, f in fits.items() if n not in rod and f.physical]
    ev = dict(evidence)
    if evidence.get("strongest_rejected") and evidence["strongest_rejected"]["effect"] in rod:
        top = max(rejected, key=lambda f: f.gain) if rejected else None
        ev["strongest_rejected"] = None if top is None else {
            "effect": top.effect, "cv_gain": round(top.gain, 4), "gates": top.gates()}
    return cands, mins, ev
