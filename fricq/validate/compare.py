"""Re-create a recording in simulation with a friction model and compare the two.

Closed loop: the rig's state feedback ``u = -K X`` from the recording's initial state.
Open loop: the plant driven by the recorded current from the recording's initial state.
A plain axis or rotary joint with a ``pid`` controller is re-created in closed loop on the
logged reference ``x_ref``, one with ``none`` by replaying the logged command
(:func:`fricq.physics.plant.simulate_plant`); for these the k-step prediction error is
measured too (:func:`fricq.physics.plant.k_step_prediction`).
The simulation logs through the rig's sensor chain (quantised encoders), so both records
are measured alike. Seed Figs. 3.2, 3.7, 3.11 and 3.12 are this comparison.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import pandas as pd
from scipy.ndimage import uniform_filter1d

from fricq._typing import FloatArray
from fricq.errors import InputError, RigError
from fricq.identify.ramp import state_at
from fricq.io.recording import Recording, check_driven, check_recording
from fricq.physics.plant import k_step_prediction, simulate_recording
from fricq.physics.simulate import SimulationResult, simulate
from fricq.rig import FrictionParams, Rig
from fricq.validate.measures import (
    StickPhases,
    amplitude,
    fit_percent,
    oscillation_period,
    rmse,
    stick_phases,
)

__all__ = ["Pair", "ValidationResult", "ValidationTrajectory", "validate", "validate_models"]

Mode = Literal["auto", "closed", "open"]
#: Default horizon of the k-step prediction error [s].
K_STEP_S = 0.05
_MODES = ("auto", "closed", "open")


@dataclass(frozen=True, slots=True)
class Pair:
    """One measure of the recording and of its simulation.

    Attributes
    ----------
    real, sim : float or None
        The measure on the recording and on the simulation (unit of the measure); None
        where it does not exist (no period, no stick phase on that side).
    """

    real: float | None
    sim: float | None

    @property
    def error(self) -> float | None:
        """``sim - real``, or None when either is missing."""
        if self.real is None or self.sim is None:
            return None
        return self.sim - self.real

    def to_dict(self) -> dict[str, float | None]:
        """``{"real": ..., "sim": ...}``."""
        return {"real": self.real, "sim": self.sim}


@dataclass(frozen=True, slots=True, eq=False)
class ValidationTrajectory:
    """The recording and its simulation on the recording's time stamps.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time [s].
    i, x : ndarray, shape (n,)
        Recorded current [A] and position [m].
    theta : ndarray, shape (n,) or None
        Recorded rod angle [rad], unwrapped; None on a plain axis.
    i_sim, x_sim : ndarray, shape (n,)
        Simulated current [A] (the driving current in open loop) and measured position [m].
    theta_sim : ndarray, shape (n,) or None
        Simulated measured rod angle [rad], unwrapped onto the recording's branch.
    """

    t: FloatArray
    i: FloatArray
    x: FloatArray
    theta: FloatArray | None
    i_sim: FloatArray
    x_sim: FloatArray
    theta_sim: FloatArray | None

    def smoothed_currents(self, window_s: float = 0.05) -> tuple[FloatArray, FloatArray]:
        """``(i, i_sim)`` [A] averaged over a centred `window_s` [s] for the (i, x) loop.

        A quantised rod angle through the velocity observer makes the command chatter at
        the controller rate; the average shows the loop's shape (the seed drew its loops
        from low-passed data as well). Both records get the same filter.
        """
        dt = float(np.median(np.diff(self.t)))
        n = max(1, int(round(window_s / dt))) | 1
        return (np.asarray(uniform_filter1d(self.i, n, mode="nearest"), dtype=np.float64),
                np.asarray(uniform_filter1d(self.i_sim, n, mode="nearest"), dtype=np.float64))

    def to_frame(self) -> pd.DataFrame:
        """The columns as a DataFrame (``t, i, x, [theta,] i_sim, x_sim[, theta_sim]``)."""
        cols = {"t": self.t, "i": self.i, "x": self.x, "theta": self.theta,
                "i_sim": self.i_sim, "x_sim": self.x_sim, "theta_sim": self.theta_sim}
        return pd.DataFrame({k: v for k, v in cols.items() if v is not None})


@dataclass(frozen=True, slots=True, eq=False)
class ValidationResult:
    """A friction model's simulation of a recording, compared with it.

    Attributes
    ----------
    source : str
        The recording.
    model : str
        Name of the friction model (``ellipse``, ``karnopp_ls``, ``ramp``, a file, ...).
    friction : FrictionParams
        The model simulated.
    mode : {"closed", "open"}
        How the recording was re-created.
    fit_x_pct : float
        ``100 (1 - NRMSE)`` of the cart position [%]; phase-sensitive (see module notes).
    fit_theta_pct : float or None
        The same for the rod angle [%]; None on a plain axis.
    amplitude_x : Pair
        Half the 1-99 percentile spread of the position [m].
    period_s : Pair
        Oscillation period of the position [s] (None without two periods).
    stick_low_x, stick_high_x : Pair
        Mean stick position in the lowest / highest third of the range [m] (the limit
        cycle's two stuck sides; for ramp tests, the ends of the travel).
    stick_fraction : Pair
        Share of the time the cart stands still [-].
    trajectory : ValidationTrajectory
        Both records, for the figures.
    warnings : tuple of str
        Conditions that make the comparison less telling.
    rmse_x : float or None
        Root mean square position error of the simulation [m or rad].
    kstep_rmse_x : float or None
        RMS error of the k-step position predictions from measured states, driven by the
        logged command [m or rad] (plain axes and rotary joints); None for a cart.
    kstep_s : float or None
        The prediction horizon [s] (k samples of the recording).
    """

    source: str
    model: str
    friction: FrictionParams
    mode: str
    fit_x_pct: float
    fit_theta_pct: float | None
    amplitude_x: Pair
    period_s: Pair
    stick_low_x: Pair
    stick_high_x: Pair
    stick_fraction: Pair
    trajectory: ValidationTrajectory = field(repr=False)
    warnings: tuple[str, ...] = ()
    rmse_x: float | None = None
    kstep_rmse_x: float | None = None
    kstep_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready measures (no trajectories); the stable contract of validation."""
        return {
            "source": self.source, "model": self.model, "mode": self.mode,
            "friction": self.friction.to_dict(),
            "fit_x_pct": self.fit_x_pct, "fit_theta_pct": self.fit_theta_pct,
            "amplitude_x": self.amplitude_x.to_dict(), "period_s": self.period_s.to_dict(),
            "stick_low_x": self.stick_low_x.to_dict(),
            "stick_high_x": self.stick_high_x.to_dict(),
            "stick_fraction": self.stick_fraction.to_dict(),
            "rmse_x": self.rmse_x, "kstep_rmse_x": self.kstep_rmse_x,
            "kstep_s": self.kstep_s,
            "warnings": list(self.warnings),
        }


def _mode(rec: Recording, rig: Rig, mode: str) -> str:
    if mode not in _MODES:
        msg = f"unknown mode {mode!r} (known: {', '.join(_MODES)})"
        raise RigError(msg, key="mode")
    if not rig.is_seed_kind or rig.controller.kind == "none":
        # the rig's own controller decides: pid on the logged reference, or the replay
        return "closed" if rig.controller.kind == "pid" and mode != "open" else "open"
    if mode != "auto":
        return mode
    # a balancing log keeps the rod up; a ramp (or any open-loop) log lets it hang
    if rig.mechanics.has_rod and rec.theta is not None:
        upright = float(np.mean(np.abs(rec.theta) < 0.5 * np.pi))
        return "closed" if upright > 0.5 else "open"
    return "open"


def _simulate(rec: Recording, rig: Rig, mode: str, n_sub: int, seed: int) -> SimulationResult:
    x0 = state_at(rec, float(rec.t[0]))
    if rec.xdot is not None:
        x0 = (x0[0], x0[1], float(rec.xdot[0]), x0[3])
    if rec.thetadot is not None:
        x0 = (x0[0], x0[1], x0[2], float(rec.thetadot[0]))
    T = rig.controller.sample_time
    n = int(round(rec.duration / T)) + 1
    if mode == "closed":
        check_driven(rec, "the cart's state feedback is simulated driven throughout")
        return simulate(rig, duration=n * T, mode="closed", x0=x0, seed=seed, n_sub=n_sub)
    # the current read linearly onto the ticks (see fricq.identify.ramp: a log slower than
    # the controller would otherwise hold each sample for several ticks); a current drive
    # switched off applies none
    ticks = rec.t[0] + np.arange(n) * T
    i = rec.i if rec.enable is None else np.where(rec.enable, rec.i, 0.0)
    return simulate(rig, duration=n * T, mode="open", x0=x0, seed=seed, n_sub=n_sub,
                    i_open=(ticks, np.interp(ticks, rec.t, i)))


def _plant_trajectory(rec: Recording, rig: Rig, mode: str, n_sub: int
                      ) -> ValidationTrajectory:
    if mode == "open":
        rig = replace(rig, controller=replace(rig.controller, kind="none"))
    sim = simulate_recording(rig, rec, n_sub=n_sub)
    return ValidationTrajectory(rec.t, rec.i, rec.x, None, np.interp(rec.t, sim.t, sim.u),
                                np.interp(rec.t, sim.t, sim.x), None)


def _trajectory(rec: Recording, sim: SimulationResult) -> ValidationTrajectory:
    ts = float(rec.t[0]) + (sim.t - sim.t[0])
    x_sim = np.interp(rec.t, ts, sim.x)
    i_sim = np.interp(rec.t, ts, sim.i)
    if rec.theta is None:
        return ValidationTrajectory(rec.t, rec.i, rec.x, None, i_sim, x_sim, None)
    theta = np.unwrap(rec.theta)
    th_sim = np.interp(rec.t, ts, np.unwrap(sim.theta))
    th_sim += 2 * np.pi * np.round((theta[0] - th_sim[0]) / (2 * np.pi))
    return ValidationTrajectory(rec.t, rec.i, rec.x, theta, i_sim, x_sim, th_sim)


def _stick_pairs(real: StickPhases, sim: StickPhases) -> tuple[Pair, Pair, Pair]:
    return (Pair(real.low, sim.low), Pair(real.high, sim.high),
            Pair(real.fraction, sim.fraction))


def validate(
    rec: Recording,
    rig: Rig,
    friction: FrictionParams,
    *,
    mode: Mode = "auto",
    name: str = "model",
    min_stick_s: float = 0.05,
    n_sub: int = 8,
    seed: int = 0,
    kstep_s: float = K_STEP_S,
) -> ValidationResult:
    """Simulate `rec`'s conditions with `friction` and compare with the recording.

    Parameters
    ----------
    rec : Recording
        The recording to re-create.
    rig : Rig
        Mechanics, sensors and controller of the rig that wrote it (its friction is
        replaced by `friction`).
    friction : FrictionParams
        The model under test.
    mode : {"auto", "closed", "open"}
        ``closed``: state feedback with the rig's ``K`` from the recording's initial state;
        ``open``: the recorded current drives the plant. ``auto``: closed when the rig has
        a rod and the recording holds it upright most of the time, otherwise open (a
        plain-axis log is taken as open loop).
    name : str
        The model's name in the result.
    min_stick_s : float
        Shortest stick phase [s].
    n_sub : int
        Integration sub-steps per controller period.
    seed : int
        Seed of the simulated current noise.
    kstep_s : float
        Horizon of the k-step prediction error [s] (plain axes and rotary joints).

    Returns
    -------
    ValidationResult

    Raises
    ------
    InputError
        If the recording is unusable or has a constant position.
    RigError
        If `mode` is unknown.
    """
    check_recording(rec, min_samples=10)
    used = _mode(rec, rig, mode)
    if np.ptp(rec.x) == 0:
        msg = "the axis never moves in this recording: nothing to compare"
        raise InputError(msg, source=rec.source)
    plant = not rig.is_seed_kind or rig.controller.kind != "state_feedback"
    model_rig = rig.with_friction(friction)
    kstep = k_used = None
    if plant and rig.mechanics.kind != "cart":
        traj = _plant_trajectory(rec, model_rig, used, n_sub)
        k = max(1, int(round(kstep_s / rec.sample_time)))
        if k < rec.n_samples:
            meas, pred = k_step_prediction(model_rig, rec, k, n_sub=n_sub)
            kstep, k_used = rmse(meas, pred), k * rec.sample_time
    else:
        traj = _trajectory(rec, _simulate(rec, model_rig, used, n_sub, seed))
    res = rig.sensors.x_resolution
    x_tol = 2.0 * res if res > 0 else 2e-5
    sticks = [stick_phases(rec.t, x, x_tol=x_tol, min_stick_s=min_stick_s)
              for x in (traj.x, traj.x_sim)]
    low, high, frac = _stick_pairs(*sticks)
    warnings = []
    if used == "open" and rec.theta is not None and np.mean(np.abs(rec.theta) < 0.5 * np.pi
                                                             ) > 0.5:
        warnings.append("open loop with the rod upright: the simulated rod falls, compare "
                        "in closed loop")
    fit_th = None
    if traj.theta is not None and traj.theta_sim is not None and np.ptp(traj.theta) > 0:
        fit_th = fit_percent(traj.theta, traj.theta_sim)
    return ValidationResult(
        source=rec.source, model=name, friction=friction, mode=used,
        fit_x_pct=fit_percent(traj.x, traj.x_sim), fit_theta_pct=fit_th,
        amplitude_x=Pair(amplitude(traj.x), amplitude(traj.x_sim)),
        period_s=Pair(oscillation_period(rec.t, traj.x), oscillation_period(rec.t, traj.x_sim)),
        stick_low_x=low, stick_high_x=high, stick_fraction=frac, trajectory=traj,
        warnings=tuple(warnings), rmse_x=rmse(traj.x, traj.x_sim), kstep_rmse_x=kstep,
        kstep_s=k_used,
    )


def validate_models(
    rec: Recording, rig: Rig, models: Mapping[str, FrictionParams], *, mode: Mode = "auto",
    min_stick_s: float = 0.05,
) -> tuple[ValidationResult, ...]:
    """:func:`validate` for each named model, in order (seed Fig. 3.12: one recording,
    several models).

    Parameters
    ----------
    rec : Recording
        The recording to re-create.
    rig : Rig
        The rig that wrote it.
    models : mapping of str to FrictionParams
        Name to model, e.g. from :func:`fricq.validate.load_models`.
    mode : {"auto", "closed", "open"}
        As in :func:`validate`.
    min_stick_s : float
        Shortest stick phase [s].

    Returns
    -------
    tuple of ValidationResult
        One per model, in the order of `models`.
    """
    return tuple(validate(rec, rig, f, mode=mode, name=k, min_stick_s=min_stick_s)
                 for k, f in models.items())
