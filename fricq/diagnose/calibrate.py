"""Calibrate the diagnosis on the recording itself (issue 13).

Two things are read off the log before any statistics:

* :func:`infer_sensor_chain` -- what the log tells about its own sensor chain: the log
  period against the controller period (a log decimated from the control loop holds one
  command of several), the encoder steps, the velocity observer when velocities are logged
  (order and bandwidth fitted from x to xdot), the current noise. Values the rig file
  states win; the inferred ones are reported next to them.
* :func:`block_bootstrap` -- a null that needs no faithful plant: moving blocks of the
  accepted model's own weak-form residual, put back on its fitted part. It is used when
  the parametric replicates of the replicate plant do not resemble the recording
  (:func:`resemblance`), or when the replicate plant cannot hold the chain at all.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from fricq._typing import FloatArray
from fricq.io.recording import Recording
from fricq.rig import Rig

__all__ = ["SensorChain", "block_bootstrap", "control_law", "infer_sensor_chain",
           "resemblance"]

#: Relative residual below which an observer model reproduces the logged velocity
#: exactly (the log's own rounding): the observer runs at the log rate.
EXACT_REL = 1e-3
#: The control law "explains" the logged command when the remainder is this small [-].
LAW_REL = 0.2
LAW_SOURCE = "log (control law of the logged state)"


@dataclass(frozen=True, slots=True)
class SensorChain:
    """The sensor chain as the diagnosis uses it, with where each value came from.

    Attributes
    ----------
    log_period_s, control_period_s : float
        Median log interval and controller period [s].
    decimation : float
        ``log_period_s / control_period_s`` (1: the log holds every command).
    x_step_m, theta_step_rad : float
        Encoder steps [m], [rad].
    x_step_log_m, theta_step_log_rad : float
        The steps read off the log [m], [rad] (0: none seen).
    observer : dict or None
        Fitted velocity observer ``{order, bandwidth_hz, zeta, rel_residual,
        runs_at_log_rate}`` when the log carries xdot; None otherwise.
    current_noise_a : float
        Current noise standard deviation [A].
    command_from_law : bool
        The logged current is the control law of the logged state plus noise, so the
        diagnosis uses the law (the noise-free command) instead (white current noise in
        a multiple-shooting push looks like a gain for any low-pass: a lag).
    sources : dict
        Per value: ``"rig"`` (stated in the rig file), ``"log"`` (inferred) or
        ``"assumed"`` (neither).
    notes : tuple of str
        What the inference could not settle.
    """

    log_period_s: float
    control_period_s: float
    decimation: float
    x_step_m: float
    theta_step_rad: float
    x_step_log_m: float
    theta_step_log_rad: float
    observer: dict[str, Any] | None
    current_noise_a: float
    command_from_law: bool
    sources: dict[str, str]
    notes: tuple[str, ...] = ()

    @property
    def hold_weight(self) -> float:
        """Weight of the previous sample in the weak form's current [-].

        The logged command holds for one *controller* period, so it is centred half a
        controller period after its sample: ``0.5 control / log period``.
        """
        return 0.5 * min(1.0, self.control_period_s / self.log_period_s)

    def to_dict(self) -> dict[str, Any]:
        """The ``sensor_chain`` block of the JSON."""
        out = asdict(self)
        out["notes"] = list(self.notes)
        out["hold_weight"] = round(self.hold_weight, 4)
        return {k: (round(v, 9) if isinstance(v, float) else v) for k, v in out.items()}


def _step(values: FloatArray) -> float:
    """The quantum of a quantised signal: its smallest steps, refined on the steps near it."""
    d = np.abs(np.diff(values))
    d = d[d > 1e-12]
    if d.size < 20:
        return 0.0
    q0 = float(np.percentile(d, 1))
    near = d[(d > 0.5 * q0) & (d < 1.5 * q0)]
    q = float(np.median(near)) if near.size else q0
    # a quantised signal moves in whole steps: most steps are near-integer multiples
    ratio = d[d < 20 * q] / q
    whole = np.mean(np.abs(ratio - np.round(ratio)) < 0.1) if ratio.size else 0.0
    return q if whole > 0.8 else 0.0


def _fit_observer(x: FloatArray, xdot: FloatArray, dt: float) -> dict[str, Any] | None:
    """Fit ``xdot_k = sum a_j xdot_{k-j} + sum b_j x_{k-j}`` of order 1 and 2 at the log rate.

    The order is the lower one unless the second halves the residual; the bandwidth and
    damping come from the poles, ``s = ln(z) / dt``.
    """
    n = x.size
    if n < 200 or not np.all(np.isfinite(xdot)):
        return None
    scale = float(np.std(xdot))
    if scale <= 0:
        return None
    fits = {}
    for order in (1, 2):
        k = np.arange(order, n)
        cols = [xdot[k - j] for j in range(1, order + 1)] + [x[k - j] for j in range(order + 1)]
        A = np.column_stack(cols)
        coef, *_ = np.linalg.lstsq(A, xdot[k], rcond=None)
        rel = float(np.std(xdot[k] - A @ coef) / scale)
        fits[order] = (coef[:order], rel)
    order = 2 if fits[2][1] < 0.5 * fits[1][1] and fits[1][1] > EXACT_REL else 1
    a, rel = fits[order]
    poles = np.roots(np.concatenate([[1.0], -a]))
    s = np.log(poles.astype(complex)) / dt
    s_dom = s[np.argmin(np.abs(s))]
    wn = float(np.abs(s_dom))
    zeta = float(-s_dom.real / wn) if wn > 0 else 0.0
    return {"order": order, "bandwidth_hz": round(wn / (2 * np.pi), 3),
            "zeta": round(zeta, 3) if order == 2 else None, "rel_residual": round(rel, 6),
            "runs_at_log_rate": bool(rel < EXACT_REL)}


def control_law(rec: Recording, rig: Rig) -> FloatArray | None:
    """The command ``-K X / beta`` of the logged state, limited (None without velocities).

    Only a cart under state feedback: the diagnosis of a one-coordinate rig keeps the
    logged command (None here). Its law would need what the log lacks (EMPS's dSPACE
    velocity filter), and where it is known (BAM's firmware P loop) the log holds the
    applied PWM itself; a record with a concealed effect (``u' = u - F_e / beta``,
    ``benchmarks/diagnose/planted.py``) would lose the effect to the law.
    """
    if rig.controller.kind != "state_feedback":
        return None
    if rec.xdot is None or rec.thetadot is None or rec.theta is None:
        return None
    K = np.asarray(rig.controller.K, dtype=float)
    law = -(K[0] * rec.x + K[1] * rec.theta + K[2] * rec.xdot
            + K[3] * rec.thetadot) / rig.mechanics.beta
    lim = rig.controller.current_limit
    return np.clip(law, -lim, lim) if lim else law


def _current_noise(rec: Recording, rig: Rig) -> tuple[float, str]:
    """Noise on the logged current [A] and how it was read.

    With velocities in the log the command is the control law of the logged state, so the
    remainder is the noise; otherwise the second difference bounds it from above (it holds
    the command's own chatter too).
    """
    i = np.asarray(rec.i, dtype=float)
    law = control_law(rec, rig)
    if law is not None:
        r = i - law
        lim = rig.controller.current_limit
        keep = np.abs(i) < 0.999 * lim if lim else np.ones(i.size, dtype=bool)
        mad = float(np.median(np.abs(r[keep] - np.median(r[keep]))))
        # the law holds only if it explains the command: otherwise K or the state differ
        if np.std(r[keep]) < LAW_REL * np.std(i[keep]):
            return 1.4826 * mad, LAW_SOURCE
    d2 = i[2:] - 2 * i[1:-1] + i[:-2]
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / np.sqrt(6.0), "log (second differences, an upper bound)"


def infer_sensor_chain(rec: Recording, rig: Rig, given: Collection[str] | None = None
                       ) -> SensorChain:
    """What the log tells about its sensor chain; values stated in the rig file win.

    Parameters
    ----------
    rec : Recording
        The log.
    rig : Rig
        The rig as loaded (defaults filled in).
    given : collection of str, optional
        ``"table.key"`` names the rig file states (e.g. ``"controller.sample_time"``).
        None: every rig value counts as stated (a rig built in code).
    """
    def stated(key: str) -> bool:
        return given is None or key in given

    dt = rec.sample_time
    sources: dict[str, str] = {}
    notes: list[str] = []
    qx_log = _step(rec.x)
    qth_log = _step(rec.theta) if rec.theta is not None else 0.0
    if stated("sensors.x_resolution") or qx_log == 0.0:
        qx, sources["x_step"] = rig.sensors.x_resolution, "rig" if stated(
            "sensors.x_resolution") else "assumed"
    else:
        qx, sources["x_step"] = qx_log, "log"
    if stated("sensors.theta_resolution") or qth_log == 0.0:
        qth, sources["theta_step"] = rig.sensors.theta_resolution, "rig" if stated(
            "sensors.theta_resolution") else "assumed"
    else:
        qth, sources["theta_step"] = qth_log, "log"
    for name, q_rig, q_log in (("x", rig.sensors.x_resolution, qx_log),
                               ("theta", rig.sensors.theta_resolution, qth_log)):
        if q_log and q_rig and stated(f"sensors.{name}_resolution") and \
                abs(q_log / q_rig - round(q_log / q_rig)) > 0.05:
            notes.append(f"the log's {name} steps ({q_log:.4g}) are not whole multiples of "
                         f"the rig file's resolution ({q_rig:.4g})")
    observer = None
    if rec.xdot is not None:
        observer = _fit_observer(np.asarray(rec.x), np.asarray(rec.xdot), dt)
        sources["observer"] = "log"
    if stated("controller.sample_time"):
        Tc, sources["control_period"] = rig.controller.sample_time, "rig"
    elif observer is not None and observer["runs_at_log_rate"]:
        Tc, sources["control_period"] = dt, "log"
    else:
        Tc, sources["control_period"] = dt, "assumed"
        if observer is not None:
            notes.append("the logged velocity is not an order-1/2 filter of the logged "
                         "position at the log rate: the log is likely decimated from a "
                         "faster control loop (factor unknown; state sample_time)")
        else:
            notes.append("control period not stated and no velocities logged: assumed to "
                         "equal the log period")
    if Tc > 1.01 * dt:
        notes.append(f"the control period ({Tc:.4g} s) is longer than the log period "
                     f"({dt:.4g} s)")
    noise, how = _current_noise(rec, rig)
    from_law = how == LAW_SOURCE
    if stated("sensors.current_noise"):
        noise, sources["current_noise"] = rig.sensors.current_noise, "rig"
    else:
        sources["current_noise"] = how
    return SensorChain(log_period_s=dt, control_period_s=Tc, decimation=dt / Tc,
                       x_step_m=qx, theta_step_rad=qth, x_step_log_m=qx_log,
                       theta_step_log_rad=qth_log, observer=observer,
                       current_noise_a=float(noise), command_from_law=from_law,
                       sources=sources, notes=tuple(notes))


# --- nulls -----------------------------------------------------------------------------

def block_bootstrap(resid: FloatArray, n_boot: int, block: int, seed: int) -> FloatArray:
    """Moving-block bootstrap of a residual sequence.

    Parameters
    ----------
    resid : ndarray, shape (n,)
        Residuals in time order.
    n_boot : int
        Replicates.
    block : int
        Block length [rows]; long enough to hold the residual's own correlation.
    seed : int
        Random seed.

    Returns
    -------
    ndarray, shape (n_boot, n)
        Resampled residuals, centred.
    """
    r = np.asarray(resid, dtype=float)
    n = r.size
    block = int(min(max(block, 1), n))
    rng = np.random.default_rng(seed)
    n_blocks = -(-n // block)
    out = np.empty((n_boot, n))
    for b in range(n_boot):
        starts = rng.integers(0, n - block + 1, n_blocks)
        out[b] = np.concatenate([r[s:s + block] for s in starts])[:n]
    return out - out.mean(axis=1, keepdims=True)


def resemblance(real: dict[str, float], reps: list[dict[str, float]]
                ) -> tuple[bool, dict[str, Any]]:
    """Do the replicates look like the recording under the baseline model?

    Each statistic of the recording (residual floor, low-frequency share of the residual
    spectrum, Ljung-Box Q) must lie within the replicates' range widened by half its
    width plus 3 SD; one outside is enough to say no.
    """
    detail: dict[str, Any] = {}
    ok = True
    if len(reps) < 2:
        return False, {"note": "fewer than 2 replicates"}
    for key, val in real.items():
        arr = np.array([r[key] for r in reps], dtype=float)
        lo, hi = float(arr.min()), float(arr.max())
        pad = 0.5 * (hi - lo) + 3.0 * float(np.std(arr, ddof=1))
        inside = bool(lo - pad <= val <= hi + pad)
        detail[key] = {"recording": round(float(val), 6),
                       "replicates": [round(lo, 6), round(hi, 6)], "inside": inside}
        ok = ok and inside
    return ok, detail
