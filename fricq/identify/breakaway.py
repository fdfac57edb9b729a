"""Static friction from the break-aways of a closed-loop log (beyond the seed).

The ellipse's expansion is set by the single most extreme point of a filtered loop, so
noise and the loop's shape inflate its ``Fs``. Here the log is read at its own rate:

1. stuck phases: the cart's encoder reading stays within one count for at least
   ``min_stuck_s``; a "phase" the cart leaves as slowly as it entered is creep at the
   Coulomb level, not a stick, and is dropped;
2. the push ``P = beta i + F_rod`` (motor force with the rod's reaction,
   :func:`fricq.physics.holding_force`) up to the first count change is smoothed by a
   cubic (current noise averages out);
3. the break-away time ``t_b`` is dated from the first ``n_counts`` count crossings with
   the cart's equation from rest, ``M xdd = P(t) - F_k``: the rise of the push after
   ``t_b`` is integrated from the log, the constant excess ``P(t_b) - F_k`` and the stuck
   point's offset within its count are fitted (:func:`_date_breakaway`). The push at
   ``t_b`` is that phase's static friction.

Per direction the estimate is the median over phases, the interval a bootstrap over
phases. When the per-phase values scatter by more than ``max_spread``, the break-aways
were set off by short command spikes (a quantised rod angle through the velocity observer
makes them) rather than by a push rising through ``Fs``: static friction is then not
observable and the method reports ``inconclusive``.

The dating takes the kinetic friction as constant over the first counts. A Stribeck drop
after the break-away breaks that only mildly; a Karnopp plant's zero-velocity band does
not: inside it the contact holds ``Fs`` while the push keeps rising, so the cart starts to
accelerate only after leaving the band, and the estimate lies above ``Fs`` by the push's
rise during that time (about 8 % on the seed rig).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import MethodError
from fricq.identify.base import IdentificationResult, boot_interval, unwrap_angle
from fricq.io.recording import Recording, check_recording
from fricq.physics.cartpole import holding_force, rod_terms
from fricq.rig import Rig
from fricq.signal import derivative

__all__ = ["BreakawayMethod", "stuck_phases"]


def _count(x: FloatArray) -> float:
    """Encoder count [m]: the most common non-zero step of the position."""
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0]
    if steps.size == 0:
        return 0.0
    # a low percentile, robust to a few sub-count jitters; 100 k steps pin it down
    stride = max(1, steps.size // 100_000)
    return float(np.percentile(steps[::stride], 10))


def stuck_phases(t: FloatArray, x: FloatArray, *, count: float, min_stuck_s: float
                 ) -> list[tuple[int, int]]:
    """Index ranges ``[start, end)`` where ``x`` does not step by more than half a count
    for at least `min_stuck_s` seconds; ``end`` is the first moved sample."""
    moved = np.flatnonzero(np.abs(np.diff(x)) > 0.5 * count) + 1
    starts = np.concatenate([[0], moved[:-1]])
    ends = moved
    long = (t[ends] - t[starts]) >= min_stuck_s
    return list(zip(starts[long].tolist(), ends[long].tolist(), strict=True))


def _crossings(t: FloatArray, x: FloatArray, end: int, x_stuck: float, count: float,
               n: int) -> tuple[FloatArray, FloatArray]:
    """Times [s] the cart was first seen ``1..n`` counts away from `x_stuck`, and the
    distances [m] it had then moved beyond the first count boundary."""
    away = np.abs(x[end: end + int(64 * n) + 64] - x_stuck)
    steps = np.floor(away / count + 0.5)
    times, dists = [], []
    for k in range(1, n + 1):
        hit = np.flatnonzero(steps >= k)
        if hit.size == 0:
            break
        j = end + int(hit[0])
        # the boundary was crossed between the previous sample and this one
        times.append(0.5 * (t[j - 1] + t[j]))
        dists.append((k - 1) * count)
    return np.asarray(times), np.asarray(dists)


def _date_breakaway(tw: FloatArray, push: FloatArray, level: FloatArray, times: FloatArray,
                    dists: FloatArray, mass: float, count: float) -> int | None:
    """Index into `tw` of the break-away, from the first count crossings.

    From ``t_b`` the cart obeys ``M xdd = P(t) - F_k`` with ``F_k`` the kinetic friction.
    With ``c = (P(t_b) - F_k) / M`` (unknown, >= 0) and the stuck position an unknown
    ``delta`` in ``[0, count]`` short of the first count boundary, crossing ``k`` is at::

        c (t_k - t_b)^2 / 2 + int_{t_b}^{t_k} (t_k - r) (P(r) - P(t_b)) dr / M
            = delta + (k - 1) count

    linear in ``(c, delta)`` for a given ``t_b``, which is profiled over the samples of
    `tw` before the first crossing. `push` [N] is the push on `tw` (integrated, so noise
    averages out), `level` [N] its smooth trend before the first crossing (``P(t_b)``),
    `mass` [kg] the cart's effective mass, `times` [s] and `dists` [m] from
    :func:`_crossings`.
    Returns ``None`` when no break-away time gives ``c >= 0``.
    """
    dt = float(tw[1] - tw[0])
    last = int(np.searchsorted(tw, times[0]))  # candidates: samples before the crossing
    if last < 1:
        return None
    b = np.arange(last)
    ek = np.searchsorted(tw, times)  # samples r < t_k
    zero = np.zeros(1)
    c_p = np.concatenate([zero, np.cumsum(push)])
    c_tp = np.concatenate([zero, np.cumsum(tw * push)])
    c_t = np.concatenate([zero, np.cumsum(tw)])
    n = (ek[None, :] - b[:, None]).astype(float)
    s_p = c_p[ek][None, :] - c_p[b][:, None]
    s_tp = c_tp[ek][None, :] - c_tp[b][:, None]
    s_t = c_t[ek][None, :] - c_t[b][:, None]
    tk = times[None, :]
    g = (tk * s_p - s_tp - level[b][:, None] * (tk * n - s_t)) * dt / mass
    a = 0.5 * (tk - tw[b][:, None]) ** 2
    rhs = dists[None, :] - g
    k = float(times.size)
    saa, sa, sar, sr = (a * a).sum(1), a.sum(1), (a * rhs).sum(1), rhs.sum(1)
    det = saa * k - sa * sa
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = np.clip((saa * -sr + sa * sar) / det, 0.0, count)
        c = (sar + sa * delta) / saa
    cost = ((c[:, None] * a - delta[:, None] - rhs) ** 2).sum(1)
    cost[~(c >= 0) | ~np.isfinite(cost)] = np.inf
    if not np.isfinite(cost).any():
        return None
    return int(np.argmin(cost))


@dataclass(frozen=True, slots=True)
class BreakawayMethod:
    """Static friction ``Fs±`` from the pushes that broke a stuck cart free.

    Parameters
    ----------
    min_stuck_s : float
        Shortest stuck phase that counts [s].
    min_phases : int
        Fewest dated break-aways per direction for an estimate.
    n_counts : int
        Count crossings after each phase used to date its break-away (>= 3).
    max_dating_s : float
        Longest time before the first crossing searched for the break-away [s].
    max_spread : float
        Largest relative scatter of the per-phase break-away pushes (half the 16-84 %
        range over the median) still reported as ``ok``.
    max_phases : int
        Most stuck phases dated per direction, spread evenly over the log (an hour at
        1 kHz holds thousands).
    n_boot : int
        Bootstrap replicates over phases for the intervals.
    seed : int
        Seed of the bootstrap.
    """

    min_stuck_s: float = 0.05
    min_phases: int = 3
    n_counts: int = 4
    max_dating_s: float = 0.3
    max_spread: float = 0.1
    max_phases: int = 200
    n_boot: int = 200
    seed: int = 0
    name: str = field(default="breakaway", init=False)

    def identify(self, rec: Recording, rig: Rig) -> IdentificationResult:
        """Estimate ``Fs_pos, Fs_neg`` [N] from the break-aways in `rec`."""
        check_recording(rec, min_samples=10)
        t, x = rec.t, rec.x
        count = _count(x)
        if count == 0:
            msg = "the axis never moves"
            raise MethodError(msg, source=rec.source)
        phases = stuck_phases(t, x, count=count, min_stuck_s=self.min_stuck_s)
        found: dict[str, list[float]] = {"pos": [], "neg": []}
        diag: dict[str, object] = {"count_m": count}
        for side, sign in (("pos", 1.0), ("neg", -1.0)):
            mine = [p for p in phases if np.sign(x[p[1]] - x[p[0]]) == sign]
            diag[f"n_phases_{side}"] = len(mine)
            if len(mine) > self.max_phases:
                # spread over the whole log; more phases would not move a median
                keep = np.linspace(0, len(mine) - 1, self.max_phases).round().astype(int)
                mine = [mine[k] for k in keep]
            for start, end in mine:
                dated = self._phase(rec, rig, start, end, count)
                if dated is not None:
                    found[side].append(dated)
        params, intervals, se = {}, {}, {}
        rng = np.random.default_rng(self.seed)
        scattered = []
        for side, pushes in found.items():
            diag[f"n_breakaways_{side}"] = len(pushes)
        # both directions in the reason: the model reports it beside Fs_pos and Fs_neg
        short = [f"{len(pushes)} in the {side} direction" for side, pushes in found.items()
                 if len(pushes) < self.min_phases]
        if short:
            msg = (f"datable break-aways: only {' and '.join(short)} (at least "
                   f"{self.min_phases} needed in each)")
            raise MethodError(msg, source=rec.source)
        for side, pushes in found.items():
            arr = np.asarray(pushes)
            med = float(np.median(arr))
            lo16, hi84 = np.percentile(arr, [16, 84])
            spread = 0.5 * float(hi84 - lo16) / abs(med) if med != 0 else np.inf
            diag[f"spread_{side}"] = spread
            boot = np.median(arr[rng.integers(0, arr.size, (self.n_boot, arr.size))], axis=1)
            params[f"Fs_{side}"] = med
            b = boot_interval(med, boot, n_units=arr.size)
            intervals[f"Fs_{side}"] = (b.lo, b.hi)
            se[f"Fs_{side}"] = b.se
            if not (med > 0 and spread <= self.max_spread):
                scattered.append(f"Fs_{side}: {med:.3g} N, phases scatter "
                                 f"{100 * spread:.0f} %")
        if scattered:
            reason = ("break-aways set off by command spikes, not by a rising push: "
                      + "; ".join(scattered))
            # the medians stay in the diagnostics: the model quotes them as a range
            diag["Fs_median"] = {f"Fs_{s}": float(np.median(v)) for s, v in found.items()}
            return IdentificationResult(method="breakaway", status="inconclusive",
                                        reason=reason, intervals=intervals, diagnostics=diag)
        return IdentificationResult(method="breakaway", status="ok", params=params,
                                    intervals=intervals, std_errors=se, diagnostics=diag)

    def _phase(self, rec: Recording, rig: Rig, start: int, end: int, count: float
               ) -> float | None:
        """The push [N] (a magnitude) at the dated break-away ending one stuck phase."""
        t, x = rec.t, rec.x
        times, dists = _crossings(t, x, end, x[start], count, self.n_counts)
        if times.size < 3:
            return None
        if times[1] - times[0] > 0.5 * (t[end] - t[start]):
            return None  # no start from rest: the cart creeps on, a count per "phase"
        w0 = max(start, int(np.searchsorted(t, times[0] - self.max_dating_s)))
        w1 = int(np.searchsorted(t, times[-1])) + 1
        direction = np.sign(x[end] - x[start])
        tw = t[w0:w1]
        raw = direction * self._push(rec, rig, w0, w1)
        # the push's cubic trend up to the first crossing (after it the controller reacts
        # to the count changes): measurement noise averages out, spikes do not and show up
        # as scatter between phases
        pre = int(np.searchsorted(tw, times[0]))
        if pre < 8:
            return None
        tt = (tw - tw[pre - 1]) / (tw[pre - 1] - tw[0])  # scaled: a well-posed cubic fit
        coef = np.linalg.lstsq(np.vander(tt[:pre], 4), raw[:pre], rcond=None)[0]
        level = np.polyval(coef, tt)
        j = _date_breakaway(tw, raw, level, times, dists, self._mass(rec, rig, end), count)
        # a break-away dated to the window's first sample was no start from rest: the cart
        # crept on at a count per phase (sliding at the Coulomb level, not stuck)
        return None if j is None or j == 0 else float(level[j])

    @staticmethod
    def _mass(rec: Recording, rig: Rig, k: int) -> float:
        """Effective cart mass [kg] at sample `k` (the rod's share, :func:`rod_terms`)."""
        mech = rig.mechanics
        if rec.theta is None:
            return mech.M
        return float(mech.M + rod_terms(mech, rec.theta[k: k + 1], np.zeros(1))[0][0])

    @staticmethod
    def _push(rec: Recording, rig: Rig, start: int, stop: int) -> FloatArray:
        """Holding force [N] on samples ``[start, stop)`` (only where it is needed: the
        rod terms on a whole hour at 1 kHz cost more than the rest of the method)."""
        mech = rig.mechanics
        f_e = mech.beta * rec.i[start:stop]
        if rec.theta is None:
            return f_e
        lo = max(start - 1, 0)
        theta = unwrap_angle(rec.theta[lo: stop + 1])
        if rec.thetadot is not None:
            omega = rec.thetadot[lo: stop + 1]
        else:
            omega = derivative(theta, fs=1.0 / rec.sample_time) if theta.size > 1 else (
                np.zeros_like(theta))
        k = start - lo
        return holding_force(mech, f_e, theta[k: k + f_e.size], omega[k: k + f_e.size])
