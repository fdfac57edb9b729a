"""The rig description: mechanics, sensors, controller and friction, loaded from TOML.

The TOML layout is a public contract (SI units, every key optional, defaults are the seed's
rig, METHODS.md section 1; a rig stating ``kind = "axis"`` or ``"rotary"``, or ``m = 0``,
must state the values whose defaults are the seed cart's: ``M`` or ``J``, and ``beta`` on
a current drive)::

    [rig]         kind, M, m, L, J, g, beta, pivot_viscous, pivot_coulomb, mgl
    [actuator]    kind, input, kt, R, supply
    [sensors]     x_resolution, theta_resolution, velocity_filter_hz, current_noise,
                  command_delay
    [controller]  kind, K = [kx, ktheta, kxdot, kthetadot], kp, ki, kd, sample_time,
                  current_limit
    [friction]    model, Fs_pos, Fs_neg, Fc_pos, Fc_neg, Fv_pos, Fv_neg, DV, vs,
                  sigma0, sigma1

Rig kinds (``docs/models.md``): ``[rig] kind`` is ``cart`` (a cart with a pendulum rod,
the seed), ``axis`` (a plain linear axis, ``m = 0``) or ``rotary`` (a joint of inertia
``J`` with a gravity load ``mgl sin x``, ``x`` in rad from hanging down); without it a rig
with ``m > 0`` is a cart and one with ``m = 0`` an axis, so older files keep their meaning.
``[actuator] kind`` is ``current`` (force ``beta u``, today) or ``voltage`` (a DC motor
fed a voltage or a PWM duty of ``supply``, force ``kt (V - kt v) / R`` with its back-EMF).
``[controller] kind`` is ``state_feedback`` (``u = -K X``, today), ``pid`` (a position loop
``u = kp e + ki int(e) - kd v`` on a logged reference ``x_ref``, ``e = x_ref - x``) or
``none`` (open loop: the logged command is replayed). On a linear axis, forces are in N and
positions in m; on a rotary joint they are torques in N m and angles in rad.

Unknown keys, unknown combinations and impossible values are rejected with a
:class:`~fricq.errors.RigError` naming the key.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from fricq._files import read_toml_file
from fricq.errors import RigError

__all__ = [
    "ACTUATOR_INPUTS",
    "ACTUATOR_KINDS",
    "COMMAND_DELAY_MAX",
    "CONTROLLER_KINDS",
    "FRICTION_MODELS",
    "MAX_TICKS",
    "RIG_KINDS",
    "Actuator",
    "Controller",
    "FrictionParams",
    "Mechanics",
    "Rig",
    "Sensors",
    "dump_rig",
    "load_rig",
    "stated_keys",
    "rig_from_dict",
]

#: Friction model names accepted in ``[friction] model``.
FRICTION_MODELS = ("coulomb", "coulomb_static", "stribeck", "karnopp", "lugre")

#: Mechanics kinds accepted in ``[rig] kind``.
RIG_KINDS = ("cart", "axis", "rotary")
#: Actuator kinds accepted in ``[actuator] kind``.
ACTUATOR_KINDS = ("current", "voltage")
#: What the logged command of a voltage-driven actuator is (``[actuator] input``).
ACTUATOR_INPUTS = ("voltage", "duty")
#: Controller kinds accepted in ``[controller] kind``.
CONTROLLER_KINDS = ("state_feedback", "pid", "none")
#: Shortest and longest controller period [s] (1 MHz; one tick per minute): a sample
#: time outside asks a simulation for absurd numbers of ticks.
SAMPLE_TIME_RANGE = (1e-6, 60.0)
#: Largest ``[sensors] command_delay`` either way [s]: a stated timing offset of a second
#: would be a misread unit (ms for s), not a logging latency.
COMMAND_DELAY_MAX = 1.0
#: Most controller ticks one simulation may hold (12 float64 channels: about 2 GB).
MAX_TICKS = 20_000_000

#: The seed's state-feedback gains (METHODS.md section 1), u = -K X in newtons.
SEED_K = (-220.23, 514.11, -169.67, 106.34)


@dataclass(frozen=True, slots=True)
class Mechanics:
    """Cart and rod mechanics (seed Table 2.1), or a plain axis or a rotary joint.

    Attributes
    ----------
    kind : str
        One of :data:`RIG_KINDS`. Anything but ``rotary`` becomes ``cart`` when ``m > 0``
        and ``axis`` when ``m = 0`` (a rig file's explicit kind must agree).
    M : float
        Cart (axis) mass [kg]; unused on a rotary joint.
    m : float
        Rod mass [kg]; 0 means a plain axis without pendulum.
    L : float
        Pivot to rod centre of gravity [m].
    J : float
        Rod inertia about its centre of gravity [kg m^2]; on a rotary joint the inertia of
        everything that turns, about the joint axis [kg m^2].
    g : float
        Gravity [m/s^2].
    beta : float
        Command-to-force constant [N/A] (or [N/V] for a voltage-driven axis).
    pivot_viscous : float
        Rod pivot viscous friction [N m s/rad]; default 0.
    pivot_coulomb : float
        Rod pivot Coulomb friction [N m]; default 0.
    mgl : float
        Gravity load of a rotary joint, torque ``-mgl sin(x)`` [N m] (``x = 0`` hanging
        down); 0 elsewhere.
    """

    kind: str = ""
    M: float = 3.22
    m: float = 0.23
    L: float = 0.3302
    J: float = 0.0079
    g: float = 9.81
    beta: float = 32.396
    pivot_viscous: float = 0.0
    pivot_coulomb: float = 0.0
    mgl: float = 0.0

    def __post_init__(self) -> None:
        if self.kind != "rotary":
            # cart or axis follows the rod, so replace(mech, m=0) stays consistent (frozen
            # dataclass: set here once); a file's explicit kind is checked in rig_from_dict
            object.__setattr__(self, "kind", "cart" if self.m > 0.0 else "axis")

    @property
    def has_rod(self) -> bool:
        """True when the axis carries a pendulum."""
        return self.m > 0.0

    @property
    def inertia(self) -> float:
        """Mass [kg] (cart, axis) or inertia [kg m^2] (rotary) of the driven coordinate x,
        without the rod."""
        return self.J if self.kind == "rotary" else self.M


@dataclass(frozen=True, slots=True)
class Actuator:
    """How the logged command becomes a force (or torque on a rotary joint).

    Attributes
    ----------
    kind : str
        ``current``: force ``beta u`` (``[rig] beta``; a current-controlled drive, or any
        drive with a static gain such as EMPS's voltage command to a current amplifier).
        ``voltage``: a DC motor fed the voltage ``V`` (``u`` itself, or ``u supply`` for a
        PWM duty), force ``kt (V - kt v) / R`` with the back-EMF ``kt v``.
    input : str
        For ``voltage``: ``voltage`` (u in V) or ``duty`` (u a PWM duty in [-1, 1]).
    kt : float
        Torque (force) constant [N m/A or N/A], equal to the back-EMF constant in SI
        [V s/rad or V s/m].
    R : float
        Winding resistance [ohm].
    supply : float
        Supply voltage behind a PWM duty [V].
    """

    kind: str = "current"
    input: str = "voltage"
    kt: float = 0.0
    R: float = 0.0
    supply: float = 0.0


@dataclass(frozen=True, slots=True)
class Sensors:
    """Sensor chain of the rig.

    Attributes
    ----------
    x_resolution : float
        Cart encoder resolution [m/count]; 0 = ideal. Default: a Quanser IP02 cart encoder.
    theta_resolution : float
        Rod encoder resolution [rad/count]; 0 = ideal. Default: 4096 counts/rev.
    velocity_filter_hz : float
        Bandwidth of the filtered-derivative velocity observer [Hz]; 0 = true velocities.
    current_noise : float
        Standard deviation of white noise on the logged current [A]; 0 = none.
    command_delay : float
        The logged command's timing against the logged position [s]: the command acts
        this long after its time stamp (negative: before it, e.g. a position read late).
        ``fricq diagnose`` reads the command shifted by it before anything is fitted, so
        an ``actuator_delay`` is what lies beyond it. At most :data:`COMMAND_DELAY_MAX`
        either way; 0 = on time (default).
    """

    x_resolution: float = 2.275e-5
    theta_resolution: float = 2.0 * math.pi / 4096.0
    velocity_filter_hz: float = 50.0
    current_noise: float = 0.0
    command_delay: float = 0.0


@dataclass(frozen=True, slots=True)
class Controller:
    """The rig's controller, sampled with a zero-order hold.

    Attributes
    ----------
    kind : str
        ``state_feedback`` (``u = -K X``), ``pid`` (``u = kp e + ki int(e) - kd xdot`` with
        ``e = x_ref - x`` on the logged reference, the derivative on the measurement) or
        ``none`` (open loop: the logged command is replayed).
    K : tuple of 4 float
        Gains on ``[x, theta, xdot, thetadot]`` [N/m, N/rad, N s/m, N s/rad].
    kp, ki, kd : float
        PID gains [u/m, u/(m s), u s/m] (u the command's unit; rad for m on a joint).
        EMPS's ``vir = kv (kp (qg - qm) - dq)`` is ``kp = kp kv``, ``kd = kv``.
    sample_time : float
        Controller period [s].
    current_limit : float
        Symmetric command limit in the command's unit (A, V, duty); 0 = none.
    """

    kind: str = "state_feedback"
    K: tuple[float, float, float, float] = SEED_K
    kp: float = 0.0
    ki: float = 0.0
    kd: float = 0.0
    sample_time: float = 0.5e-3
    current_limit: float = 0.0


@dataclass(frozen=True, slots=True)
class FrictionParams:
    """Asymmetric friction parameters, positive magnitudes per direction.

    Attributes
    ----------
    model : str
        One of :data:`FRICTION_MODELS`.
    Fs_pos, Fs_neg : float
        Static (break-away) friction for motion in +x / -x [N].
    Fc_pos, Fc_neg : float
        Coulomb friction [N].
    Fv_pos, Fv_neg : float
        Viscous coefficient [N s/m].
    DV : float
        Karnopp zero-velocity band half-width [m/s].
    vs : float
        Stribeck velocity [m/s] (stribeck, lugre).
    sigma0 : float
        LuGre bristle stiffness [N/m].
    sigma1 : float
        LuGre bristle damping [N s/m].
    """

    model: str = "karnopp"
    Fs_pos: float = 6.0
    Fs_neg: float = 10.0
    Fc_pos: float = 5.0
    Fc_neg: float = 9.0
    Fv_pos: float = 30.0
    Fv_neg: float = 25.0
    DV: float = 0.002
    vs: float = 0.004 / 0.6
    sigma0: float = 1100.0
    sigma1: float = 2.0 * math.sqrt(1100.0)

    def to_dict(self) -> dict[str, Any]:
        """Return the parameters as a ``[friction]`` table."""
        return asdict(self)

    def scaled(self, **factors: float) -> FrictionParams:
        """Return a copy with named parameters multiplied by the given factors."""
        return replace(self, **{k: getattr(self, k) * f for k, f in factors.items()})


@dataclass(frozen=True, slots=True)
class Rig:
    """A complete rig: mechanics, actuator, sensors, controller, friction of the plant."""

    mechanics: Mechanics = field(default_factory=Mechanics)
    sensors: Sensors = field(default_factory=Sensors)
    controller: Controller = field(default_factory=Controller)
    friction: FrictionParams = field(default_factory=FrictionParams)
    source: str = "<defaults>"
    actuator: Actuator = field(default_factory=Actuator)

    @property
    def kind(self) -> str:
        """``"<mechanics>/<actuator>/<controller>"``, e.g. ``cart/current/state_feedback``."""
        return f"{self.mechanics.kind}/{self.actuator.kind}/{self.controller.kind}"

    def describe(self) -> str:
        """One line naming the kinds and their key values (``fricq rig show``)."""
        mech, act, ctrl = self.mechanics, self.actuator, self.controller
        parts = {
            "cart": f"cart with rod (M = {mech.M:g} kg, m = {mech.m:g} kg, L = {mech.L:g} m)",
            "axis": f"plain axis (M = {mech.M:g} kg)",
            "rotary": f"rotary joint (J = {mech.J:g} kg m^2, mgl = {mech.mgl:g} N m)",
        }[mech.kind], (
            f"current-driven (beta = {mech.beta:g})" if act.kind == "current" else
            f"voltage-driven ({_drive_input(act)}, kt = {act.kt:g}, R = {act.R:g} ohm)"
        ), {
            "state_feedback": "state feedback u = -K X",
            "pid": f"position PID on x_ref (kp = {ctrl.kp:g}, ki = {ctrl.ki:g}, "
                   f"kd = {ctrl.kd:g})",
            "none": "open loop (the logged command is replayed)",
        }[ctrl.kind]
        return ", ".join(parts)

    @property
    def is_seed_kind(self) -> bool:
        """True for what the cart kernel simulates: a cart or axis, a current-driven
        actuator, state feedback or open loop."""
        return (self.mechanics.kind in ("cart", "axis") and self.actuator.kind == "current"
                and self.controller.kind in ("state_feedback", "none"))

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Return the rig as nested TOML tables (SI units)."""
        ctrl = asdict(self.controller)
        ctrl["K"] = list(self.controller.K)
        mech = asdict(self.mechanics)
        if self.mechanics.kind == "rotary":
            del mech["M"]  # a rotary joint's inertia is J; M is refused there
        return {
            "rig": mech,
            # a current drive's gain is [rig] beta; its table holds only the kind
            "actuator": (asdict(self.actuator) if self.actuator.kind == "voltage"
                         else {"kind": "current"}),
            "sensors": asdict(self.sensors),
            "controller": ctrl,
            "friction": self.friction.to_dict(),
        }

    def with_friction(self, friction: FrictionParams) -> Rig:
        """Return a copy of the rig with another plant friction."""
        return replace(self, friction=friction)

    def drive_force(self, u: Any, velocity: Any, enabled: Any = None) -> Any:
        """Force [N] (torque [N m] on a rotary joint) the actuator applies for command `u`.

        Parameters
        ----------
        u : float or ndarray
            Logged command in its unit (A, V or a PWM duty).
        velocity : float or ndarray
            Axis velocity [m/s or rad/s] (the back-EMF of a voltage-driven motor).
        enabled : bool or ndarray of bool, optional
            Where the drive is switched on (a recording's ``enable``); where off the
            actuator applies no force at all: no current, and no back-EMF braking either
            (the H-bridge is open). None: always on.

        Returns
        -------
        float or ndarray
            ``beta u`` (current), or ``kt (V - kt v) / R`` with ``V = u`` or ``u supply``;
            0 where not `enabled`.
        """
        act = self.actuator
        if act.kind == "current":
            f = self.mechanics.beta * u
        else:
            volts = u * act.supply if act.input == "duty" else u
            f = act.kt * (volts - act.kt * velocity) / act.R
        if enabled is None:
            return f
        import numpy as np  # here: reading a rig file (`fricq rig show`) needs no numpy

        return np.where(enabled, f, 0.0)

    def applied_force(self, u: Any, x: Any, velocity: Any, enabled: Any = None) -> Any:
        """Every modelled force but friction and the rod's: the drive (none where not
        `enabled`, see :meth:`drive_force`) plus a rotary joint's gravity ``-mgl sin(x)``
        [N or N m] (x [m or rad], velocity [m/s, rad/s])."""
        f = self.drive_force(u, velocity, enabled)
        if self.mechanics.kind == "rotary" and self.mechanics.mgl != 0.0:
            import numpy as np  # here: reading a rig file (`fricq rig show`) needs no numpy

            f = f - self.mechanics.mgl * np.sin(x)
        return f

    def force_rig(self) -> Rig:
        """The current-driven view of this rig (:func:`fricq.physics.plant.force_view`).

        ``beta = 1`` and a current actuator, so a recording whose ``i`` holds the applied
        force [N or N m] reads as a current; a rotary joint becomes an axis whose mass is
        the joint's inertia (identification does not care that x is an angle). A cart is
        returned unchanged apart from its actuator.
        """
        mech = self.mechanics
        if mech.kind == "rotary":
            mech = replace(mech, kind="axis", M=mech.J, m=0.0, beta=1.0, mgl=0.0)
        elif self.actuator.kind != "current":
            mech = replace(mech, beta=1.0)
        return replace(self, mechanics=mech, actuator=Actuator())

    def needs_force_view(self) -> bool:
        """True when identification must see the applied force (a voltage drive, or a
        rotary joint; :func:`fricq.physics.plant.force_view`) instead of the log as is."""
        return self.actuator.kind != "current" or self.mechanics.kind == "rotary"


def _drive_input(act: Actuator) -> str:
    return f"PWM duty of {act.supply:g} V" if act.input == "duty" else "volts"


_TABLES: dict[str, type] = {
    "rig": Mechanics,
    "actuator": Actuator,
    "sensors": Sensors,
    "controller": Controller,
    "friction": FrictionParams,
}
_NONNEGATIVE = {
    "rig": ("M", "m", "L", "J", "pivot_viscous", "pivot_coulomb"),
    "actuator": ("kt", "R", "supply"),
    "sensors": ("x_resolution", "theta_resolution", "velocity_filter_hz", "current_noise"),
    "controller": ("current_limit", "kp", "ki", "kd"),
    "friction": ("Fs_pos", "Fs_neg", "Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV", "vs",
                 "sigma0", "sigma1"),
}
_POSITIVE = {"rig": ("M", "g", "beta"), "controller": ("sample_time",)}
_CHOICES = {("rig", "kind"): RIG_KINDS, ("actuator", "kind"): ACTUATOR_KINDS,
            ("actuator", "input"): ACTUATOR_INPUTS, ("controller", "kind"): CONTROLLER_KINDS,
            ("friction", "model"): FRICTION_MODELS}


def _check_number(table: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        msg = f"expected a number, got {value!r}"
        raise RigError(msg, key=f"{table}.{key}")
    if not math.isfinite(value):
        msg = f"must be finite, got {value!r}"
        raise RigError(msg, key=f"{table}.{key}")
    if key in _NONNEGATIVE.get(table, ()) and value < 0:
        msg = f"must be >= 0, got {value!r}"
        raise RigError(msg, key=f"{table}.{key}")
    if key in _POSITIVE.get(table, ()) and value <= 0:
        msg = f"must be > 0, got {value!r}"
        raise RigError(msg, key=f"{table}.{key}")
    if table == "controller" and key == "sample_time":
        lo, hi = SAMPLE_TIME_RANGE
        if not lo <= value <= hi:
            msg = f"must be between {lo:g} and {hi:g} s, got {value!r}"
            raise RigError(msg, key="controller.sample_time")
    if table == "sensors" and key == "command_delay" and abs(value) > COMMAND_DELAY_MAX:
        msg = f"must be between -{COMMAND_DELAY_MAX:g} and {COMMAND_DELAY_MAX:g} s, got {value!r}"
        raise RigError(msg, key="sensors.command_delay")
    return float(value)


def _build_table(table: str, values: dict[str, Any]) -> Any:
    cls = _TABLES[table]
    known = {f.name for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key not in known:
            msg = f"unknown key (known: {', '.join(sorted(known))})"
            raise RigError(msg, key=f"{table}.{key}")
        choices = _CHOICES.get((table, key))
        if choices is not None:
            if value not in choices:
                msg = f"unknown {key} {value!r} (known: {', '.join(choices)})"
                raise RigError(msg, key=f"{table}.{key}")
            kwargs[key] = value
        elif table == "controller" and key == "K":
            if not isinstance(value, list | tuple) or len(value) != 4:
                msg = "expected a list of 4 gains [kx, ktheta, kxdot, kthetadot]"
                raise RigError(msg, key="controller.K")
            kwargs[key] = tuple(_check_number(table, key, v) for v in value)
        elif table == "rig" and key == "mgl":
            kwargs[key] = _check_number(table, key, value)  # any sign: arm up or down
        else:
            kwargs[key] = _check_number(table, key, value)
    return cls(**kwargs)


def _check_friction(fr: FrictionParams) -> None:
    for side in ("pos", "neg"):
        fs, fc = getattr(fr, f"Fs_{side}"), getattr(fr, f"Fc_{side}")
        if fr.model != "coulomb" and fs < fc:
            msg = f"static friction below Coulomb friction ({fs} < Fc_{side} = {fc})"
            raise RigError(msg, key=f"friction.Fs_{side}")
    if fr.model in ("stribeck", "lugre") and fr.vs <= 0:
        msg_0 = "must be > 0 for the stribeck and lugre models"
        raise RigError(msg_0, key="friction.vs")
    if fr.model == "lugre" and fr.sigma0 <= 0:
        msg_0 = "must be > 0 for the lugre model"
        raise RigError(msg_0, key="friction.sigma0")


def _check_mechanics(mech: Mechanics, given: dict[str, Any]) -> None:
    """The physics each kind needs (issue 18: no division by a zero length later)."""
    kind = given.get("kind", mech.kind)
    if kind == "cart":
        if not mech.m > 0:
            msg = "a cart carries a rod: m must be > 0 (use kind = \"axis\" for none)"
            raise RigError(msg, key="rig.m")
        if not mech.L > 0:
            msg = f"the rod needs a length > 0, got {mech.L!r}"
            raise RigError(msg, key="rig.L")
    elif mech.m != 0:
        msg = f"a {kind} rig has no rod: m must be 0, got {mech.m!r}"
        raise RigError(msg, key="rig.m")
    if mech.kind == "rotary":
        if "M" in given:
            msg = "a rotary joint has no mass M; its inertia is J [kg m^2]"
            raise RigError(msg, key="rig.M")
        if "J" not in given or not mech.J > 0:
            msg = "a rotary joint needs its inertia J > 0 [kg m^2] about the joint axis"
            raise RigError(msg, key="rig.J")
    elif mech.mgl != 0:
        msg = "the gravity load mgl is for kind = \"rotary\" only"
        raise RigError(msg, key="rig.mgl")


def _check_actuator(act: Actuator, mech: Mechanics, given: dict[str, Any]) -> None:
    if act.kind == "current":
        extra = sorted(k for k in given if k in ("input", "kt", "R", "supply"))
        if extra:
            msg = "a current-driven actuator uses [rig] beta; kt, R, supply, input are for " \
                  "kind = \"voltage\""
            raise RigError(msg, key=f"actuator.{extra[0]}")
        return
    for key in ("kt", "R"):
        if not getattr(act, key) > 0:
            msg = f"a voltage-driven actuator needs {key} > 0"
            raise RigError(msg, key=f"actuator.{key}")
    if act.input == "duty" and not act.supply > 0:
        msg = "a PWM duty input needs the supply voltage > 0 [V]"
        raise RigError(msg, key="actuator.supply")
    if mech.kind == "cart":
        msg = "a cart (with rod) runs on a current-driven actuator only"
        raise RigError(msg, key="actuator.kind")


def _check_controller(ctrl: Controller, mech: Mechanics, act: Actuator) -> None:
    if ctrl.kind == "state_feedback" and (mech.kind == "rotary" or act.kind != "current"):
        msg = (f"state feedback u = -K X is for a current-driven cart or axis, not a "
               f"{mech.kind} driven by {act.kind} (use kind = \"pid\" or \"none\")")
        raise RigError(msg, key="controller.kind")
    if ctrl.kind == "pid":
        if mech.kind == "cart":
            msg = "a cart with a rod is balanced by state feedback, not a position PID"
            raise RigError(msg, key="controller.kind")
        if ctrl.kp == 0 and ctrl.kd == 0 and ctrl.ki == 0:
            msg = "a pid controller needs a gain: kp, ki or kd > 0"
            raise RigError(msg, key="controller.kp")


def _check_stated(mech: Mechanics, act: Actuator, given: dict[str, Any]) -> None:
    """A rig that states ``kind = "axis"`` or ``"rotary"``, or an axis by ``m = 0``, must
    state the numbers whose defaults are the seed cart's (its 3.22 kg and 32.396 N/A on a
    servo or a ball screw are silently wrong by orders of magnitude); a rotary joint's J
    is checked with its mechanics. A file stating neither keeps the seed's defaults."""
    if given.get("kind") not in ("axis", "rotary") and not ("m" in given
                                                           and mech.kind == "axis"):
        return  # neither a stated kind nor an axis stated by m = 0 (README's spelling)
    if mech.kind == "axis" and "M" not in given:
        msg = "a plain axis needs its moving mass M [kg] (the default is the seed cart's)"
        raise RigError(msg, key="rig.M")
    if act.kind == "current" and "beta" not in given:
        unit = "N m/A" if mech.kind == "rotary" else "N/A"
        msg = (f"a current-driven {mech.kind} needs its force constant beta [{unit}] (the"
               " default is the seed cart's; for a voltage or PWM drive give [actuator])")
        raise RigError(msg, key="rig.beta")


def _reraise(err: RigError, source: str) -> RigError:
    """`err` with the file named: its message without the key it already carries (the
    key goes back in once, through ``key=``)."""
    message = err.message
    if err.key and message.startswith(f"{err.key}: "):
        message = message[len(err.key) + 2:]
    return RigError(message, key=err.key, source=source)


def rig_from_dict(data: dict[str, Any], *, source: str = "<dict>") -> Rig:
    """Build and validate a :class:`Rig` from nested tables (a parsed TOML file).

    Raises
    ------
    RigError
        On an unknown table or key, a non-number, a non-finite or impossible value
        (negative mass, a rod of zero length, ``beta <= 0``, ``Fs < Fc``, a sample time
        outside :data:`SAMPLE_TIME_RANGE`) or an unknown combination of kinds (a rotary
        joint under state feedback), naming the key.
    """
    parts: dict[str, Any] = {}
    for table, values in data.items():
        if table not in _TABLES:
            msg = f"unknown table [{table}] (known: {', '.join(_TABLES)})"
            raise RigError(msg, source=source)
        if not isinstance(values, dict):
            msg_0 = "expected a table"
            raise RigError(msg_0, key=table, source=source)
        if (table == "rig" and values.get("kind") in ("axis", "rotary")
                and "m" not in values):
            values = {**values, "m": 0.0}  # no rod: not the seed's 0.23 kg by default
        try:
            parts[table] = _build_table(table, values)
        except RigError as err:
            raise _reraise(err, source) from err
    friction = parts.get("friction", FrictionParams())
    mech = parts.get("rig", Mechanics())
    act = parts.get("actuator", Actuator())
    ctrl = parts.get("controller", Controller())
    try:
        _check_friction(friction)
        _check_mechanics(mech, data.get("rig", {}))
        _check_actuator(act, mech, data.get("actuator", {}))
        _check_controller(ctrl, mech, act)
        _check_stated(mech, act, data.get("rig", {}))
    except RigError as err:
        raise _reraise(err, source) from err
    return Rig(mechanics=mech, sensors=parts.get("sensors", Sensors()), controller=ctrl,
               friction=friction, source=source, actuator=act)


def load_rig(path: str | Path | None) -> Rig:
    """Load a rig TOML file; ``None`` returns the seed rig.

    Raises
    ------
    RigError
        If the file is missing, not a regular file, not UTF-8 text, not TOML, holds no
        table, or holds a bad key or value.
    """
    if path is None:
        return Rig()
    p = Path(path)
    data = read_toml_file(p, "rig")
    if not data:  # an emptied or cut-off file would silently be the seed cart
        msg = "rig file holds no table (empty?); leave out --rig for the seed's rig"
        raise RigError(msg, source=str(p))
    return rig_from_dict(data, source=str(p))


def stated_keys(path: str | Path | None) -> frozenset[str]:
    """``table.key`` of every value the rig file at `path` states; the rest of a loaded rig
    are defaults (``fricq diagnose`` infers those from the log instead). ``None``: none.

    Raises
    ------
    RigError
        If the file cannot be read as TOML (as :func:`load_rig`).
    """
    if path is None:
        return frozenset()
    raw = read_toml_file(path, "rig")
    return frozenset(f"{table}.{key}" for table, values in raw.items()
                     if isinstance(values, dict) for key in values)


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value))


def _unused(rig: Rig) -> dict[str, str]:
    """``table.key`` -> why the rig's kinds do not use it (a resolved rig holds every key,
    most of them defaults: `fricq rig show` on a servo printed the seed's gains K)."""
    ctrl = rig.controller.kind
    by = {"pid": "a pid controller", "none": "no controller (the command is replayed)",
          "state_feedback": "state feedback"}[ctrl]
    out: dict[str, str] = {}
    if ctrl != "state_feedback":
        out["controller.K"] = by
    if ctrl != "pid":
        out |= {f"controller.{k}": by for k in ("kp", "ki", "kd")}
    if rig.mechanics.kind != "cart":
        name = {"axis": "a plain axis", "rotary": "a rotary joint"}[rig.mechanics.kind]
        out["sensors.theta_resolution"] = f"no rod angle on {name}"
        # the rod's keys; J is the rod's inertia on an axis but the joint's on a rotary one
        rod = ("L", "pivot_viscous", "pivot_coulomb") + (
            ("J",) if rig.mechanics.kind == "axis" else ())
        out |= {f"rig.{k}": f"no rod on {name}" for k in rod}
    if rig.actuator.kind == "voltage":
        out["rig.beta"] = "a voltage drive's force is kt (V - kt v) / R"
    return out


def dump_rig(rig: Rig) -> str:
    """Return `rig` as TOML text that :func:`load_rig` reads back identical; a key the
    rig's kinds do not use says so in a comment."""
    unused = _unused(rig)
    lines: list[str] = []
    for table, values in rig.to_dict().items():
        lines.append(f"[{table}]")
        for k, v in values.items():
            why = unused.get(f"{table}.{k}")
            lines.append(f"{k} = {_toml_value(v)}" + (f"  # unused: {why}" if why else ""))
        lines.append("")
    return "\n".join(lines)
