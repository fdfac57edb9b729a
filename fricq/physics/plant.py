"""One-coordinate plants: a plain axis or a rotary joint, any actuator, PID or open loop.

The seed's cart kernel (:mod:`fricq.physics._kernels`) simulates a cart with a rod under
state feedback. Real rigs are often simpler plants with another drive and controller
(``docs/models.md``)::

    inertia xdd = F_drive(u, v) - mgl sin(x) - F(v)

with the drive ``beta u`` (current) or ``kt (V - kt v) / R`` (voltage or PWM duty, with
back-EMF), the gravity load of a rotary joint (``x = 0`` hanging down), and one of the
friction models of :mod:`fricq.physics.friction`. The command ``u`` is the rig's controller
(``pid`` on a logged reference, ``u = kp e + ki int(e) - kd xdot``) or the logged command
replayed (``none``), held for one controller period; the plant is integrated by
semi-implicit Euler with ``n_sub`` sub-steps per period and the same stick test and
zero-crossing stop as the cart kernel.

:func:`force_view` turns a log of such a rig into the current-driven axis the
identification methods know (the applied force as ``i``, ``beta = 1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from fricq._typing import BoolArray, FloatArray
from fricq.errors import InputError, MethodError, RigError
from fricq.io.recording import Recording
from fricq.physics import _kernels as _k
from fricq.physics.friction import friction_model
from fricq.rig import MAX_TICKS, FrictionParams, Rig

if TYPE_CHECKING:
    from fricq.compensate.base import Compensator

__all__ = [
    "PlantSimulation",
    "force_view",
    "k_step_prediction",
    "measured_velocity",
    "simulate_plant",
    "simulate_recording",
]

# the kernel and its layouts live in fricq.physics._kernels (numba's cache, see there)
_NO_COMPENSATOR = (0, np.zeros(1), np.zeros(1))


def _plant_vector(rig: Rig) -> FloatArray:
    mech, act, ctrl = rig.mechanics, rig.actuator, rig.controller
    if mech.kind == "cart":
        msg = "a cart with a rod is simulated by fricq.physics.simulate, not as a plant"
        raise RigError(msg, key="rig.kind", source=rig.source)
    if not mech.inertia > 0:
        key = "rig.J" if mech.kind == "rotary" else "rig.M"
        msg = f"the plant needs a positive inertia, got {mech.inertia!r}"
        raise RigError(msg, key=key, source=rig.source)
    hz = rig.sensors.velocity_filter_hz
    alpha = math.exp(-2.0 * math.pi * hz * ctrl.sample_time) if hz > 0 else -1.0
    pl = np.zeros(_k.N_PLANT)
    pl[_k.PL_INERTIA] = mech.inertia
    pl[_k.PL_MGL] = mech.mgl if mech.kind == "rotary" else 0.0
    pl[_k.PL_VOLT] = 1.0 if act.kind == "voltage" else 0.0
    pl[_k.PL_BETA] = mech.beta
    pl[_k.PL_KT], pl[_k.PL_R] = act.kt, act.R
    pl[_k.PL_VGAIN] = act.supply if act.input == "duty" else 1.0
    pl[_k.PL_PID] = 1.0 if ctrl.kind == "pid" else 0.0
    pl[_k.PL_KP], pl[_k.PL_KI], pl[_k.PL_KD] = ctrl.kp, ctrl.ki, ctrl.kd
    pl[_k.PL_ULIM] = ctrl.current_limit
    pl[_k.PL_XRES] = rig.sensors.x_resolution
    pl[_k.PL_ALPHA] = alpha
    return pl


@dataclass(frozen=True, slots=True, eq=False)
class PlantSimulation:
    """A simulated run of a one-coordinate plant, at the controller ticks.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Tick times [s].
    u : ndarray, shape (n,)
        Command [A, V or duty] (the controller's, or the replayed log).
    x, xdot : ndarray, shape (n,)
        Measured (quantised) position [m or rad] and its velocity estimate [m/s, rad/s].
    x_true, v_true : ndarray, shape (n,)
        True position and velocity at the ticks.
    friction, drive : ndarray, shape (n,)
        Mean friction and drive force over each tick [N or N m].
    x_ref : ndarray, shape (n,), optional
        The reference on the ticks [m or rad] (a ``pid`` run).
    u_f : ndarray, shape (n,), optional
        The compensator's share of `u` before the clip [A, V or duty] (0 without one).
    enable : ndarray of bool, shape (n,), optional
        Where the drive was on in each tick (given an ``enable``; None: always on).
    """

    t: FloatArray
    u: FloatArray
    x: FloatArray
    xdot: FloatArray
    x_true: FloatArray
    v_true: FloatArray
    friction: FloatArray
    drive: FloatArray
    x_ref: FloatArray | None = None
    u_f: FloatArray | None = None
    enable: BoolArray | None = None

    def to_recording(self, *, source: str = "<simulation>") -> Recording:
        """The logged signals (``t, i = u, x, xdot[, x_ref, enable]``) as a
        :class:`Recording`."""
        return Recording(t=self.t, i=self.u, x=self.x, xdot=self.xdot, x_ref=self.x_ref,
                         enable=self.enable, source=source, meta={"format": "simulation"})


def _ticks(t0: float, t1: float, T: float) -> int:
    n = int(math.floor((t1 - t0) / T + 1e-9)) + 1
    if n > MAX_TICKS:
        msg = (f"{t1 - t0:.6g} s at a sample time of {T:g} s is {n} ticks, more than "
               f"{MAX_TICKS}; raise controller.sample_time or shorten the run (a log's"
               " time in ms? map units.t)")
        raise RigError(msg, key="controller.sample_time")
    return n


def _on_ticks(t: FloatArray, y: FloatArray | None, ticks: FloatArray) -> FloatArray:
    if y is None:
        return np.zeros(ticks.size)
    return np.ascontiguousarray(np.interp(ticks, t, y), dtype=np.float64)


def _enable_on_ticks(t: FloatArray, enable: BoolArray | None, ticks: FloatArray) -> FloatArray:
    """The drive switch at each tick as 1.0 / 0.0: held from the last sample at or before
    the tick (a switch is not interpolated); all 1.0 without one."""
    if enable is None:
        return np.ones(ticks.size)
    k = np.clip(np.searchsorted(t, ticks, side="right") - 1, 0, t.size - 1)
    return np.ascontiguousarray(np.asarray(enable, dtype=bool)[k], dtype=np.float64)


def simulate_plant(
    rig: Rig,
    t: FloatArray,
    *,
    u: FloatArray | None = None,
    x_ref: FloatArray | None = None,
    x0: float = 0.0,
    v0: float = 0.0,
    friction: FrictionParams | None = None,
    n_sub: int = 8,
    compensator: Compensator | None = None,
    enable: BoolArray | None = None,
) -> PlantSimulation:
    """Simulate a plain-axis or rotary rig over the time span of `t`.

    Parameters
    ----------
    rig : Rig
        An ``axis`` or ``rotary`` rig, any actuator, a ``pid`` or ``none`` controller.
    t : ndarray, shape (n,)
        Time stamps [s] of the logged signals (increasing); the run covers ``t[0]..t[-1]``
        on ticks of ``rig.controller.sample_time``.
    u : ndarray, shape (n,), optional
        Logged command [A, V or duty], read linearly onto the ticks; needed by ``none``.
    x_ref : ndarray, shape (n,), optional
        Logged position reference [m or rad]; needed by ``pid``.
    x0, v0 : float
        Initial position [m or rad] and velocity [m/s or rad/s].
    friction : FrictionParams, optional
        Plant friction (default ``rig.friction``).
    n_sub : int
        Integration sub-steps per controller period.
    compensator : Compensator, optional
        A friction compensator inside the ``pid`` loop (:mod:`fricq.compensate`), started
        from rest. Each tick it gets the measured position and velocity estimate (angle
        and rate 0) and the controller's force ``u_c`` (the pid command times the drive's
        force per unit of command: ``beta``, or ``kt vgain / R`` for a voltage drive,
        without the back-EMF); its force ``u_f`` returns as command (``u_f`` over the same
        factor) and is added before the rig's clip ``controller.current_limit``. None: no
        compensation (the pid command as is).
    enable : ndarray of bool, shape (n,), optional
        Where the drive is on, at the time stamps `t` (a recording's ``enable``), held
        onto the ticks. In a tick where it is off the actuator applies no force (no
        back-EMF either), the command is 0, a pid's integrator holds and the compensator
        is not stepped. None: always on.

    Returns
    -------
    PlantSimulation

    Raises
    ------
    RigError
        For a cart rig, a missing command or reference, a bad `n_sub`, too many ticks, a
        compensator on a rig without a ``pid`` controller.
    MethodError
        If the simulation diverges.
    """
    t = np.asarray(t, dtype=np.float64)
    if t.size < 2 or not np.all(np.diff(t) > 0):
        msg = "needs at least 2 increasing time stamps"
        raise InputError(msg)
    if n_sub < 1:
        msg = "must be >= 1"
        raise RigError(msg, key="n_sub")
    pl = _plant_vector(rig)
    kind = rig.controller.kind
    if kind == "pid" and x_ref is None:
        msg = "a pid controller needs the logged reference x_ref (map it in the mapping file)"
        raise RigError(msg, key="controller.kind", source=rig.source)
    if kind != "pid" and u is None:
        msg = f"controller kind {kind!r} replays the logged command: give u"
        raise RigError(msg, key="controller.kind", source=rig.source)
    if compensator is not None and kind != "pid":
        msg = (f"a compensator acts inside a feedback loop; a {kind!r} controller has none "
               f"(rig kind {rig.kind})")
        raise RigError(msg, key="controller.kind", source=rig.source)
    T = rig.controller.sample_time
    n = _ticks(float(t[0]), float(t[-1]), T)
    ticks = t[0] + np.arange(n) * T
    model = friction_model(friction or rig.friction)
    state = np.array([x0, v0, 0.0, v0, x0, 0.0, 0.0])
    out = np.empty((_k.N_PLANT_OUT, n))
    comp = _NO_COMPENSATOR if compensator is None else compensator.kernel_args()
    en = _enable_on_ticks(t, enable, ticks)
    _k.plant_kernel(pl, model.code, model.vector(), T, int(n_sub), n, state,
                    _on_ticks(t, u, ticks), _on_ticks(t, x_ref, ticks), en, *comp, out)
    if not np.isfinite(out).all():
        msg = (f"the simulation of the {rig.kind} rig diverged (a stiff drive or friction "
               f"for sample_time {T:g} s and {n_sub} sub-steps: raise n_sub)")
        raise MethodError(msg, source=rig.source)
    return PlantSimulation(t=ticks, u=out[_k.PO_U], x=out[_k.PO_X], xdot=out[_k.PO_XD],
                           x_true=out[_k.PO_XT], v_true=out[_k.PO_VT], friction=out[_k.PO_F],
                           drive=out[_k.PO_DRIVE],
                           x_ref=None if x_ref is None else _on_ticks(t, x_ref, ticks),
                           u_f=out[_k.PO_UF], enable=None if enable is None else en > 0.0)


def simulate_recording(rig: Rig, rec: Recording, *, friction: FrictionParams | None = None,
                       n_sub: int = 8, compensator: Compensator | None = None,
                       ) -> PlantSimulation:
    """Re-create `rec` on a plain-axis or rotary rig: from its measured initial state, the
    rig's ``pid`` on the logged ``x_ref`` (with `compensator` in the loop, see
    :func:`simulate_plant`), or its logged command replayed (``none``); the drive is off
    where the recording's ``enable`` is False.

    Raises
    ------
    InputError
        If a ``pid`` rig meets a recording without ``x_ref``.
    RigError
        As :func:`simulate_plant`.
    """
    _check_command_unit(rec, rig)
    if rig.controller.kind == "pid" and rec.x_ref is None:
        msg = ("the rig's pid controller needs the logged reference: map x_ref in the "
               "mapping file")
        raise InputError(msg, source=rec.source)
    v = measured_velocity(rec)
    return simulate_plant(rig, rec.t, u=rec.i, x_ref=rec.x_ref, x0=float(rec.x[0]),
                          v0=float(v[0]), friction=friction, n_sub=n_sub,
                          compensator=compensator, enable=rec.enable)


def _check_command_unit(rec: Recording, rig: Rig) -> None:
    """Refuse a log whose mapping states the command's unit (``units.i``) against a
    voltage-driven rig's input: a PWM duty read as volts (or volts as a duty) is off by the
    supply voltage, silently (BAM's rig without ``input = "duty"``: 7.4x)."""
    unit = (rec.meta.get("mapping") or {}).get("units", {}).get("i")
    act = rig.actuator
    if unit is None or act.kind != "voltage":
        return
    want = "duty" if act.input == "duty" else "V"
    if unit != want:
        fix = {"duty": 'set [actuator] input = "duty"', "V": 'set [actuator] input = "voltage"'
               }.get(unit, 'a current or torque log needs [actuator] kind = "current"')
        msg = (f"the log's command is in {unit!r} (mapping units.i) but the rig's voltage "
               f"actuator takes {'a PWM duty' if want == 'duty' else 'volts'} (input = "
               f"\"{act.input}\"); {fix} or fix the mapping")
        raise RigError(msg, key="actuator.input", source=rig.source)


def measured_velocity(rec: Recording) -> FloatArray:
    """The recording's velocity [m/s or rad/s]: its ``xdot``, else central differences of
    ``x`` on its own time stamps."""
    if rec.xdot is not None:
        return np.asarray(rec.xdot, dtype=np.float64)
    return np.asarray(np.gradient(rec.x, rec.t), dtype=np.float64)


def k_step_prediction(
    rig: Rig, rec: Recording, k: int, *, friction: FrictionParams | None = None,
    n_sub: int = 8, stride: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """`k`-sample-ahead predictions of the position from measured states.

    From every `stride`-th sample ``j`` (default: every `k`-th, windows that do not
    overlap) the plant starts at the measured position and velocity
    (:func:`measured_velocity`) and is driven by the logged command (open loop, whatever
    the rig's controller: this measures the plant model, not the loop) until the time of
    sample ``j + k``; where the recording's ``enable`` is False the drive is off.

    Returns
    -------
    measured, predicted : ndarray, shape (m,)
        ``x[j + k]`` and its prediction [m or rad], one per start.
    """
    if k < 1 or rec.t.size <= k:
        msg = f"k-step prediction needs 1 <= k < {rec.t.size} samples, got {k}"
        raise InputError(msg, source=rec.source)
    open_rig = replace(rig, controller=replace(rig.controller, kind="none"))
    pl = _plant_vector(open_rig)
    model = friction_model(friction or rig.friction)
    code, fp = model.code, model.vector()
    T = rig.controller.sample_time
    v = measured_velocity(rec)
    starts = np.arange(0, rec.t.size - k, max(1, int(stride or k)))
    meas, pred = np.empty(starts.size), np.empty(starts.size)
    for m, j in enumerate(starts):
        t0, t1 = float(rec.t[j]), float(rec.t[j + k])
        n = max(1, int(round((t1 - t0) / T)))
        h = (t1 - t0) / n  # the ticks end exactly at sample j + k
        pl_seg = pl.copy()
        pl_seg[_k.PL_ALPHA] = -1.0
        ticks = t0 + np.arange(n) * h
        u = np.ascontiguousarray(np.interp(ticks, rec.t, rec.i))
        state = np.array([rec.x[j], v[j], 0.0, v[j], rec.x[j], 0.0, 0.0])
        out = np.empty((_k.N_PLANT_OUT, n))
        _k.plant_kernel(pl_seg, code, fp, h, int(n_sub), n, state, u, u,
                        _enable_on_ticks(rec.t, rec.enable, ticks), *_NO_COMPENSATOR, out)
        meas[m], pred[m] = rec.x[j + k], state[0]
    return meas, pred


def force_view(rec: Recording, rig: Rig) -> tuple[Recording, Rig]:
    """`rec` and `rig` as the current-driven axis every identification method knows.

    The command column becomes the applied force [N or N m] of
    :meth:`fricq.rig.Rig.applied_force` (drive with back-EMF, minus a rotary joint's known
    gravity load), and the rig becomes :meth:`fricq.rig.Rig.force_rig` (``beta = 1``, a
    rotary joint's inertia as the axis mass). Where the recording's ``enable`` is False the
    drive applies nothing (no back-EMF either), so the motion there is gravity and
    friction alone; a current-driven rig that needs no conversion gets ``i = 0`` there. A
    rig that needs no conversion is returned with `rec` unchanged when its drive is never
    off.
    """
    _check_command_unit(rec, rig)
    if not rig.needs_force_view():
        if rec.disabled_fraction == 0.0:
            return rec, rig
        return replace(rec, i=np.where(rec.enable, rec.i, 0.0)), rig
    f = rig.applied_force(rec.i, rec.x, measured_velocity(rec), rec.enable)
    # rig_kind: the units of what the methods report (an angle's "force" is a torque)
    meta = {**rec.meta, "force_view": f"i = applied force of a {rig.kind} rig",
            "rig_kind": rig.mechanics.kind}
    out = Recording(t=rec.t, i=np.ascontiguousarray(f, dtype=np.float64), x=rec.x,
                    theta=None, xdot=rec.xdot, thetadot=None, enable=rec.enable,
                    source=rec.source, meta=meta)
    return out, rig.force_rig()
