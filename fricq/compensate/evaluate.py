"""Compensators in closed-loop simulation, scored by the seed's indices (seed section 4.4).

The plant always has the rig's true friction (``rig.friction``); the compensator believes in
a *model* (an identify result, or the rig's own friction for perfect knowledge). Each run
starts from the seed's 0.1 degree lean and lasts ``duration`` (default 30 s); the indices
cover the last ``window`` seconds (default 10 s, i.e. t in [20, 30) s, after the start-up
transient and several limit-cycle periods):

- angle IAE ``sum |theta| T`` [deg s] and variance [deg^2] of the measured rod angle;
- position IAE [mm s] and variance [mm^2] of the measured cart position;
- control norm ``sqrt(sum i^2)`` [A] of the total command current ``i = (u_c + u_f) /
  beta`` over the window's controller samples (20 000 at 2 kHz). The seed does not state
  the signal or unit; its Table 4.4 value without compensation, 33.7, fits amperes at the
  controller rate (an rms of 0.24 A = 7.7 N, the size of the limit cycle's push), not
  newtons or a 100 Hz log. The norm grows with the sample rate and the window.

A run is ``stable`` when every state stays finite, ``|theta| < theta_limit`` (30 deg) and
``|x| < x_limit`` (0.4 m, inside a Quanser IP02 rail) over the whole run; an unstable run
reports its indices as None instead of numbers from a diverging loop.

A plain axis or rotary joint under a ``pid`` controller has no rod and no lean to recover
from: it is driven by a reference log (``drive``, the log's ``x_ref`` from its measured
initial state, as ``fricq simulate --drive``) through
:func:`fricq.physics.plant.simulate_recording` with the compensator in its loop, and scored
over the last ``window`` s of the log (None: all of it). Its indices are the IAE and variance
of the measured tracking error ``x_ref - x`` (an axis in mm s and mm^2, a rotary joint in
deg s and deg^2) and the norm of the command in its own unit (A, V or duty: the
``Indices.units`` of the row); the angle indices do not exist there (None). Such a run is
unstable when its states do not stay finite or it strays from the reference by more than
the reference's own span (peak to peak) at any tick. A ``none`` controller (a replayed command) has
no loop to compensate in and is refused.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.optimize

from fricq._typing import FloatArray
from fricq.compensate import COMPENSATORS, make_compensator
from fricq.errors import InputError, MethodError, RigError, UsageError
from fricq.io.recording import Recording, check_driven
from fricq.parallel import check_jobs, in_worker, map_jobs, worker_pool
from fricq.physics.plant import PlantSimulation, simulate_recording
from fricq.physics.simulate import SimulationResult, simulate
from fricq.rig import FrictionParams, Rig

__all__ = [
    "INDICES",
    "ROBUSTNESS_CASES",
    "Comparison",
    "EvalConfig",
    "Indices",
    "RobustnessResult",
    "Run",
    "SweepResult",
    "TuneResult",
    "compare",
    "index_units",
    "performance",
    "robustness",
    "run",
    "sweep",
    "tune",
]

#: Index names, in the order of seed Table 4.4, with units.
INDICES = {"angle_iae": "deg s", "angle_var": "deg^2", "position_iae": "mm s",
           "position_var": "mm^2", "control_norm": "A"}

#: Robustness cases: label -> (factor on Fc, factor on Fs) of the compensator's model.
ROBUSTNESS_CASES = {
    "nominal": (1.0, 1.0),
    "Fc -20%": (0.8, 1.0), "Fc +20%": (1.2, 1.0),
    "Fs -20%": (1.0, 0.8), "Fs +20%": (1.0, 1.2),
    "both -20%": (0.8, 0.8), "both +20%": (1.2, 1.2),
}

Options = Mapping[str, Mapping[str, Any]]


@dataclass(frozen=True, slots=True)
class EvalConfig:
    """How a compensator is run and scored.

    Attributes
    ----------
    duration : float
        Simulated time per run [s] (a cart; a run driven by a log lasts the log).
    window : float or None
        Length of the scored window at the end of the run [s]; None: the whole run.
    theta_limit : float
        Largest rod angle of a stable run [rad].
    x_limit : float
        Largest cart excursion of a stable run [m].
    seed : int
        Seed of the simulator's current noise.
    n_sub : int
        Integration sub-steps per controller period.
    """

    duration: float = 30.0
    window: float | None = 10.0
    theta_limit: float = math.radians(30.0)
    x_limit: float = 0.4
    seed: int = 0
    n_sub: int = 8

    def check(self) -> EvalConfig:
        """Return self, or raise :class:`UsageError` naming the first impossible field."""
        for key in ("duration", "window", "theta_limit", "x_limit"):
            value = getattr(self, key)
            if key == "window" and value is None:
                continue
            if not (math.isfinite(value) and value > 0):
                msg = f"must be a positive number, got {value!r}"
                raise UsageError(msg, key=key)
        if self.window is not None and self.window > self.duration:
            msg = f"window ({self.window:g} s) longer than the run ({self.duration:g} s)"
            raise UsageError(msg, key="window")
        return self


@dataclass(frozen=True, slots=True)
class Indices:
    """The seed's performance indices of one run (seed Table 4.4).

    Attributes
    ----------
    name : str
        Compensator name.
    angle_iae, angle_var : float or None
        IAE [deg s] and variance [deg^2] of the rod angle; None when unstable or on a rig
        without a rod (a driven axis or rotary joint).
    position_iae, position_var : float or None
        IAE [mm s] and variance [mm^2] of the cart position (a driven rig: of its tracking
        error, in `units`); None when unstable.
    control_norm : float or None
        Euclidean norm of the command over the window [A; a driven rig: `units`]; None
        when unstable.
    stable : bool
        False when the run diverged (see the module notes).
    settings : dict
        The compensator's resolved settings (SI), JSON-ready.
    label : str
        What distinguishes this run in a sweep or robustness table ('' in a comparison).
    units : dict of str to str
        The unit of each index that exists on the rig (:func:`index_units`).
    """

    name: str
    angle_iae: float | None
    angle_var: float | None
    position_iae: float | None
    position_var: float | None
    control_norm: float | None
    stable: bool
    settings: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    units: dict[str, str] = field(default_factory=lambda: dict(INDICES))

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of one result row."""
        return asdict(self)

    def value(self, index: str) -> float:
        """Index `index` as a float (inf when unstable)."""
        v = getattr(self, index)
        return math.inf if v is None else float(v)


@dataclass(frozen=True, slots=True, eq=False)
class Run:
    """One closed-loop run: its indices and the simulation behind them (a driven rig's
    :class:`~fricq.physics.plant.PlantSimulation`; None when it diverged)."""

    indices: Indices
    result: SimulationResult | PlantSimulation | None


def index_units(rig: Rig) -> dict[str, str]:
    """The units of the indices that exist on `rig`: all of :data:`INDICES` on a rig under
    state feedback; on a driven axis or rotary joint the tracking error's (mm or deg) and
    the command's (A for a current drive, V or duty for a voltage drive)."""
    if rig.controller.kind == "state_feedback":
        return dict(INDICES)
    length = "deg" if rig.mechanics.kind == "rotary" else "mm"
    act = rig.actuator
    command = "A" if act.kind == "current" else ("duty" if act.input == "duty" else "V")
    return {"position_iae": f"{length} s", "position_var": f"{length}^2",
            "control_norm": command}


def _scored(t: FloatArray, T: float, window: float | None) -> np.ndarray:
    """The ticks `t` [s] (period `T` [s]) of the scored window: the last `window` s of the
    run, or all of it (None)."""
    if window is None:
        return np.ones(t.size, dtype=bool)
    return t >= t[-1] + T - window - 0.5 * T


def _check_drive(rig: Rig, drive: Recording | None) -> None:
    """Refuse a rig and drive log that :func:`run` cannot evaluate (before any run)."""
    kind = rig.controller.kind
    if kind == "state_feedback":
        if drive is not None:
            msg = (f"a rig under state feedback is simulated from the seed's lean, not "
                   f"driven by a log (rig kind {rig.kind})")
            raise UsageError(msg, key="--drive")
        return
    if kind != "pid":
        msg = (f"the compensators act inside a feedback loop, and a replayed command has "
               f"none (rig kind {rig.kind})")
        raise RigError(msg, key="controller.kind", source=rig.source)
    if drive is None:
        msg = ("a pid axis/rotary rig is compared on a reference: give --drive LOG "
               f"[--map MAP] (rig kind {rig.kind})")
        raise UsageError(msg, key="--drive")
    if drive.x_ref is None:
        msg = ("the pid loop follows the drive log's reference: map x_ref in the mapping "
               f"file (rig kind {rig.kind})")
        raise InputError(msg, source=drive.source)
    check_driven(drive, "the compensators act through the drive")


def _plant_performance(sim: PlantSimulation | None, rig: Rig, *, name: str,
                       config: EvalConfig, settings: dict[str, Any],
                       label: str) -> Indices:
    """The indices of a driven run (module notes) over its last ``config.window``."""
    units = index_units(rig)
    stable = sim is not None and bool(
        all(np.all(np.isfinite(a)) for a in (sim.x_true, sim.v_true, sim.u)))
    if stable and sim is not None and sim.x_ref is not None:
        # the loop lost its reference: off it by more than the reference's own span (the
        # seed-gain LuGre observer on EMPS ended 21 m off a 0.2 m reference, finite)
        span = float(np.ptp(sim.x_ref))
        stable = span <= 0 or float(np.max(np.abs(sim.x_ref - sim.x_true))) <= span
    if not stable or sim is None or sim.x_ref is None:
        return Indices(name=name, angle_iae=None, angle_var=None, position_iae=None,
                       position_var=None, control_norm=None, stable=False,
                       settings=settings, label=label, units=units)
    T = rig.controller.sample_time
    sel = _scored(sim.t, T, config.window)
    e = sim.x_ref[sel] - sim.x[sel]
    e = np.rad2deg(e) if rig.mechanics.kind == "rotary" else e * 1e3
    u = sim.u[sel]
    return Indices(name=name, angle_iae=None, angle_var=None,
                   position_iae=float(np.sum(np.abs(e)) * T), position_var=float(np.var(e)),
                   control_norm=float(np.sqrt(np.sum(u * u))), stable=True,
                   settings=settings, label=label, units=units)


def performance(res: SimulationResult, *, name: str = "", config: EvalConfig = EvalConfig(),
                settings: Mapping[str, Any] | None = None, label: str = "") -> Indices:
    """Score a closed-loop run by the seed's indices over its last ``config.window``.

    Parameters
    ----------
    res : SimulationResult
        A closed-loop run at least ``config.window`` long.
    name : str
        Compensator name for the row.
    config : EvalConfig
        Window and stability limits.
    settings : mapping, optional
        Compensator settings to carry in the row.
    label : str
        Row label (sweep value, robustness case).

    Returns
    -------
    Indices
    """
    T = res.rig.controller.sample_time
    states = (res.x_true, res.theta_true, res.v_true, res.omega_true, res.u_c, res.u_f)
    stable = bool(all(np.all(np.isfinite(s)) for s in states)
                  and np.max(np.abs(res.theta_true)) < config.theta_limit
                  and np.max(np.abs(res.x_true)) < config.x_limit)
    extra = dict(settings or {})
    if not stable:
        return Indices(name=name, angle_iae=None, angle_var=None, position_iae=None,
                       position_var=None, control_norm=None, stable=False, settings=extra,
                       label=label)
    sel = _scored(res.t, T, config.window)
    th_deg = np.rad2deg(res.theta[sel])
    x_mm = res.x[sel] * 1e3
    i = (res.u_c[sel] + res.u_f[sel]) / res.rig.mechanics.beta
    lim = res.rig.controller.current_limit
    if lim > 0:
        i = np.clip(i, -lim, lim)
    return Indices(
        angle_iae=float(np.sum(np.abs(th_deg)) * T), angle_var=float(np.var(th_deg)),
        position_iae=float(np.sum(np.abs(x_mm)) * T), position_var=float(np.var(x_mm)),
        control_norm=float(np.sqrt(np.sum(i * i))), name=name, stable=True, settings=extra,
        label=label)


def run(rig: Rig, name: str, model: FrictionParams | None = None, *,
        options: Mapping[str, Any] | None = None, config: EvalConfig = EvalConfig(),
        label: str = "", drive: Recording | None = None) -> Run:
    """Simulate `rig` with compensator `name` built from `model` and score it.

    A rig under state feedback (a cart) runs from the seed's lean for ``config.duration``;
    a plain axis or rotary joint under ``pid`` follows the reference of `drive` (module
    notes).

    Parameters
    ----------
    rig : Rig
        The plant (its ``friction`` is the truth).
    name : str
        A key of :data:`fricq.compensate.COMPENSATORS`.
    model : FrictionParams, optional
        What the compensator believes; default ``rig.friction`` (perfect knowledge).
    options : mapping, optional
        The compensator's keyword options.
    config : EvalConfig
        Run length, window, limits.
    label : str
        Row label.
    drive : Recording, optional
        The reference log of a ``pid`` axis or rotary rig (its ``x_ref``; the run starts
        from its measured initial state and lasts the log).

    Returns
    -------
    Run

    Raises
    ------
    UsageError
        A ``pid`` rig without `drive`, a rig under state feedback with one, a bad config
        (a window longer than the drive log).
    RigError
        A rig with a ``none`` controller.
    InputError
        A drive log without ``x_ref``.
    """
    config.check()
    _check_drive(rig, drive)
    comp = make_compensator(name, rig.friction if model is None else model, rig.mechanics,
                            options)
    if drive is not None:
        if config.window is not None and config.window > drive.duration:
            msg = (f"window ({config.window:g} s) longer than the drive log "
                   f"({drive.duration:g} s)")
            raise UsageError(msg, key="window")
        try:
            sim: PlantSimulation | None = simulate_recording(rig, drive, n_sub=config.n_sub,
                                                             compensator=comp)
        except MethodError:  # the loop diverged: an unstable run, as for the cart
            sim = None
        return Run(_plant_performance(sim, rig, name=name, config=config,
                                      settings=comp.settings, label=label), sim)
    res = simulate(rig, duration=config.duration, seed=config.seed, n_sub=config.n_sub,
                   compensator=comp)
    return Run(performance(res, name=name, config=config, settings=comp.settings,
                           label=label), res)


@dataclass(frozen=True, slots=True, eq=False)
class Comparison:
    """Every compensator on one rig (seed Table 4.4).

    Attributes
    ----------
    results : tuple of Indices
        One row per compensator, ``none`` first.
    runs : dict of str to SimulationResult, PlantSimulation or None
        The simulations, for the figures (None: a driven run that diverged).
    config : EvalConfig
        How they were run.
    """

    results: tuple[Indices, ...]
    runs: dict[str, SimulationResult | PlantSimulation | None]
    config: EvalConfig

    def to_dict(self) -> dict[str, Any]:
        """The JSON contract of ``fricq compensate --compare``."""
        return {"results": [r.to_dict() for r in self.results],
                "config": asdict(self.config)}


def compare(rig: Rig, model: FrictionParams | None = None, *,
            names: Sequence[str] | None = None, options: Options | None = None,
            config: EvalConfig = EvalConfig(), drive: Recording | None = None) -> Comparison:
    """Run every compensator (and none) on `rig` and score each.

    Parameters
    ----------
    rig : Rig
        The plant, with its true friction.
    model : FrictionParams, optional
        The compensators' model; default ``rig.friction`` (perfect knowledge).
    names : sequence of str, optional
        Compensators to run (default: all of :data:`~fricq.compensate.COMPENSATORS`).
    options : mapping of name to mapping, optional
        Per-compensator keyword options, e.g. ``{"lugre": {"k": 0.1}}``.
    config : EvalConfig
        Run length, window, limits.
    drive : Recording, optional
        The reference log of a ``pid`` axis or rotary rig (:func:`run`).

    Returns
    -------
    Comparison
    """
    options = options or {}
    _check_drive(rig, drive)
    runs = [run(rig, n, model, options=options.get(n), config=config, drive=drive)
            for n in (names or list(COMPENSATORS))]
    return Comparison(results=tuple(r.indices for r in runs),
                      runs={r.indices.name: r.result for r in runs}, config=config)


@dataclass(frozen=True, slots=True)
class _Task:
    """One run for a worker process (everything picklable)."""

    rig: Rig
    name: str
    model: FrictionParams | None
    options: dict[str, Any]
    config: EvalConfig
    label: str = ""
    drive: Recording | None = None


def _evaluate(task: _Task) -> Indices:
    return run(task.rig, task.name, task.model, options=task.options, config=task.config,
               label=task.label, drive=task.drive).indices


def _map(fn: Callable[[Any], Any], tasks: Sequence[Any], jobs: int) -> list[Any]:
    """``[fn(t) for t in tasks]`` over `jobs` worker processes (the simulator kernel holds
    the GIL); the pool policy is :mod:`fricq.parallel`'s."""
    return map_jobs(fn, tasks, jobs=check_jobs(jobs, key="jobs"))


@dataclass(frozen=True, slots=True)
class SweepResult:
    """A parameter study of one compensator (seed Tables 4.1-4.3).

    Attributes
    ----------
    name : str
        Compensator.
    parameters : tuple of str
        The swept options, in grid order.
    values : tuple of tuple
        Each row's option values, same order as `rows`.
    rows : tuple of Indices
        One per grid point; ``stable`` False marks a diverged loop.
    """

    name: str
    parameters: tuple[str, ...]
    values: tuple[tuple[Any, ...], ...]
    rows: tuple[Indices, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"name": self.name, "parameters": list(self.parameters),
                "rows": [{**dict(zip(self.parameters, v, strict=True)), **r.to_dict()}
                         for v, r in zip(self.values, self.rows, strict=True)]}


def sweep(rig: Rig, name: str, grid: Mapping[str, Sequence[Any]],
          model: FrictionParams | None = None, *, options: Mapping[str, Any] | None = None,
          config: EvalConfig = EvalConfig(), jobs: int = 2,
          drive: Recording | None = None) -> SweepResult:
    """Score compensator `name` at every point of the Cartesian `grid` of its options.

    Parameters
    ----------
    rig : Rig
        The plant.
    name : str
        Compensator.
    grid : mapping of option name to sequence of values
        E.g. ``{"sigma0": [100, 300, 500]}``; several keys form their product.
    model : FrictionParams, optional
        The compensator's model (default the rig's friction).
    options : mapping, optional
        Fixed options for every point (e.g. ``{"k": 0.1}``).
    config : EvalConfig
        Run length, window, limits.
    jobs : int
        Worker processes for the runs (:func:`fricq.parallel.map_jobs`).
    drive : Recording, optional
        The reference log of a ``pid`` axis or rotary rig (:func:`run`).

    Returns
    -------
    SweepResult

    Raises
    ------
    UsageError
        On an empty grid, an unknown option, or a bad value (checked before any run).
    """
    if not grid or any(len(v) == 0 for v in grid.values()):
        msg = "needs at least one option with at least one value"
        raise UsageError(msg, key="sweep")
    _check_drive(rig, drive)
    keys = tuple(grid)
    points = list(itertools.product(*(grid[k] for k in keys)))
    tasks = []
    for point in points:
        opts = {**dict(options or {}), **dict(zip(keys, point, strict=True))}
        make_compensator(name, rig.friction if model is None else model, rig.mechanics, opts)
        label = ", ".join(f"{k}={v}" for k, v in zip(keys, point, strict=True))
        tasks.append(_Task(rig, name, model, opts, config.check(), label, drive))
    rows = _map(_evaluate, tasks, jobs)
    return SweepResult(name=name, parameters=keys, values=tuple(points), rows=tuple(rows))


@dataclass(frozen=True, slots=True)
class RobustnessResult:
    """Compensators whose model is off by +-20 % on Fc and Fs (beyond the seed).

    Attributes
    ----------
    rows : tuple of Indices
        One per compensator and case of :data:`ROBUSTNESS_CASES` (``label`` = the case),
        plus ``none`` once.
    """

    rows: tuple[Indices, ...]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"cases": {k: {"Fc": v[0], "Fs": v[1]} for k, v in ROBUSTNESS_CASES.items()},
                "rows": [r.to_dict() for r in self.rows]}


def robustness(rig: Rig, model: FrictionParams | None = None, *,
               names: Sequence[str] | None = None, options: Options | None = None,
               cases: Mapping[str, tuple[float, float]] = ROBUSTNESS_CASES,
               config: EvalConfig = EvalConfig(), jobs: int = 2,
               drive: Recording | None = None) -> RobustnessResult:
    """Score each compensator with its model's ``Fc±`` and ``Fs±`` scaled per case.

    Parameters
    ----------
    rig : Rig
        The plant (its true friction is never scaled).
    model : FrictionParams, optional
        The nominal model (default the rig's friction).
    names : sequence of str, optional
        Compensators (default every one but ``none``, which runs once as the reference).
    options : mapping of name to mapping, optional
        Per-compensator options.
    cases : mapping of label to (Fc factor, Fs factor)
        The model errors.
    config : EvalConfig
        Run length, window, limits.
    jobs : int
        Worker processes for the runs (:func:`fricq.parallel.map_jobs`).
    drive : Recording, optional
        The reference log of a ``pid`` axis or rotary rig (:func:`run`).

    Returns
    -------
    RobustnessResult
    """
    _check_drive(rig, drive)
    nominal = rig.friction if model is None else model
    names = [n for n in (names or list(COMPENSATORS)) if n != "none"]
    options = options or {}
    tasks = [_Task(rig, "none", nominal, {}, config.check(), "reference", drive)]
    for name in names:
        for label, (fc, fs) in cases.items():
            off = nominal.scaled(Fc_pos=fc, Fc_neg=fc, Fs_pos=fs, Fs_neg=fs)
            tasks.append(_Task(rig, name, off, dict(options.get(name, {})), config, label,
                               drive))
    return RobustnessResult(rows=tuple(_map(_evaluate, tasks, jobs)))


@dataclass(frozen=True, slots=True)
class TuneResult:
    """One compensator's options optimised in simulation for one index (beyond the seed).

    Attributes
    ----------
    name : str
        Compensator.
    index : str
        The minimised index (a key of :data:`INDICES`).
    parameters : dict of str to float
        The optimum of the tuned options.
    bounds : dict of str to (float, float)
        The search box.
    best : Indices
        The indices at the optimum.
    start : Indices
        The indices at the untuned settings.
    n_evaluations : int
        Simulations run by the optimiser.
    """

    name: str
    index: str
    parameters: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    best: Indices
    start: Indices
    n_evaluations: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"name": self.name, "index": self.index, "parameters": self.parameters,
                "bounds": {k: list(v) for k, v in self.bounds.items()},
                "best": self.best.to_dict(), "start": self.start.to_dict(),
                "n_evaluations": self.n_evaluations}


@dataclass(frozen=True, slots=True)
class _Objective:
    """The index of one setting of the tuned options (picklable for the worker pool)."""

    rig: Rig
    name: str
    model: FrictionParams
    options: dict[str, Any]
    keys: tuple[str, ...]
    index: str
    config: EvalConfig
    drive: Recording | None = None

    def __call__(self, x: Iterable[float]) -> float:
        opts = {**self.options, **dict(zip(self.keys, map(float, x), strict=True))}
        ind = _evaluate(_Task(self.rig, self.name, self.model, opts, self.config,
                              drive=self.drive))
        # an unstable setting scores worse than any stable one, but stays finite for the
        # optimiser's population statistics
        return ind.value(self.index) if ind.stable else 1e12


def tune(rig: Rig, name: str, model: FrictionParams | None = None, *,
         index: str = "position_iae", bounds: Mapping[str, tuple[float, float]] | None = None,
         options: Mapping[str, Any] | None = None, maxiter: int = 10, popsize: int = 6,
         seed: int = 0, config: EvalConfig = EvalConfig(), jobs: int = 2,
         drive: Recording | None = None) -> TuneResult:
    """Minimise one index over a compensator's options by differential evolution.

    The indices of a stick-slip loop jump with the limit cycle's pattern, so a gradient or
    simplex method stalls on plateaus; a population search over a box does not need a
    smooth objective. The untuned setting seeds the population (when inside the box), so
    the result is never worse than the start.

    Parameters
    ----------
    rig : Rig
        The plant.
    name : str
        Compensator (not ``none``).
    model : FrictionParams, optional
        The compensator's model (default the rig's friction).
    index : str
        A key of :data:`INDICES`.
    bounds : mapping of option to (low, high), optional
        The search box, in the options' units; default the class's ``TUNABLE`` factors
        times the untuned settings.
    options : mapping, optional
        Fixed options.
    maxiter, popsize : int
        Generations, and population per tuned option (``scipy.optimize.differential_evolution``).
    seed : int
        Seed of the optimiser.
    config : EvalConfig
        Run length, window, limits.
    jobs : int
        Worker processes evaluating each generation (:mod:`fricq.parallel`).
    drive : Recording, optional
        The reference log of a ``pid`` axis or rotary rig (:func:`run`).

    Returns
    -------
    TuneResult

    Raises
    ------
    UsageError
        On an unknown index, compensator or option, an empty box, or an index the rig
        does not have (the angle on a driven axis or rotary joint).
    """
    if index not in INDICES:
        msg = f"unknown index {index!r} (known: {', '.join(INDICES)})"
        raise UsageError(msg, key="index")
    _check_drive(rig, drive)
    if index not in index_units(rig):
        msg = (f"no {index} on a rig without a rod (known: {', '.join(index_units(rig))}; "
               f"rig kind {rig.kind})")
        raise UsageError(msg, key="index")
    model = rig.friction if model is None else model
    options = dict(options or {})
    start = run(rig, name, model, options=options, config=config, drive=drive).indices
    if bounds is None:
        tunable = COMPENSATORS[name].TUNABLE
        bounds = {k: (lo * start.settings[k], hi * start.settings[k])
                  for k, (lo, hi) in tunable.items()}
    if not bounds or any(not lo < hi for lo, hi in bounds.values()):
        msg = f"{name} has nothing to tune in {dict(bounds)}"
        raise UsageError(msg, key="bounds")
    keys = tuple(bounds)
    make_compensator(name, model, rig.mechanics, {**options, **{k: bounds[k][0] for k in keys}})
    objective = _Objective(rig, name, model, options, keys, index, config, drive)
    x0 = [start.settings[k] for k in keys]
    inside = all(bounds[k][0] <= v <= bounds[k][1] for k, v in zip(keys, x0, strict=True))
    search = functools.partial(
        scipy.optimize.differential_evolution, objective, [bounds[k] for k in keys],
        maxiter=maxiter, popsize=popsize, seed=seed, polish=False, updating="deferred",
        x0=x0 if inside else None)
    if check_jobs(jobs, key="jobs") > 1 and not in_worker():
        with worker_pool(jobs) as pool:
            opt = search(workers=pool.map)
    else:
        opt = search(workers=1)
    best_opts = {**options, **dict(zip(keys, map(float, opt.x), strict=True))}
    best = run(rig, name, model, options=best_opts, config=config, drive=drive).indices
    return TuneResult(name=name, index=index,
                      parameters={k: float(v) for k, v in zip(keys, opt.x, strict=True)},
                      bounds={k: (float(lo), float(hi)) for k, (lo, hi) in bounds.items()},
                      best=best, start=start, n_evaluations=int(opt.nfev))

