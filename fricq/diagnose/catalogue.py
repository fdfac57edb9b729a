"""The catalogue of named physical effects a friction model can leave out (DIAGNOSE.md 2).

Each :class:`Effect` states the equation it enters, its parameters [SI] with their ranges,
and how it appears in the weak-form rows of :mod:`fricq.diagnose.residuals`: extra columns
(linear parameters, fitted by least squares) and/or a changed target (an input path
effect), both as functions of a nonlinear parameter profiled over a grid. Names and
parameters are a public contract.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from scipy.signal import lfilter

from fricq._typing import FloatArray
from fricq.diagnose.residuals import WeakData, per_piece
from fricq.diagnose.shooting import LAWS, LUGRE_SUBSTEPS
from fricq.physics.cartpole import rod_terms
from fricq.rig import Mechanics

__all__ = ["DDPHI", "EFFECTS", "SHOOTING", "Context", "Effect", "count_of"]

#: Effects profiled by multiple shooting instead of the weak form (DIAGNOSE.md 3.5).
SHOOTING = ("actuator_delay", "actuator_lag")
#: G1 of a delay or lag [log samples]: above the sub-sample timing the log cannot pin down
#: (the command's hold and an unstated current loop; on the independent plant a 0.3 ms
#: current loop was fitted as a 1-sample lag).
SHOOT_FLOOR = 1.49


@dataclass(frozen=True, slots=True, eq=False)
class Context:
    """What an effect needs besides the weak data: mechanics and the baseline friction.

    Attributes
    ----------
    mech : Mechanics
        Nominal mechanics.
    Fc : float
        Baseline mean Coulomb friction [N].
    current : ndarray, shape (n,)
        The current [A] after the accepted input-path effects.
    """

    mech: Mechanics
    Fc: float
    current: FloatArray


# an effect's model for one nonlinear value: (pointwise signals of its extra columns, in
# resisting-force form, each projected on phi -- or on phi'' for names in DDPHI --, and the
# new current or None)
Design = tuple[list[FloatArray], FloatArray | None]

#: Effects whose column is projected on phi'' (an inertia term).
DDPHI = ("payload_mass", "backlash")


@dataclass(frozen=True, slots=True, eq=False)
class Effect:
    """One catalogue entry.

    Attributes
    ----------
    name : str
        Public name.
    equation : {"cart", "rod"}
        The equation the term enters.
    parameters : tuple of str
        Public parameter names [SI].
    ranges : dict
        Plausible range per parameter.
    description, equation_text, signature, experiment : str
        Plain-language account for the report.
    grid : callable
        ``grid(wd, ctx) -> list`` of nonlinear values to profile (``[None]``: none).
    design : callable
        ``design(wd, ctx, nl) -> (columns, current)``.
    params : callable
        ``params(coef, nl, wd, ctx) -> dict`` of public parameters.
    size : callable
        ``size(params, wd, ctx) -> (effect size, floor, unit)`` for gate G1; the size must be
        at least the floor, and a non-physical sign returns a negative size.
    alternatives : tuple of str
        Effects exactly or nearly confounded with this one on closed-loop cart data.
    nests : tuple of str
        Effects that are this one's special case (backlash of width 0 is a payload mass):
        among equal candidates the nesting one is named when its extra part is
        identified (:func:`fricq.diagnose.pipeline._select`).
    detectable : bool
        False for entries in the catalogue that this version cannot fit (reported, never
        selected).
    refine : callable, optional
        ``refine(wd, ctx, nl) -> list`` of values near an interior grid value `nl` (each
        of the best few, :data:`fricq.diagnose.select.REFINE_TOP`) to profile after the
        grid, where the profile is narrower than the grid's spacing (a cogging pitch over
        many periods of travel); None: the grid only.
    """

    name: str
    equation: str
    parameters: tuple[str, ...]
    ranges: dict[str, tuple[float, float]]
    description: str
    equation_text: str
    signature: str
    experiment: str
    grid: Callable[[WeakData, Context], list[Any]]
    design: Callable[[WeakData, Context, Any], Design]
    params: Callable[[FloatArray, Any, WeakData, Context], dict[str, float]]
    size: Callable[[dict[str, float], WeakData, Context], tuple[float, float, str]]
    alternatives: tuple[str, ...] = ()
    detectable: bool = True
    nests: tuple[str, ...] = ()
    refine: Callable[[WeakData, Context, Any], list[Any]] | None = None


def _none(_wd: WeakData, _ctx: Context) -> list[Any]:
    return [None]


def _slide_x(wd: WeakData) -> FloatArray:
    idx = np.concatenate([np.arange(s, s + wd.width) for s in wd.starts[wd.slide][::5]])
    return wd.x[idx]


def _shift(i: FloatArray, n: int) -> FloatArray:
    return np.concatenate([np.full(n, i[0]), i[:-n]]) if n > 0 else i


def _first_order(i: FloatArray, tau: float, dt: float) -> FloatArray:
    """A first-order lag `tau` [s] of the held command `i` [A]: its mean over each hold.

    Sample ``k`` of the log is held over ``[t_k, t_k + dt)`` (the multiple-shooting
    predictor applies it there, the weak form reads it as that hold), so the lagged
    current of that interval is the exact mean of ``y' = (i_k - y) / tau`` over it,
    ``i_k + (y_k - i_k) tau (1 - a) / dt`` with ``y_{k+1} = a y_k + (1 - a) i_k``,
    ``a = exp(-dt / tau)``. The end value ``y_{k+1}`` (the former output) runs half a
    sample ahead of that mean, so a profile fitted the lag half a sample long: plant2's
    3 ms lag came out 4-5.5 ms on the light rig's 1 kHz log.
    """
    a = np.exp(-dt / tau)
    # y_k: the state at the start of each hold (steady at the first sample)
    y_end, _ = lfilter([1.0 - a], [1.0, -a], i, zi=[a * i[0]])
    y_start = np.concatenate([i[:1], y_end[:-1]])
    c = tau * (1.0 - a) / dt
    return np.asarray(i + (y_start - i) * c, dtype=np.float64)


def _floor_force(ctx: Context) -> float:
    # G1: 5 % of Fc in rms force, at least 0.05 N on the cart (DIAGNOSE.md 3.4); a rig
    # without rod (fricq.diagnose.rigs) may be a joint in N m whose whole friction is
    # below 0.05 N m (BAM: 0.03): 5 % of its own Fc there
    return max(0.05 if ctx.mech.has_rod else 0.0, 0.05 * ctx.Fc)


# --- friction effects -----------------------------------------------------------------

def _stribeck_design(wd: WeakData, _ctx: Context, vs: float) -> Design:
    # the speed from the shorter smoother (fricq.diagnose.residuals.SG_FAST_S)
    v = wd.v if wd.v_fast is None else wd.v_fast
    return [np.exp(-(v / vs) ** 2) * np.sign(v)], None


def _stribeck_grid(_wd: WeakData, _ctx: Context) -> list[Any]:
    # 6 % steps: delta_F and vs lie on a ridge (the rows sample the hump's tail, |v| >
    # v_min), where one 26 % step of the former 13-point grid moved delta_F by a factor
    # of ~2 (plant2 heavy rig: 45-51 % off at the neighbouring grid value)
    return list(np.geomspace(0.005, 0.08, 49))


def _patch(x: FloatArray, lo: float, hi: float) -> FloatArray:
    return ((x >= lo) & (x <= hi)).astype(float)


def _patch_grid(wd: WeakData, _ctx: Context) -> list[Any]:
    q = np.percentile(_slide_x(wd), np.linspace(3, 97, 15))
    return [(lo, hi) for a, lo in enumerate(q) for hi in q[a + 2:]]


def _patch_design(wd: WeakData, ctx: Context, nl: tuple[float, float]) -> Design:
    return [ctx.Fc * _patch(wd.x, *nl) * np.sign(wd.v)], None


#: Creep [counts] below which a contact counts as rigid in the presliding test: inside
#: the quantiser's dead band, so a record cannot tell it from no compliance.
RIGID_CREEP_SHARE = 0.5
#: Break-away forces [Fc] of the elasto-plastic law's profile (a nuisance, the baseline's
#: Fs the floor).
ANCHOR_BREAKAWAY = (1.0, 1.3, 1.7)


def _presliding_grid(wd: WeakData, ctx: Context) -> list[Any]:
    """``(law, sigma0, ratio)`` [-, N/m, -] to profile on stick segments (multiple
    shooting); ``ratio`` raises the break-away force to at least ``ratio Fc`` (the
    elasto-plastic law's spring breaks there; a narrow hump at zero speed is invisible to
    the baseline's Fs, read in slide: 1.0 Fc on plant 2's light rig for 1.36 Fc).

    Per contact law (:data:`fricq.diagnose.shooting.LAWS`): 26 stiffnesses whose creep
    Fc/sigma0 spans 50 counts to one (a factor 1.17 apart), then the *rigid* side, a creep
    of half a count down to the stiffest contact the predictor integrates stably (contact
    period >= 9 integration steps: ``sigma0 <= 0.5 M / h^2``), a factor <= 2 apart. The
    rigid side is the compliance test's reference (``select._presliding_profile``).
    """
    one = ctx.Fc / max(count_of(wd), 1e-12)  # creep of one count
    h = wd.dt / LUGRE_SUBSTEPS
    rigid = one / RIGID_CREEP_SHARE
    stiffest = max(0.5 * ctx.mech.M / h**2, 2.0 * rigid)
    n_rigid = int(np.ceil(np.log(stiffest / rigid) / np.log(2.0))) + 1
    s0 = np.concatenate([np.geomspace(one / 50.0, one, 26),
                         np.geomspace(rigid, stiffest, n_rigid)])
    return [(law, float(s), r) for law in LAWS
            for r in (ANCHOR_BREAKAWAY if law == "anchor" else (1.0,)) for s in s0]


def count_of(wd: WeakData) -> float:
    """The position encoder's count [m], read off the smallest steps of the record."""
    dx = np.abs(np.diff(wd.x))
    dx = dx[dx > 1e-12]
    return float(np.percentile(dx, 1)) if dx.size else 0.0


def _presliding_size(p: dict[str, float], wd: WeakData, ctx: Context
                     ) -> tuple[float, float, str]:
    # G1: the creep Fc/sigma0 must reach one encoder count (DIAGNOSE.md 2, "Pre-sliding");
    # the profile tests the stiffnesses that pass it against those that do not
    return ctx.Fc / p["sigma0"], count_of(wd), "m"


# --- forces along the rail --------------------------------------------------------------

def _spring_design(wd: WeakData, _ctx: Context, _nl: Any) -> Design:
    return [wd.x, np.ones_like(wd.x)], None


def _spring_params(c: FloatArray, _nl: Any, _wd: WeakData, _ctx: Context) -> dict[str, float]:
    k = float(c[0])
    return {"k": k, "x0": float(-c[1] / k) if k != 0 else 0.0}


def _spring_size(p: dict[str, float], wd: WeakData, _ctx: Context) -> tuple[float, float, str]:
    if p["k"] <= 0:
        return -1.0, 0.0, "N rms"
    x = _slide_x(wd)
    lo, hi = float(np.min(x)), float(np.max(x))
    if not lo - (hi - lo) <= p["x0"] <= hi + (hi - lo):
        # anchored far outside the travel, k (x - x0) is a constant force over the record,
        # which on cart data *is* the baseline's Coulomb asymmetry (DIAGNOSE.md B5): not
        # identified as a spring (G6)
        return -1.0, 0.0, "N rms"
    # only the part that varies along the travel: the constant k (mean(x) - x0) is again
    # the Coulomb asymmetry and no evidence of a spring
    return float(p["k"] * np.std(x)), _floor_force(_ctx), "N rms"


#: The cogging pitch grid [m or rad]: 8 % steps.
COGGING_PITCHES = np.geomspace(0.005, 0.05, 31)
#: Most local pitch values on either side of the best grid pitch.
COGGING_REFINE_MAX = 64


def _cogging_grid(_wd: WeakData, _ctx: Context) -> list[Any]:
    return list(COGGING_PITCHES)


def _cogging_refine(wd: WeakData, _ctx: Context, pitch: float) -> list[Any]:
    """Pitches [m or rad] between the grid neighbours of `pitch`, in relative steps of
    ``1 / (4 N)`` for the ``N = travel / pitch`` periods the record travels.

    Why: a pitch off by ``dp`` drifts the column's phase by ``2 pi N dp / p`` over the
    travel; at the grid's 8 % step that is several periods on a long travel (BAM's
    0.04 rad cogging between the grid's 0.0397 and 0.0429 over 53 periods: held-out gain
    -0.13 at 0.0397, 0.86 at the exact pitch). Half the local step drifts it by pi/4 at
    most over the whole travel, an amplitude loss below 1 %.
    """
    n_per = float(np.ptp(wd.x)) / pitch
    ratio = float(np.log(COGGING_PITCHES[1] / COGGING_PITCHES[0]))
    step = 1.0 / (4.0 * max(n_per, 1e-9))
    m = min(COGGING_REFINE_MAX, int(np.ceil(ratio / step) - 1))
    if m < 1:
        return []
    h = ratio / (m + 1)  # the neighbours themselves are on the grid already
    return [float(pitch * np.exp(j * h)) for j in range(-m, m + 1) if j != 0]


def _cogging_design(wd: WeakData, _ctx: Context, pitch: float) -> Design:
    ph = 2.0 * np.pi * wd.x / pitch
    return [np.sin(ph), np.cos(ph)], None


# --- actuator path --------------------------------------------------------------------

#: The delay's and lag's range (G6) [s]: the catalogue's physical bound, and the reach of
#: their grids (below).
DELAY_MAX_S = 0.05
#: Every log sample of the grids up to this far [s] or this many log samples, whichever is
#: longer (the lag's in half samples): a short delay is read to the sample. 12 ms alone was
#: 2 samples of a 189 Hz log (BAM), where a delay must exceed 1.5 samples to be told from
#: the command's own timing (gate G1).
DELAY_FINE_S = 0.012
DELAY_FINE_SAMPLES = 5
#: Beyond it, whole samples about this ratio apart up to DELAY_MAX_S: a delay between two
#: is read within ~9 %, and the grid grows by ~8 values whatever the log rate (every sample
#: to 50 ms was 4x the profile's cost on a 1 kHz log). The fine part alone ended at 26.5 ms
#: on BAM, where a delay planted at 42 ms was named at that top, -37 %.
DELAY_STEP = 2.0**0.25


def _delay_samples(wd: WeakData) -> int:
    """The grids' fine part [log samples] (see :data:`DELAY_FINE_S`)."""
    return max(int(round(DELAY_FINE_S / wd.dt)), DELAY_FINE_SAMPLES)


def _delay_tail(wd: WeakData) -> list[int]:
    """The grids' values beyond their fine part [log samples], :data:`DELAY_STEP` apart,
    to the first beyond :data:`DELAY_MAX_S`: a longer delay is picked there and refused by
    G6's range instead of named at the range's top."""
    n, tail = _delay_samples(wd), []
    while n * wd.dt <= DELAY_MAX_S * (1 + 1e-9):
        n = max(n + 1, int(round(n * DELAY_STEP)))
        tail.append(n)
    return tail


def _delay_grid(wd: WeakData, _ctx: Context) -> list[Any]:
    return list(range(1, _delay_samples(wd) + 1)) + _delay_tail(wd)


def _delay_design(wd: WeakData, ctx: Context, n: int) -> Design:
    return [], per_piece(wd, ctx.current, lambda i: _shift(i, n))


def _lag_grid(wd: WeakData, _ctx: Context) -> list[Any]:
    # half-sample steps: a lag is not tied to the sample grid (the tail is the delay's)
    fine = np.arange(1, 2 * _delay_samples(wd) + 1) * 0.5
    return [float(v) for v in fine] + [float(n) for n in _delay_tail(wd)]


def _lag_design(wd: WeakData, ctx: Context, n: float) -> Design:
    return [], per_piece(wd, ctx.current, lambda i: _first_order(i, n * wd.dt, wd.dt))


def _sat_grid(_wd: WeakData, ctx: Context) -> list[Any]:
    # a level that clips from half of the samples to their top 0.2 % (it started at the
    # 85th percentile: a saturation clipping more than 15 % of the command could only be
    # read at that edge, too high, with a force-constant error taking the rest)
    return list(np.percentile(np.abs(ctx.current), np.linspace(50, 99.8, 50)))


def _sat_design(_wd: WeakData, ctx: Context, i_max: float) -> Design:
    return [], np.clip(ctx.current, -i_max, i_max)


def _sat_size(p: dict[str, float], wd: WeakData, ctx: Context) -> tuple[float, float, str]:
    lost = ctx.mech.beta * (ctx.current - np.clip(ctx.current, -p["i_max"], p["i_max"]))
    return float(np.sqrt(np.mean(lost**2))), 0.01, "N rms"


def drive_force(wd: WeakData, ctx: Context) -> FloatArray:
    """The force [N] or torque [N m] the drive transmits at each sample.

    ``beta i`` of the accepted model's current (after its input-path effects), plus the
    back-EMF torque of a voltage drive (:attr:`fricq.diagnose.rigs.PlantWeakData.emf`),
    so that on a duty-driven servo it is ``kt (duty vin - kt w) / R``, the motor torque,
    not the voltage command alone.
    """
    drive = ctx.mech.beta * ctx.current
    emf = getattr(wd, "emf", None)
    return np.asarray(drive + emf if emf is not None else drive, dtype=np.float64)


def gear_load(wd: WeakData, ctx: Context) -> FloatArray:
    """The load the friction of ``load_dependent_friction`` grows with [N or N m].

    ``|F_ext - F_drive|`` as BAM's m4 model reads the gearbox torque (bam/model.py,
    ``compute_frictions``): `F_drive` from :func:`drive_force`, `F_ext` the known
    external load, a joint's gravity torque ``-mgl sin(x)`` (the known force of
    :class:`fricq.diagnose.rigs.PlantWeakData` without its back-EMF part); none on a cart
    or a plain axis, where the load is ``|F_drive|``. Holding a joint against gravity
    loads the gear with both torques: on BAM's pool of all gains this form raised the
    candidate's held-out CV gain from 0.53 (``|F_drive|`` alone) to 0.60, and on its four
    single-gain pools a planted 1 Fc spring came after it in 4 of 4 (0 of 4 after the
    motor torque alone; ``docs/realdata.md``).
    """
    known, emf = getattr(wd, "known", None), getattr(wd, "emf", None)
    ext = known - emf if known is not None and emf is not None else 0.0
    return np.asarray(np.abs(ext - drive_force(wd, ctx)), dtype=np.float64)


def _load_design(wd: WeakData, ctx: Context, _nl: Any) -> Design:
    return [gear_load(wd, ctx) * np.sign(wd.v)], None


def _load_size(p: dict[str, float], wd: WeakData, ctx: Context) -> tuple[float, float, str]:
    # G1: only the part of mu |F_ext - F_drive| that varies over the sliding record; its
    # mean is a raised Coulomb level, which the baseline already holds
    if p["mu"] <= 0:
        return -1.0, 0.0, "N rms"
    moving = np.abs(wd.v) > 0
    load = gear_load(wd, ctx)[moving]
    return float(p["mu"] * np.std(load)) if load.size else 0.0, _floor_force(ctx), "N rms"


def _gain_design(wd: WeakData, ctx: Context, _nl: Any) -> Design:
    return [ctx.mech.beta * ctx.current], None


def _mass_design(wd: WeakData, _ctx: Context, _nl: Any) -> Design:
    return [wd.x], None


def _pivot_design(wd: WeakData, _ctx: Context, _nl: Any) -> Design:
    # Coulomb only: under closed loop the rod swings slowly and sgn(omega) and omega are
    # too alike to split (a joint fit put a 1e-3 N m Coulomb torque into b); the extra
    # viscous part is reported as 0 (the nominal pivot_viscous stays in the model)
    return [-np.sign(wd.omega)], None


def _pivot_size(p: dict[str, float], wd: WeakData, _ctx: Context) -> tuple[float, float, str]:
    if p["c"] < 0 or p["b"] < -1e-3:
        return -1.0, 0.0, "N m rms"
    tau = p["c"] * np.sign(wd.omega) + p["b"] * wd.omega
    return float(np.sqrt(np.mean(tau**2))), 5e-4, "N m rms"



# --- backlash ---------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def _wall_time(z: float, u: float, g: float, half: float, dt: float
               ) -> float:  # pragma: no cover - compiled
    """Earliest ``tau`` in ``(0, dt]`` at which ``z + u tau + g tau^2 / 2`` reaches a wall
    ``+-half`` while moving towards it, else -1 (the motion of one held sample)."""
    best = -1.0
    tiny = 1e-9 * dt
    for wall in (half, -half):
        c = z - wall
        roots = np.empty(2)
        n = 0
        if abs(g) < 1e-300:
            if u != 0.0:
                roots[0] = -c / u
                n = 1
        else:
            disc = u * u - 2.0 * g * c
            if disc >= 0.0:
                sq = np.sqrt(disc)
                roots[0], roots[1] = (-u - sq) / g, (-u + sq) / g
                n = 2
        for j in range(n):
            r = roots[j]
            vel = u + g * r
            if tiny < r <= dt and vel * wall > 0.0 and (best < 0.0 or r < best):
                best = r
    return best


@njit(cache=True, nogil=True)
def _gap_current(i: FloatArray, a_eng: FloatArray, a_free: FloatArray, beta: float,
                 width: float, m_b: float, dt: float) -> FloatArray:  # pragma: no cover
    """The current that reaches the cart through a dead zone `width` [m] [A].

    Engaged on side ``s`` the motor side (mass `m_b` [kg]) moves with the cart at the
    acceleration `a_eng` [m/s^2] and presses on it with ``beta i - m_b a_eng``; when that
    turns against ``s`` the sides separate (a decelerating cart keeps the motor side
    leaning on it after the drive has reversed). Free, the motor side's momentum relative
    to the cart, ``u = m_b (vm - v)``, grows by ``beta i - m_b a_free`` with the cart's own
    acceleration `a_free`, and its place in the gap ``z = m_b d`` in ``[-m_b width/2,
    m_b width/2]``; at either wall ``u`` reaches the cart as one impulse (rigid,
    inelastic). Each sample's command is held over the sample, so ``z`` moves exactly
    on a parabola and the impact falls inside the sample (the crossing takes 2-3 samples
    of a 500 Hz log: an Euler step per sample crossed a third too early, so the width was
    read that much too wide). With the engaged inertia ``m_b`` in the weak form (a column
    on phi''), ``int phi F_push = int phi beta i_gap`` for a rigid contact, where free
    ``beta i_gap = m_b a_free`` (the column subtracts ``m_b a`` throughout).
    """
    out = np.empty_like(i)
    half = 0.5 * m_b * width
    side = 1.0 if i[0] >= 0.0 else -1.0
    free = False
    u = 0.0
    z = side * half
    for k in range(i.size):
        f = beta * i[k]
        if not free:
            if (f - m_b * a_eng[k]) * side >= 0.0:
                out[k] = i[k]
                continue
            free = True
            u = 0.0
            z = side * half
        g = f - m_b * a_free[k]
        tau = _wall_time(z, u, g, half, dt)
        if tau < 0.0:
            z = min(max(z + u * dt + 0.5 * g * dt * dt, -half), half)
            u += g * dt
            out[k] = m_b * a_free[k] / beta
            continue
        u_imp = u + g * tau
        out[k] = (m_b * a_free[k] * tau + u_imp + f * (dt - tau)) / (beta * dt)
        side = 1.0 if u_imp > 0.0 else -1.0
        free, z, u = False, side * half, 0.0
    return out


def _backlash_accel(wd: WeakData, ctx: Context, m_b: float,
                    friction: tuple[float, float, float, float]
                    ) -> tuple[FloatArray, FloatArray]:
    """The cart's acceleration engaged (with the motor side) and free [m/s^2].

    From the accepted model's own push and friction (``friction``: Coulomb and viscous
    per direction, N and N s/m) at the smoothed speed, so the crossing model matches the
    multiple-shooting predictor that profiles it; 0 where the cart is stuck (below the
    speed one count over the 21 ms smoother resolves).
    """
    fc_pos, fc_neg, fv_pos, fv_neg = friction
    v = wd.v
    fric = np.where(v > 0, fc_pos + fv_pos * v, np.where(v < 0, -fc_neg + fv_neg * v, 0.0))
    m_rod, f_rod = rod_terms(ctx.mech, wd.theta, wd.omega)
    known = getattr(wd, "known", None)  # back-EMF and gravity of a one-coordinate rig
    rest = f_rod - fric + (known if known is not None else 0.0)
    moving = np.abs(v) > max(count_of(wd), 1e-9) / 0.021
    mass = ctx.mech.M + m_rod
    a_eng = np.where(moving, (ctx.mech.beta * ctx.current + rest) / (mass + m_b), 0.0)
    a_free = np.where(moving, rest / mass, 0.0)
    return (np.ascontiguousarray(a_eng, dtype=np.float64),
            np.ascontiguousarray(a_free, dtype=np.float64))


def gap_current(wd: WeakData, ctx: Context, nl: tuple[Any, ...]) -> FloatArray:
    """:func:`_gap_current` of the accepted current for ``nl = (width, m_b, friction)``."""
    width, m_b, friction = nl
    m_b = max(float(m_b), 0.0)
    a_eng, a_free = _backlash_accel(wd, ctx, m_b, friction)
    return np.asarray(_gap_current(np.ascontiguousarray(ctx.current, dtype=np.float64),
                                   a_eng, a_free, float(ctx.mech.beta), float(width), m_b,
                                   float(wd.dt)), dtype=np.float64)


def _backlash_grid(wd: WeakData, _ctx: Context) -> list[Any]:
    # the gap [m], from a quarter count to the range's 1 mm; the motor-side mass is
    # fitted beside it (fricq.diagnose.select._fit_backlash)
    q = max(count_of(wd), 1e-7)
    return list(np.geomspace(0.25 * q, max(1e-3, 2.0 * q), 31))


def _backlash_design(wd: WeakData, ctx: Context, nl: tuple[Any, ...]) -> Design:
    # nl = (width, m_b, baseline friction). Engaged, the motor side moves with the cart:
    # an inertia m_b beyond the rig's M where the rig file's mass is the cart's alone (a
    # column on phi''; ~0 when it already holds the motor side, and then the width is not
    # identified: G6). Profiled by multiple shooting (select._fit_backlash); this is the
    # accepted model's weak form.
    return [wd.x], gap_current(wd, ctx, nl)


def _backlash_params(c: FloatArray, nl: Any, _wd: WeakData, _ctx: Context
                     ) -> dict[str, float]:
    # the motor-side mass profiled with the width (select._fit_backlash), else the weak
    # form's mass column
    m_b = float(nl[1]) if len(nl) > 1 else (float(c[0]) if c.size else 0.0)
    return {"width": float(nl[0]), "motor_mass": m_b}


def _backlash_size(p: dict[str, float], wd: WeakData, ctx: Context
                   ) -> tuple[float, float, str]:
    # G6: the width is the profiled moment over the motor-side mass, so that mass must be
    # there (at least 3 % of the rig's, the payload_mass floor); G1: a gap of at least one
    # count of the cart encoder (the k-step cost that profiles it resolves counts)
    if p["motor_mass"] < 0.03 * (ctx.mech.M + ctx.mech.m):
        return -1.0, 0.0, "m"
    return p["width"], count_of(wd), "m"


def _lin(name: str, scale: float = 1.0, offset: float = 0.0
         ) -> Callable[[FloatArray, Any, WeakData, Context], dict[str, float]]:
    def params(c: FloatArray, _nl: Any, _wd: WeakData, _ctx: Context) -> dict[str, float]:
        return {name: offset + scale * float(c[0])}
    return params


def _abs_size(key: str, floor: float | Callable[[Context], float], unit: str, *,
              positive: bool = False, ref: float = 0.0
              ) -> Callable[[dict[str, float], WeakData, Context], tuple[float, float, str]]:
    def size(p: dict[str, float], _wd: WeakData, ctx: Context) -> tuple[float, float, str]:
        val = p[key] - ref
        fl = floor(ctx) if callable(floor) else floor
        if positive and val <= 0:
            return -1.0, fl, unit
        return abs(val), fl, unit
    return size


_ENTRIES = (
    Effect("stribeck", "cart", ("vs", "delta_F"), {"vs": (0.002, 0.1), "delta_F": (0, 5)},
           "Stribeck velocity weakening: friction above Coulomb at low speed",
           "F += delta_F exp(-(v/vs)^2) sgn(v)",
           "a hump in the cart residual at low |v|, odd in v, just after breakaway",
           "slow constant-velocity sweeps below and above vs (controller off or a ramp)",
           _stribeck_grid, _stribeck_design,
           lambda c, vs, wd, ctx: {"vs": float(vs), "delta_F": float(c[0])},
           _abs_size("delta_F", _floor_force, "N", positive=True)),
    Effect("presliding", "cart", ("sigma0",), {"sigma0": (1e3, 1e7)},
           "pre-sliding compliance (LuGre bristles or an elasto-plastic contact)",
           "LuGre: dz/dt = v - sigma0 |v| z / g(v), F = sigma0 z + ...; elasto-plastic: "
           "F = sigma0 (x - anchor) + ... while stuck",
           "creep of a few counts inside stick phases, proportional to the applied force",
           "slow force ramps with the cart held in stick, read at sub-count resolution",
           _presliding_grid, lambda wd, ctx, nl: ([], None),
           lambda c, nl, wd, ctx: {"sigma0": float(nl[1])}, _presliding_size,
           ("backlash",)),
    Effect("position_dependent_friction", "cart", ("x_lo", "x_hi", "gain"),
           {"gain": (-0.9, 5.0)},
           "Coulomb friction raised on a patch of the rail (wear, dirt, preload)",
           "F += gain Fc [x_lo <= x <= x_hi] sgn(v)",
           "a bump in r sgn(v) versus x that flips with the direction of motion",
           "slow passes over the whole rail in both directions",
           _patch_grid, _patch_design,
           lambda c, nl, wd, ctx: {"x_lo": float(nl[0]), "x_hi": float(nl[1]),
                                   "gain": float(c[0])},
           _abs_size("gain", lambda ctx: _floor_force(ctx) / max(ctx.Fc, 1e-9), "-"),
           ("cogging",)),
    Effect("cable_spring", "cart", ("k", "x0"), {"k": (0, 1e3)},
           "a restoring force along the rail (cable, drag chain)",
           "F += k (x - x0)",
           "linear in x, the same in both directions of motion",
           "a reference step or a controller-off push test",
           _none, _spring_design, _spring_params, _spring_size, ("force_constant_error",)),
    Effect("rail_tilt", "cart", ("force",), {"force": (-5, 5)},
           "a constant force along the rail (gravity on a tilted rail)",
           "F -= force", "a constant offset in the cart residual",
           "a rail-referenced angle zero, or re-levelling the rail",
           _none, lambda wd, ctx, nl: ([], None),
           lambda c, nl, wd, ctx: {"force": 0.5 * float(c[1] - c[0])},
           _abs_size("force", 0.05, "N"), ("asymmetric_coulomb",)),
    Effect("pivot_friction", "rod", ("b", "c"), {"b": (0, 0.1), "c": (0, 0.05)},
           "friction in the rod pivot beyond the nominal viscous term",
           "tau += b omega + c sgn(omega)",
           "a residual torque in the rod equation (which has no input), odd in omega",
           "a free-swing decay test of the hanging rod",
           _none, _pivot_design,
           lambda c, nl, wd, ctx: {"b": 0.0, "c": float(c[0])}, _pivot_size),
    Effect("actuator_delay", "cart", ("delay",), {"delay": (0, DELAY_MAX_S)},
           "a pure delay between the logged and the applied current",
           "F_e = beta i(t - delay)",
           "residual proportional to di/dt; the cost minimum in the delay profile",
           "a current step with the current measured at the motor",
           _delay_grid, _delay_design, lambda c, n, wd, ctx: {"delay": n * wd.dt},
           lambda p, wd, ctx: (p["delay"], SHOOT_FLOOR * wd.dt, "s"), ("actuator_lag",)),
    Effect("actuator_lag", "cart", ("tau",), {"tau": (0, DELAY_MAX_S)},
           "a first-order lag of the current loop", "tau di_a/dt = i - i_a",
           "like a delay at low frequency with roll-off at high frequency",
           "a current step with the current measured at the motor",
           _lag_grid, _lag_design, lambda c, n, wd, ctx: {"tau": n * wd.dt},
           lambda p, wd, ctx: (p["tau"], SHOOT_FLOOR * wd.dt, "s"), ("actuator_delay",)),
    Effect("current_saturation", "cart", ("i_max",), {"i_max": (0, 100)},
           "the applied current saturates below the logged command",
           "F_e = beta clip(i, -i_max, i_max)",
           "residual only at current peaks, right after breakaway",
           "a large current step with the current measured at the drive",
           _sat_grid, _sat_design, lambda c, v, wd, ctx: {"i_max": float(v)}, _sat_size),
    Effect("payload_mass", "cart", ("delta_M",), {"delta_M": (-1, 10)},
           "cart mass (or reflected rotor inertia) different from the rig's",
           "M -> M + delta_M", "residual proportional to the acceleration",
           "weigh the cart; reference steps with high acceleration",
           _none, _mass_design, _lin("delta_M"),
           lambda p, wd, ctx: (abs(p["delta_M"]), 0.03 * (ctx.mech.M + ctx.mech.m), "kg"),
           ("force_constant_error",)),
    Effect("force_constant_error", "cart", ("scale",), {"scale": (0.5, 1.5)},
           "the force constant beta differs from the rig's", "beta -> scale beta",
           "residual proportional to the current (which contains K X)",
           "a reference step or dither, with a trusted mass",
           _none, _gain_design, _lin("scale", -1.0, 1.0),
           _abs_size("scale", 0.03, "-", ref=1.0), ("payload_mass", "cable_spring")),
    Effect("cogging", "cart", ("amplitude", "pitch"), {"pitch": (0.005, 0.05)},
           "a force periodic in position (motor cogging, pinion eccentricity)",
           "F += amplitude sin(2 pi x / pitch + phase)",
           "a line in the periodogram of the residual over x, the same in both directions",
           "a slow constant-velocity pass",
           _cogging_grid, _cogging_design,
           lambda c, p, wd, ctx: {"amplitude": float(np.hypot(c[0], c[1])),
                                  "pitch": float(p)},
           _abs_size("amplitude", _floor_force, "N"), ("position_dependent_friction",),
           refine=_cogging_refine),
    Effect("backlash", "cart", ("width", "motor_mass"),
           {"width": (0, 1e-3), "motor_mass": (0, 10)},
           "backlash at the pinion: a dead zone between the motor side and the cart",
           "no drive force on the cart while the motor side crosses the gap of `width`; "
           "the impulse it gathered meanwhile arrives at the impact",
           "residual spikes locked to reversals of the drive force, and a motor-side "
           "mass that moves with the cart while engaged",
           "a second encoder on the motor side",
           _backlash_grid, _backlash_design, _backlash_params, _backlash_size,
           ("presliding",), nests=("payload_mass",)),
    Effect("load_dependent_friction", "cart", ("mu",), {"mu": (0.0, 1.0)},
           "Coulomb friction that grows with the force the drive transmits (gear teeth, "
           "ball screw or bearings under load)",
           "F += mu |F_ext - F_drive| sgn(v), F_drive = beta i (a voltage drive: "
           "kt (V - kt w) / R), F_ext a joint's gravity load (none on a cart or axis)",
           "a friction residual, odd in v, that grows with |current|: high where the drive "
           "pushes hard, low where it coasts",
           "constant-speed passes under several loads (an opposing force or a payload)",
           _none, _load_design, _lin("mu"), _load_size,
           # near confounds under closed loop: where the drive pushes along the motion
           # |F| sgn(v) is F itself (a gain), and any extra friction makes the loop push
           # harder where it acts (plant2 heavy-500 S3: a patch read 23 % low left mu
           # 0.25-0.27 as a second finding; S12: a 5 % gain error after mu)
           ("force_constant_error", "position_dependent_friction")),
)

#: Registry: name -> Effect (public contract, SI parameters).
EFFECTS: dict[str, Effect] = {e.name: e for e in _ENTRIES}
