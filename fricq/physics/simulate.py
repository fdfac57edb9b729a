"""The rig simulator: closed loop, open loop and ramp tests, single and batched.

The plant is the nonlinear cart-pendulum of :mod:`fricq.physics.cartpole` with one of the
friction models of :mod:`fricq.physics.friction`, integrated by semi-implicit Euler with
``n_sub`` sub-steps per controller period (default 8: 62.5 us at 2 kHz, fine enough that
a stick-slip transition is resolved to well under the Karnopp band). The controller runs
at ``sample_time`` with a zero-order hold. The sensor chain quantises the encoders to the
nearest count and estimates velocities with a first-order filtered derivative (the
"high-gain observer" of the seed) of bandwidth ``velocity_filter_hz``.

Why numba: see ``docs/simulator.md``. The kernels live in :mod:`fricq.physics._kernels`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Literal

import numpy as np

from fricq import __version__
from fricq._typing import FloatArray
from fricq.errors import RigError
from fricq.io.recording import Recording
from fricq.physics import _layout as _lay
from fricq.physics.friction import friction_model, friction_vector
from fricq.rig import MAX_TICKS, FrictionParams, Mechanics, Rig

__all__ = [
    "BatchResult",
    "RampProfile",
    "SimulationResult",
    "mechanics_vector",
    "simulate",
    "simulate_batch",
    "simulate_cart_velocity",
    "simulate_to_file",
]

Mode = Literal["closed", "open", "ramp"]
_MODES = {"closed": _lay.MODE_CLOSED, "open": _lay.MODE_OPEN, "ramp": _lay.MODE_RAMP}
#: Ticks per kernel call when a progress or chunk callback is given.
_CHUNK_TICKS = 20_000


@dataclass(frozen=True, slots=True)
class RampProfile:
    """Open-loop current ramps with the rod hanging (METHODS.md section 3.1).

    The current rises at ``rate`` until the cart has moved ``travel`` from where the ramp
    began, drops to zero for ``rest``, then ramps the other way; ``first`` is the first
    direction (+1 or -1). ``i_max`` caps the ramp.

    Attributes
    ----------
    rate : float
        Ramp slope [A/s].
    travel : float
        Distance that ends a ramp [m].
    rest : float
        Pause between ramps [s].
    i_max : float
        Largest ramp current [A].
    first : float
        Direction of the first ramp, +1 or -1.
    """

    rate: float = 0.2
    travel: float = 0.05
    rest: float = 1.5
    i_max: float = 1.5
    first: float = 1.0

    def vector(self) -> FloatArray:
        """Kernel ramp vector."""
        return np.array([self.rate, self.travel, self.rest, self.i_max, self.first])


@dataclass(frozen=True, slots=True, eq=False)
class SimulationResult:
    """One simulated run, sampled at the controller rate.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Tick times [s].
    i : ndarray, shape (n,)
        Logged command current [A] (with the configured current noise).
    x, theta : ndarray, shape (n,)
        Measured (quantised) cart position [m] and rod angle [rad], 0 = upright.
    xdot, thetadot : ndarray, shape (n,)
        Observer velocities [m/s], [rad/s].
    x_true, theta_true, v_true, omega_true : ndarray, shape (n,)
        True plant states at the ticks.
    friction : ndarray, shape (n,)
        Mean friction force over each tick [N].
    u_c, u_f : ndarray, shape (n,)
        Controller and compensator forces [N] (zero outside closed loop).
    rig : Rig
        The simulated rig (plant friction in ``rig.friction``).
    mode : str
        ``closed``, ``open`` or ``ramp``.
    info : dict
        Seed, sub-steps, initial state, ramp profile: everything to repeat the run.
    """

    t: FloatArray
    i: FloatArray
    x: FloatArray
    theta: FloatArray
    xdot: FloatArray
    thetadot: FloatArray
    x_true: FloatArray
    theta_true: FloatArray
    v_true: FloatArray
    omega_true: FloatArray
    friction: FloatArray
    u_c: FloatArray
    u_f: FloatArray
    rig: Rig
    mode: str
    info: dict[str, Any] = field(default_factory=dict)

    def to_recording(self, *, source: str = "<simulation>") -> Recording:
        """Return the logged signals as a canonical :class:`Recording`."""
        has_rod = self.rig.mechanics.has_rod
        return Recording(
            t=self.t, i=self.i, x=self.x,
            theta=self.theta if has_rod else None,
            xdot=self.xdot,
            thetadot=self.thetadot if has_rod else None,
            source=source, meta={"format": "simulation", "truth": self.truth()},
        )

    def truth(self) -> dict[str, Any]:
        """Everything that generated the run, JSON-ready (the sidecar of a log)."""
        return {
            "fricq_version": __version__,
            "mode": self.mode,
            "rig": self.rig.to_dict(),
            **self.info,
        }


@dataclass(frozen=True, slots=True, eq=False)
class BatchResult:
    """Many simulated runs on one time base; arrays have shape (n_sets, n).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Tick times [s].
    i, x, theta, xdot, thetadot : ndarray, shape (n_sets, n)
        Logged signals as in :class:`SimulationResult`.
    x_true, v_true : ndarray, shape (n_sets, n)
        True cart position [m] and velocity [m/s].
    """

    t: FloatArray
    i: FloatArray
    x: FloatArray
    theta: FloatArray
    xdot: FloatArray
    thetadot: FloatArray
    x_true: FloatArray
    v_true: FloatArray


def mechanics_vector(mech: Mechanics) -> FloatArray:
    """Return the kernel mechanics vector of `mech`."""
    return np.array([mech.M, mech.m, mech.L, mech.J, mech.g, mech.beta, mech.pivot_viscous,
                     mech.pivot_coulomb], dtype=np.float64)


def _sensor_vector(rig: Rig) -> FloatArray:
    s = rig.sensors
    return np.array([s.x_resolution, s.theta_resolution, s.velocity_filter_hz])


def _initial_state(rig: Rig, mode: str, x0: Sequence[float] | None) -> FloatArray:
    if x0 is None:
        # closed loop: the seed's 0.1 degree initial lean; ramp: rod hanging at rest
        x0 = {"closed": (0.0, np.deg2rad(0.1), 0.0, 0.0),
              "open": (0.0, 0.0, 0.0, 0.0),
              "ramp": (0.0, np.pi, 0.0, 0.0)}[mode]
    state = np.zeros(5)
    vals = np.asarray(x0, dtype=float)
    if vals.size not in (4, 5) or not np.all(np.isfinite(vals)):
        msg = "initial state needs 4 finite values [x, theta, xdot, thetadot]"
        raise RigError(msg,
                       key="x0")
    state[: vals.size] = vals
    if not rig.mechanics.has_rod:
        state[1] = state[3] = 0.0
    return state


def _ticks(rig: Rig, duration: float) -> int:
    if not (np.isfinite(duration) and duration > 0):
        msg = f"must be a positive number of seconds, got {duration!r}"
        raise RigError(msg,
                       key="duration")
    n = duration / rig.controller.sample_time
    if n > MAX_TICKS:
        msg = (f"{duration:g} s at a sample time of {rig.controller.sample_time:g} s is "
               f"{n:.3g} ticks, more than {MAX_TICKS}; shorten the run or raise "
               "controller.sample_time")
        raise RigError(msg, key="duration")
    return int(round(n))


def _open_command(rig: Rig, n_ticks: int, i_open: tuple[FloatArray, FloatArray] | None
                  ) -> FloatArray:
    if i_open is None:
        msg = "open-loop mode needs a current sequence (t, i)"
        raise RigError(msg, key="i_open")
    t_in, i_in = (np.asarray(a, dtype=float) for a in i_open)
    if t_in.shape != i_in.shape or t_in.size < 1 or np.any(np.diff(t_in) <= 0):
        msg = "current sequence needs matching, increasing time stamps"
        raise RigError(msg,
                       key="i_open")
    # zero-order hold: each tick takes the last command issued at or before it
    tk = t_in[0] + np.arange(n_ticks) * rig.controller.sample_time
    idx = np.clip(np.searchsorted(t_in, tk + 1e-12, side="right") - 1, 0, t_in.size - 1)
    return np.ascontiguousarray(i_in[idx])


def simulate(
    rig: Rig,
    *,
    duration: float,
    mode: Mode = "closed",
    x0: Sequence[float] | None = None,
    seed: int = 0,
    n_sub: int = 8,
    i_open: tuple[FloatArray, FloatArray] | None = None,
    ramp: RampProfile | None = None,
    compensator: Any | None = None,
    progress: Callable[[float], None] | None = None,
    on_chunk: Callable[[int, dict[str, FloatArray]], None] | None = None,
) -> SimulationResult:
    """Simulate `rig` for `duration` seconds.

    Parameters
    ----------
    rig : Rig
        Mechanics, sensors, controller and the plant's true friction.
    duration : float
        Simulated time [s].
    mode : {"closed", "open", "ramp"}
        State feedback ``u = -K X`` (+ compensator), open loop driven by `i_open`, or the
        ramp test of `ramp` with the rod hanging.
    x0 : sequence of 4 float, optional
        Initial ``[x, theta, xdot, thetadot]`` [m, rad, m/s, rad/s]; default a 0.1 degree
        lean (closed), rest (open) or hanging rod (ramp).
    seed : int
        Seed of the current noise.
    n_sub : int
        Integration sub-steps per controller period.
    i_open : (t, i) arrays, optional
        Current command [A] at times [s] for open loop (zero-order hold onto the ticks;
        the run starts at ``t[0]``).
    ramp : RampProfile, optional
        Ramp test profile (default :class:`RampProfile`).
    compensator : object, optional
        A :mod:`fricq.compensate` compensator (``kernel_args()`` gives its code, parameter
        and state arrays); closed loop only.
    progress : callable, optional
        Called with the completed fraction in [0, 1] between chunks.
    on_chunk : callable, optional
        Called after each chunk of ticks with the index of its first tick and the logged
        signals of the chunk (``t, i, x, theta, xdot, thetadot`` as in
        :meth:`SimulationResult.to_recording`, as views that stay valid and unchanged), so
        a caller can write them while the next chunk runs (the kernel releases the GIL).

    Returns
    -------
    SimulationResult
    """
    if mode not in _MODES:
        msg = f"unknown mode {mode!r} (known: {', '.join(_MODES)})"
        raise RigError(msg, key="mode")
    if n_sub < 1:
        msg = "must be >= 1"
        raise RigError(msg, key="n_sub")
    n = _ticks(rig, duration)
    T = rig.controller.sample_time
    ramp = ramp or RampProfile()
    model = friction_model(rig.friction)
    mech = mechanics_vector(rig.mechanics)
    sens = _sensor_vector(rig)
    rampv = ramp.vector()
    st = np.zeros(_lay.N_STATE)
    init_state, simulate_kernel = _run_kernels()
    init_state(_initial_state(rig, mode, x0), sens, rampv, rig.mechanics.has_rod, st)
    cmd = _open_command(rig, n, i_open) if mode == "open" else np.zeros(n)
    t_start = float(np.asarray(i_open[0])[0]) if mode == "open" and i_open else 0.0
    rng = np.random.default_rng(seed)
    noise = (rng.normal(0.0, rig.sensors.current_noise, n) if rig.sensors.current_noise > 0
             else np.zeros(n))
    if compensator is not None:
        comp_code, cp, cs = compensator.kernel_args()
    else:
        comp_code, cp, cs = 0, np.zeros(1), np.zeros(1)
    K = np.asarray(rig.controller.K, dtype=float)
    out = np.empty((_lay.N_OUT, n))
    t = t_start + np.arange(n, dtype=np.float64) * T
    logged = _logged(t, out, rig.mechanics.has_rod)
    chunk = n if progress is None and on_chunk is None else _CHUNK_TICKS
    for k0 in range(0, n, chunk):
        k1 = min(n, k0 + chunk)
        simulate_kernel(mech, int(model.code), model.vector(), sens, K, float(T), int(n_sub),
                        k1 - k0, st, _MODES[mode], cmd[k0:k1], rampv,
                        float(rig.controller.current_limit), noise[k0:k1], int(comp_code), cp,
                        cs, out[:, k0:k1])
        if on_chunk is not None:
            on_chunk(k0, {k: v[k0:k1] for k, v in logged.items()})
        if progress is not None:
            progress(k1 / n)
    info = {"seed": seed, "n_sub": n_sub, "duration": duration,
            "x0": _initial_state(rig, mode, x0)[:4].tolist()}
    if mode == "ramp":
        info["ramp"] = {k: getattr(ramp, k) for k in ramp.__slots__}
    return SimulationResult(
        t=t, i=out[_lay.OUT_I], x=out[_lay.OUT_X], theta=out[_lay.OUT_TH], xdot=out[_lay.OUT_XD],
        thetadot=out[_lay.OUT_THD], x_true=out[_lay.OUT_XT], theta_true=out[_lay.OUT_THT],
        v_true=out[_lay.OUT_VT], omega_true=out[_lay.OUT_OMT], friction=out[_lay.OUT_F],
        u_c=out[_lay.OUT_UC], u_f=out[_lay.OUT_UF], rig=rig, mode=mode, info=info,
    )


def _kern() -> ModuleType:
    """The numba kernels (importing them imports numba)."""
    from fricq.physics import _kernels

    return _kernels


def _run_kernels() -> tuple[Callable[..., None], Callable[..., None]]:
    """``init_state`` and ``simulate_kernel``: the ahead-of-time compiled ones of
    :mod:`fricq._aot` when built (bit-identical, no numba import; arguments they were not
    compiled for go to numba's), else numba's."""
    from fricq import _aot

    return _aot.kernel("init_state"), _aot.kernel("simulate_kernel")


def _logged(t: FloatArray, out: FloatArray, has_rod: bool) -> dict[str, FloatArray]:
    """The logged channels of the kernel output, in the order of a recording's columns."""
    sig = {"t": t, "i": out[_lay.OUT_I], "x": out[_lay.OUT_X], "theta": out[_lay.OUT_TH],
           "xdot": out[_lay.OUT_XD], "thetadot": out[_lay.OUT_THD]}
    if not has_rod:
        del sig["theta"], sig["thetadot"]
    return sig


def simulate_to_file(
    rig: Rig,
    path: str | Path,
    *,
    duration: float,
    mode: Mode = "closed",
    seed: int = 0,
    n_sub: int = 8,
    ramp: RampProfile | None = None,
    log_step: int = 1,
    progress: Callable[[float], None] | None = None,
    inputs: Iterable[str | Path] = (),
) -> tuple[SimulationResult, Recording]:
    """Simulate `rig` (as :func:`simulate`) and write the log to `path`.

    The format follows the suffix (:func:`fricq.io.write_output`: ``.csv``, ``.parquet``,
    ``.mcap``). A CSV is written while the simulation runs: each finished chunk of ticks is
    formatted in worker threads as the next one is computed.

    Parameters
    ----------
    log_step : int
        Log every `log_step`-th tick (1: the controller rate).
    inputs : paths
        Files the command read (a rig file), never to be written over.

    Returns
    -------
    (SimulationResult, Recording)
        The run at the controller rate, and the recording written (``log_step`` applied,
        ``source`` = `path`).
    """
    from fricq.io._bulk_write import open_csv_stream, write_output

    p = Path(path)
    step = max(1, int(log_step))
    kw: dict[str, Any] = {"duration": duration, "mode": mode, "seed": seed, "n_sub": n_sub,
                          "ramp": ramp, "progress": progress}
    if p.suffix.lower() != ".csv":
        result = simulate(rig, **kw)
        rec = _decimated(result.to_recording(source=str(p)), step)
        write_output(rec, p, inputs=inputs)
        return result, rec
    names = list(_logged(np.empty(0), np.empty((_lay.N_OUT, 0)), rig.mechanics.has_rod))
    with open_csv_stream(p, names, inputs=inputs) as stream:

        def write(k0: int, sig: dict[str, FloatArray]) -> None:
            first = (-k0) % step  # the first tick of this chunk that is logged
            stream.write([sig[c][first::step] for c in names])

        result = simulate(rig, on_chunk=write, **kw)
    return result, _decimated(result.to_recording(source=str(p)), step)


def _decimated(rec: Recording, step: int) -> Recording:
    return rec if step == 1 else rec.select(slice(None, None, step))  # type: ignore[arg-type]


def simulate_batch(
    rig: Rig,
    frictions: Sequence[FrictionParams],
    *,
    duration: float,
    mode: Mode = "closed",
    mechanics: Sequence[Mechanics] | None = None,
    x0: Sequence[Sequence[float]] | None = None,
    i_open: tuple[FloatArray, FloatArray] | None = None,
    ramp: RampProfile | None = None,
    seed: int = 0,
    n_sub: int = 8,
) -> BatchResult:
    """Simulate many parameter sets at once, in parallel threads (no compensator).

    All sets share the rig's sensors, controller and friction *model*; each has its own
    friction parameters (and optionally mechanics and initial state). Open loop drives
    every set with the same current sequence.

    Parameters
    ----------
    frictions : sequence of FrictionParams, length n_sets
        Plant friction per set; every ``model`` must equal ``frictions[0].model``.
    mechanics : sequence of Mechanics, optional
        Mechanics per set (default: the rig's, for all).
    x0 : sequence of initial states, optional
        One ``[x, theta, xdot, thetadot]`` per set.

    Returns
    -------
    BatchResult
    """
    if not frictions:
        msg = "needs at least one parameter set"
        raise RigError(msg, key="frictions")
    models = {f.model for f in frictions}
    if len(models) != 1:
        msg = f"all sets must share one model, got {sorted(models)}"
        raise RigError(msg,
                       key="frictions")
    n_sets = len(frictions)
    if mechanics is not None and len(mechanics) != n_sets:
        msg = "needs one Mechanics per parameter set"
        raise RigError(msg, key="mechanics")
    if x0 is not None and len(x0) != n_sets:
        msg = "needs one initial state per parameter set"
        raise RigError(msg, key="x0")
    n = _ticks(rig, duration)
    ramp = ramp or RampProfile()
    rampv = ramp.vector()
    sens = _sensor_vector(rig)
    code = friction_model(frictions[0]).code
    fps = np.stack([friction_vector(f) for f in frictions])
    mechs = np.stack([mechanics_vector(m) for m in (mechanics or [rig.mechanics] * n_sets)])
    states = np.zeros((n_sets, _lay.N_STATE))
    kern = _kern()  # numba: the batch kernel runs its sets in parallel threads (prange)
    for j in range(n_sets):
        kern.init_state(_initial_state(rig, mode, None if x0 is None else x0[j]), sens, rampv,
                        bool(mechs[j, _lay.R_MROD] > 0), states[j])
    cmd = _open_command(rig, n, i_open) if mode == "open" else np.zeros(n)
    cmds = np.ascontiguousarray(np.broadcast_to(cmd, (n_sets, n)))
    rng = np.random.default_rng(seed)
    sigma = rig.sensors.current_noise
    noise = rng.normal(0.0, sigma, (n_sets, n)) if sigma > 0 else np.zeros((n_sets, n))
    out = np.empty((n_sets, _lay.N_OUT, n))
    kern.simulate_batch_kernel(mechs, code, fps, sens, np.asarray(rig.controller.K, float),
                               rig.controller.sample_time, n_sub, n, states, _MODES[mode],
                               cmds, rampv, rig.controller.current_limit, noise, out)
    t0 = float(np.asarray(i_open[0])[0]) if mode == "open" and i_open else 0.0
    return BatchResult(
        t=t0 + np.arange(n, dtype=np.float64) * rig.controller.sample_time,
        i=out[:, _lay.OUT_I],
        x=out[:, _lay.OUT_X], theta=out[:, _lay.OUT_TH], xdot=out[:, _lay.OUT_XD],
        thetadot=out[:, _lay.OUT_THD], x_true=out[:, _lay.OUT_XT], v_true=out[:, _lay.OUT_VT],
    )


def simulate_cart_velocity(
    friction: FrictionParams, push: FloatArray, m_eff: FloatArray, *, dt: float,
    n_sub: int = 40, v0: float = 0.0, v_reset: FloatArray | None = None,
) -> FloatArray:
    """Cart velocity [m/s] driven by a measured push (seed eq. 3.11).

    Only the cart is simulated, ``m_eff vdot = push - F(v)``, with the push ``F_e +
    F_rod`` [N] and the effective mass ``M + M_rod`` [kg] taken from a recording
    (:func:`fricq.physics.rod_terms`), so the open loop is stable even when the rig's
    pendulum is not. Static friction models only.

    Parameters
    ----------
    friction : FrictionParams
        The cart's friction (any static model).
    push, m_eff : ndarray, shape (n,)
        Push [N] and effective mass [kg], held over each sample.
    dt : float
        Sample interval [s].
    n_sub : int
        Sub-steps per sample.
    v0 : float
        Initial velocity [m/s].
    v_reset : ndarray, shape (n,), optional
        Velocity [m/s] to restart from at each sample where it is not NaN (multiple
        shooting: each segment starts from the measured state, so an error in one stick
        phase does not carry into the rest of the record).
    """
    model = friction_model(friction)
    if model.is_dynamic:
        msg = "the cart-velocity simulation needs a static friction model"
        raise RigError(msg,
                       key="friction.model")
    push = np.ascontiguousarray(push, dtype=np.float64)
    m_eff = np.ascontiguousarray(m_eff, dtype=np.float64)
    out = np.empty(push.size)
    resets = (np.full(push.size, np.nan) if v_reset is None
              else np.ascontiguousarray(v_reset, dtype=np.float64))
    _kern().cart_velocity_kernel(model.code, model.vector(), push, m_eff, float(dt),
                                 int(n_sub), float(v0), resets, out)
    return out
