"""What a record could have shown: the detection limits of ``fricq diagnose``.

:func:`_min_detectable` states, per effect, the smallest coefficient (a delay's or a lag's
size [s]) that, added to the diagnosed record, would pass the gates as the selection
scores them: the linear effects planted into the record's own weak-form target
(:func:`_detect_limit`, closed form over a scan), the delay and the lag planted into its
command and scored by held-out multiple shooting (:func:`_shooting_limit`).
:func:`detection_limit` gives the limit at any profiled value of a diagnosed result. Report
only: the limits run after the selection and cannot move a finding or a verdict
(docs/diagnose.md, "What the record could have shown").
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from fricq._typing import FloatArray
from fricq.diagnose.catalogue import EFFECTS, SHOOTING, count_of
from fricq.diagnose.residuals import WeakData, per_piece
from fricq.diagnose.select import (
    MIN_CV_GAIN,
    MIN_DBIC,
    MIN_FOLDS_WON,
    CandidateFit,
    Equations,
    _design,
    _fold_sse_multi,
    _n_eff,
    _score,
    build_equations,
    fit_one,
    lsq,
)
from fricq.diagnose.text import in_rig_units, limit_not_reached
from fricq.errors import UsageError

if TYPE_CHECKING:
    from fricq.diagnose.pipeline import DiagnosisResult

__all__ = ["detection_limit"]


#: What the minimum-detectable coefficient of each linear effect is, and its unit.
_MDE_UNITS = {"stribeck": ("delta_F", "N"), "position_dependent_friction": ("gain", "-"),
              "cable_spring": ("k", "N/m"), "payload_mass": ("delta_M", "kg"),
              "force_constant_error": ("one_minus_scale", "-"),
              "cogging": ("amplitude", "N"), "pivot_friction": ("c", "N m"),
              "load_dependent_friction": ("mu", "-")}


#: The coefficients the detectability scan of :func:`_min_detectable` tries, relative to
#: the one whose in-sample gain reaches the threshold: 2^-12 to 2^12 in 2^(1/4) steps (on
#: BAM's pool of eight runs a mass passed at half of it: the runs' effective sizes add).
_MDE_SCAN = 2.0 ** (np.arange(-48, 49) / 4.0)


def _min_detectable(wd: WeakData, eq: Equations, threshold: float, shoot: _Shooting
                    ) -> dict[str, dict[str, Any]]:
    """Per effect, the smallest coefficient that would pass gates G1-G3 here.

    Each linear effect is planted into the record's own weak-form target (the accepted
    model's ``y`` plus ``theta`` times one of the effect's columns, at the middle of its
    grid) and scored as the gates score it (:func:`fricq.diagnose.select._score`, the
    candidate's columns and parameter count as the selection fits them): the limit is the
    smallest ``theta`` of :data:`_MDE_SCAN` from which on every larger one passes G1
    (effect size), G2 (held-out gain at least `threshold`, the first null's maximum or
    5 %, in ``MIN_FOLDS_WON`` folds) and G3 (dBIC on the effective sample size), refined
    by bisection; a cogging's the largest over its phase, a signed effect's for its
    positive coefficient and, where the other sign is an effect too, that one's as
    ``opposite_sign`` (the record's own residual may lie along one and against the
    other). A gridded effect also states it at :data:`_MDE_AT` values across its grid
    (``by_at``). G6's range is reported in a ``note`` where the value fitted at the limit
    (the record's own part along the column included) or above it leaves the range.
    The former in-sample formula (``theta^2 |col_perp|^2 = threshold |res|^2``) stated
    limits 2-23x below effects that real BAM and DFKI records then missed at G2 or G3:
    on a residual correlated over the whole record the effective sample size is ~10,
    where G3 alone needs an in-sample gain of ~0.7 (docs/diagnose.md, "What the record
    could have shown"). G6's sampling stability and the rivals a candidate must beat are
    not included.

    The delay and the lag (:data:`SHOOTING`, selected by held-out multiple shooting) are
    planted into the record's own command and profiled as the selection profiles them
    (:func:`_shooting_limit`).
    """
    out: dict[str, dict[str, Any]] = {}
    for name, eff in EFFECTS.items():
        if not eff.detectable:
            out[name] = {"detectable": False, "note": "not fitted by this version"}
            continue
        if name in SHOOTING:
            out[name] = _shooting_limit(name, wd, eq, shoot, threshold)
            continue
        if name == "presliding":
            # the largest stiffness whose creep Fc/sigma0 still reaches one count
            out[name] = {"sigma0_max": round(eq.ctx.Fc / max(count_of(wd), 1e-12), 1),
                         "unit": "N/m", "basis": "effect-size floor (G1): Fc/sigma0 >= "
                         "one encoder count", "note": "detectable at or below this value"}
            continue
        if name == "backlash":
            out[name] = {"width": round(count_of(wd), 9), "unit": "m",
                         "basis": "one encoder count (G1); needs a motor-side mass of 3 % "
                         "of the rig's beyond its M (G6)"}
            continue
        grid = eff.grid(wd, eq.ctx)
        nl = grid[len(grid) // 2]
        key, unit = _MDE_UNITS.get(name, ("coefficient", ""))
        first = _detect_limit(name, nl, wd, eq, threshold)
        if first is None:
            out[name] = {"basis": "gate G1 floor", "note": "input-path effect"}
            continue
        out[name] = {key: first[0], "unit": unit, "at": _at(nl), **first[1]}
        if len(grid) > 1:
            # the limit depends on the profiled value (a cogging pitch near the weak form's
            # window length is smoothed away): a few values across the grid
            idx = np.unique(np.linspace(0, len(grid) - 1, _MDE_AT).round().astype(int))
            out[name]["by_at"] = [
                {"at": _at(grid[j]), key: lim[0], **lim[1]}
                for j in idx if (lim := _detect_limit(name, grid[j], wd, eq, threshold))]
    return out


def detection_limit(result: DiagnosisResult, effect: str, at: Any = None) -> dict[str, Any]:
    """``minimum_detectable`` of a linear `effect` at any profiled value `at` (a cogging's
    pitch [m or rad], a patch's ``(x_lo, x_hi)``, a Stribeck velocity), not only at the
    grid values the diagnosis states: the smallest coefficient that, added to the
    diagnosed record, passes gates G1-G3 there (:func:`_min_detectable`). For the delay
    and the lag (no profiled value: `at` is not used) the smallest delay or time constant
    [s] that, planted into the record's command, passes them by held-out multiple
    shooting (:func:`_shooting_limit`), as ``minimum_detectable`` states it.

    Raises
    ------
    UsageError
        For an effect without a weak-form column (presliding, backlash, rail tilt,
        saturation), a linear effect without `at`, or a result without its maps.
    """
    eff = EFFECTS.get(effect)
    msg = f"no detection limit of {effect!r} at a profiled value"
    if eff is not None and effect in SHOOTING and "shooting" in result.maps:
        return _shooting_limit(effect, result.maps["wd"], result.maps["eq_after"],
                               result.maps["shooting"], result.maps["detect_threshold"],
                               _SHOOT_FINE)
    if eff is None or "wd" not in result.maps or effect in SHOOTING or at is None or (
            effect in ("presliding", "backlash")):
        raise UsageError(msg)
    lim = _detect_limit(effect, at, result.maps["wd"], result.maps["eq_after"],
                        result.maps["detect_threshold"])
    if lim is None:
        raise UsageError(msg)
    key, unit = _MDE_UNITS.get(effect, ("coefficient", ""))
    return in_rig_units({effect: {key: lim[0], "unit": unit, "at": _at(at), **lim[1]}},
                        result.baseline["units"])[effect]


#: The profiled values of a gridded effect :func:`_min_detectable` states a limit at.
_MDE_AT = 9


def _at(nl: Any) -> Any:
    return nl if not isinstance(nl, tuple) else [float(v) for v in nl]


def _detect_limit(name: str, nl: Any, wd: WeakData, eq: Equations, threshold: float
                  ) -> tuple[float, dict[str, Any]] | None:
    """The smallest coefficient of `name` at `nl` that passes G1-G3 on this record (see
    :func:`_min_detectable`) and its basis; None for an effect without a column.

    The record with ``theta col`` added is linear in ``theta``: every fold's held-out
    residual and the in-sample residuals are ``u + theta w``, so the scan reads the gates'
    quantities off two fold fits (of ``y``, ``col`` and ``y + col``) instead of fitting
    each ``theta`` anew; the limit found is then checked by the gates' own code
    (:func:`fricq.diagnose.select._score`), and stepped up until it passes there.
    """
    eff = EFFECTS[name]
    X0, y0, rows = eq._rows(eff.equation)  # noqa: SLF001 - same module family
    ewd = eq.wd_for(eff.equation, wd)
    cols, _cur = _design(name, ewd, eq.ctx, nl)
    if not cols or name == "rail_tilt":
        return None
    grid = eff.grid(wd, eq.ctx)
    # an effect refined between its grid values (Effect.refine) is fitted about where it is
    fit_at = nl if eff.refine is not None else _fitted_at(nl, grid)
    if fit_at is not nl:
        # the selection fits the grid's values only: an effect between them is fitted at
        # the nearest one (BAM's 0.04 rad cogging at the grid's 0.0397 over ~30 pitches of
        # travel, DFKI's over ~90: the column's phase drifts by a quarter to 0.7 of a
        # period, and the planted cogging stated at 2x-4x its exact-pitch limit failed G2
        # with a negative held-out gain; at the exact pitch it gained 0.86-0.88)
        lims = [lim for g in fit_at if (lim := _detect_limit_fitted(
            name, nl, g, cols, X0, y0, rows, ewd, wd, eq, threshold, len(grid))) is not None]
        if not lims:
            return None
        value, basis = min(lims, key=lambda lim: lim[0])
        return value, basis
    return _detect_limit_fitted(name, nl, nl, cols, X0, y0, rows, ewd, wd, eq, threshold,
                                len(grid))


def _fitted_at(nl: Any, grid: list[Any]) -> Any:
    """`nl` itself where it is one of the profiled `grid` values (or the grid has one),
    else the two grid values nearest it (a scalar: the nearest on a log scale, as the
    pitch and velocity grids are spaced; a band: by the distance of its ends)."""
    if len(grid) <= 1 or nl is None:
        return nl
    if isinstance(nl, tuple):
        dist = [abs(g[0] - nl[0]) + abs(g[1] - nl[1]) for g in grid]
    else:
        dist = [abs(np.log(g / nl)) if g > 0 and nl > 0 else abs(g - nl) for g in grid]
    order = np.argsort(dist)
    if dist[order[0]] <= 1e-12 * (1.0 + float(np.max(np.abs(np.ravel(nl))))):
        return nl
    return [grid[j] for j in order[:2]]


def _detect_limit_fitted(name: str, nl: Any, fit_nl: Any, cols: list[FloatArray],
                         X0: FloatArray, y0: FloatArray, rows: np.ndarray, ewd: WeakData,
                         wd: WeakData, eq: Equations, threshold: float, n_grid: int
                         ) -> tuple[float, dict[str, Any]] | None:
    """:func:`_detect_limit` of the effect planted at `nl` (its columns `cols`) and
    fitted at the grid value `fit_nl` (`nl` itself where it is on the grid)."""
    eff = EFFECTS[name]
    fit_cols = cols if fit_nl is nl else _design(name, ewd, eq.ctx, fit_nl)[0]
    X = np.column_stack([X0, *fit_cols])
    k = len(cols) + (1 if n_grid > 1 else 0)
    # the directions a real effect can take: each column with either sign whose
    # coefficient is a valid effect (G1's size function flags a wrong sign): a spring's
    # k > 0 only; a patch, a mass or a gain error either way (the opposite sign is stated
    # apart: the record's own residual may lie along one sign and against the other); a
    # cogging's sine and cosine either way, one effect in any phase (the largest stated)
    dirs: dict[float, list[FloatArray]] = {}
    for j in range(len(cols)):
        for sign in (1.0, -1.0):
            c = np.zeros(max(2, len(cols)))
            c[j] = sign
            if eff.size(eff.params(c, nl, ewd, eq.ctx), ewd, eq.ctx)[0] > 0:
                dirs.setdefault(sign, []).append(sign * cols[j])
    if not dirs:
        return None
    if sum(len(v) for v in dirs.values()) > 2:  # phases: one direction set
        dirs = {1.0: [c for v in dirs.values() for c in v]}
    per = {sign: [_limit_along(name, fit_nl, col, X0, y0, rows, X, k, wd, eq, threshold)
                  for col in v] for sign, v in dirs.items()}
    unreached = 0
    if fit_nl is not nl:
        # between grid values the fitted column's phase drifts against the effect's, by
        # an amount that depends on the effect's own phase: some phases may never pass
        # (BAM kp 400 sin_sin, 0.04 rad fitted at 0.0397: the sine from 0.5 N m, the
        # cosine not at 5 N m, 5 of 8 folds won): the largest over those that do, said
        reached = {sign: [lim for lim in v if not limit_not_reached(lim[1])]
                   for sign, v in per.items()}
        unreached = sum(len(v) - len(reached[sign]) for sign, v in per.items())
        per = {sign: reached[sign] or v for sign, v in per.items()}
    lims = {sign: max(v, key=lambda lim: lim[0]) for sign, v in per.items()}
    value, basis = lims.get(1.0, lims.get(-1.0))
    if len(dirs) == 1 and len(next(iter(dirs.values()))) > 1:
        basis = {**basis, "basis": basis["basis"] + "; the largest over its phase"}
        if unreached and not limit_not_reached(basis):
            basis = {**basis, "note": f"{unreached} of {len(dirs[1.0])} phase directions "
                     "are not named at any size here"
                     + (f"; {basis['note']}" if basis.get("note") else "")}
    if 1.0 in lims and -1.0 in lims:
        basis = {**basis, "opposite_sign": lims[-1.0][0]}
    if fit_nl is not nl:
        basis = {**basis, "fitted_at": _at(fit_nl),
                 "basis": basis["basis"] + "; fitted at the grid value nearest it"}
    return value, basis


def _gates_failed(size: float, floor: float, gain: float, won: int, dbic: float,
                  threshold: float) -> list[str]:
    """Gates G1-G3 as the selection applies them, G2 at the step's `threshold` (the
    first null's maximum or 5 %): the labels of those failed."""
    return [g for g, bad in (
        ("G1 effect size", size < floor),
        ("G2 held out", gain < threshold or won < MIN_FOLDS_WON),
        ("G3 BIC", dbic < MIN_DBIC)) if bad]


def _fit_fails(f: CandidateFit, threshold: float) -> list[str]:
    """:func:`_gates_failed` of a fitted candidate, and G6's range."""
    return (_gates_failed(f.size, f.floor, f.gain, f.folds_won, f.dbic, threshold)
            + (["G6 range"] if not f.physical else []))


def _limit_along(name: str, nl: Any, col: FloatArray, X0: FloatArray, y0: FloatArray,
                 rows: np.ndarray, X: FloatArray, k: int, wd: WeakData, eq: Equations,
                 threshold: float) -> tuple[float, dict[str, Any]]:
    """:func:`_detect_limit` for the effect's part along one projected column `col`."""
    eff = EFFECTS[name]
    Y = np.column_stack([y0, col, y0 + col])

    def quad(sse: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        # |u + theta w|^2 = a + 2 b theta + c theta^2 from |u|^2, |w|^2 and |u + w|^2
        a, c = sse[..., 0], sse[..., 1]
        return a, 0.5 * (sse[..., 2] - a - c), c

    f0, f1 = (quad(_fold_sse_multi(M, Y, rows, eq, eff.equation)) for M in (X0, X))
    c0, c1 = lsq(X0[rows], Y[rows][:, :2]), lsq(X[rows], Y[rows][:, :2])
    r0 = Y[rows][:, :2] - X0[rows] @ c0  # in-sample residuals of y and col
    r1 = Y[rows][:, :2] - X[rows] @ c1
    groups = eq.row_groups(rows) if eff.equation == "cart" else None
    _folds, starts, width = eq.layout(eff.equation)

    def failed(theta: float) -> list[str]:
        with np.errstate(over="ignore", invalid="ignore"):  # an inf scan end fails cleanly
            return failed_at(theta)

    def failed_at(theta: float) -> list[str]:
        # theta * theta, not theta**2: a float power raises OverflowError past 1e154 (a
        # log in the wrong unit scans that far) where the product is inf
        s0 = f0[0] + 2 * theta * f0[1] + theta * theta * f0[2]
        s1 = f1[0] + 2 * theta * f1[1] + theta * theta * f1[2]
        gain = 1.0 - float(s1.sum()) / max(float(s0.sum()), 1e-300)
        won = int(np.count_nonzero(s1 < s0))
        base_res = r0[:, 0] + theta * r0[:, 1]
        n_eff = _n_eff(base_res, groups)
        if eff.equation == "rod":  # as _score counts the rod's overlapping windows
            n_eff = max(n_eff, float(np.count_nonzero(rows)) * (starts[1] - starts[0])
                        / width)
        sse = float(np.sum((r1[:, 0] + theta * r1[:, 1]) ** 2))
        sse0 = float(np.sum(base_res**2))
        dbic = -n_eff * np.log(max(sse, 1e-300) / max(sse0, 1e-300)) - k * np.log(n_eff)
        size, floor, _u = eff.size(params(theta), wd, eq.ctx)
        return _gates_failed(size, floor, gain, won, dbic, threshold)

    def params(theta: float) -> dict[str, float]:
        return eff.params(c1[X0.shape[1]:, 0] + theta * c1[X0.shape[1]:, 1], nl, wd, eq.ctx)

    def in_range(theta: float) -> bool:
        # G6's range: the fitted value, the record's own part along the column included
        p = params(theta)
        return all(lo <= p[k] <= hi for k, (lo, hi) in eff.ranges.items() if k in p)

    def failed_here(theta: float) -> list[str]:
        y = y0 + theta * col
        f = _score(name, nl, X0, y, X, y, rows, eq, wd, k)
        return _gates_failed(f.size, f.floor, f.gain, f.folds_won, f.dbic, threshold)

    perp, res = r0[:, 1], r0[:, 0]
    if not np.any(perp):  # the effect's column lies in the model's (or is zero here)
        return 0.0, {"basis": "not reached: the column adds nothing to the model here",
                     "note": "not detectable at any size"}
    theta0 = float(np.sqrt(threshold * np.dot(res, res) / max(np.dot(perp, perp), 1e-300)))
    # the scan's reference: the 5 %-gain coefficient or G1's floor (every size function
    # is linear in the coefficient), whichever is larger
    unit_size, floor, _u = eff.size(eff.params(c1[X0.shape[1]:, 1] / max(
        float(np.max(np.abs(c1[X0.shape[1]:, 1]))), 1e-300), nl, wd, eq.ctx), wd, eq.ctx)
    theta0 = max(theta0, floor / unit_size if unit_size > 0 else 0.0, 1e-300)
    thetas = theta0 * _MDE_SCAN
    fails = [failed(float(t)) for t in thetas]
    if fails[-1]:
        return round(float(thetas[-1]), 6), {
            "basis": "not reached: " + ", ".join(fails[-1]) + " still fail(s) here",
            "note": "not detectable at or below this value"}
    i = max((j + 1 for j, f in enumerate(fails) if f), default=0)
    lo, hi, why = (float(thetas[i - 1]), float(thetas[i]), fails[i - 1]) if i else (
        0.0, float(thetas[0]), [])
    for _ in range(10 if i else 0):  # bisection to ~0.02 % of the coefficient
        mid = 0.5 * (lo + hi)
        f = failed(mid)
        lo, hi, why = (mid, hi, f) if f else (lo, mid, why)
    while (f := failed_here(hi)) and hi < thetas[-1]:  # the gates' own code decides
        hi, why = hi * _MDE_SCAN[1] / _MDE_SCAN[0], f
    if f:  # still failing at the scan's top: not "from here on"
        return round(hi, 6), {
            "basis": "not reached: " + ", ".join(f) + " still fail(s) here (the gates' "
            "own fit; the scan's closed form passed below it)",
            "note": "not detectable at or below this value"}
    out: dict[str, Any] = {"basis": ("G1-G3 pass from here on (below: " + ", ".join(why)
                                     + ")") if why else "G1-G3 pass at the smallest size "
                           "tried", **({} if why else {"note": "detectable below this"})}
    if not in_range(hi):
        out["note"] = ("G6: the value fitted at this size lies outside the catalogue's "
                       "range (the record's own part along it included): not named")
    elif not all(in_range(float(t)) for t in thetas[thetas > hi]):
        top = float(next(t for t in thetas[thetas > hi] if not in_range(float(t))))
        out["note"] = f"G6: beyond ~{top:.3g} the fitted value leaves the catalogue's range"
    return round(hi, 6), out


@dataclass(frozen=True, slots=True, eq=False)
class _Shooting:
    """What the delay and lag limits (:func:`_shooting_limit`) need beside the weak form.

    Attributes
    ----------
    eq_first : Equations
        The model of the selection's first step (the baseline).
    select_until : float
        End of the selection part [s].
    q : float
        Position quantum of the segment costs [m or rad].
    Fs : (float, float)
        Break-away forces (+, -) [N or N m].
    segment_bound : bool
        The null is the block bootstrap, where G4 also needs the lower 5 % bound of a
        shooting candidate's segment-bootstrapped gain at ``MIN_CV_GAIN``.
    """

    eq_first: Equations
    select_until: float
    q: float
    Fs: tuple[float, float]
    segment_bound: bool


#: The delay and lag limit scans (:func:`_shooting_limit`): ``(ratio, bisections,
#: below)``, the planted sizes from the top of the effect's grid down to G1's floor,
#: geometric, at most `ratio` apart, and `below` steps of 2^(1/2) under it (a delay
#: planted below the floor can still pass: the profile picks the grid value above it,
#: plant2 light-1k N0 seed 100 a 0.75 ms lag as 1.5 ms), then bisections (in ratio)
#: between the first size that fails and the one above it.
#: The diagnosis states the coarse one (steps of at most 2x: with the grid to 50 ms the
#: top and the floor alone were 4.7x apart on BAM's kp 400 ``sin_time_square`` run, both
#: passed, and 3-5 samples between them planted were not named; 3x steps (37, 17, 7.9 ms
#: on BAM) missed the pools' bands, kp 800's 21-33 ms; 2x checks 4 sizes on BAM, 6 on
#: EMPS's 1 kHz log, where the diagnosis took ~25 % longer, 2.1 -> 2.6 s CPU);
#: :func:`detection_limit` scans in steps of 2^(1/2), every size checked, and bisects to
#: ~4 %.
_SHOOT_COARSE = (2.0, 3, 0)
_SHOOT_FINE = (2.0**0.5, 3, 2)


def _planted_command(wd: WeakData, name: str, size: float) -> FloatArray:
    """The record's current with an input-path effect of `size` [s] concealed in it, each
    pooled piece on its own: ``u(t + d)`` (linear between samples, the last value held)
    conceals a delay ``d``, as ``benchmarks/diagnose/planted.py`` does; ``u + tau du/dt``
    (central differences) a first-order lag ``tau`` (the catalogue's lag of it returns
    ``u`` to first order; its exact discrete inverse has a pole near -1: it rings)."""
    def planted(seg: FloatArray) -> FloatArray:
        if name == "actuator_delay":
            k = np.arange(seg.size, dtype=np.float64)
            return np.interp(k + size / wd.dt, k, seg)
        return seg + size * np.gradient(seg, wd.dt) if seg.size > 1 else seg

    return per_piece(wd, np.asarray(wd.i, dtype=np.float64), planted)


def _shooting_fails(name: str, w: WeakData, eq: Equations, shoot: _Shooting,
                    threshold: float) -> tuple[list[str], CandidateFit]:
    """The gates `name`'s profile fails on the planted record `w` (see
    :func:`_shooting_limit`), on top of `eq`'s accepted effects, and its fit."""
    e = build_equations(w, eq.ctx.mech, eq.accepted, select_until=shoot.select_until,
                        Fc=eq.ctx.Fc)
    f = fit_one(name, w, e, select_until=shoot.select_until, q=shoot.q, Fs=shoot.Fs)
    bound = shoot.segment_bound and (f.ci_low is None or f.ci_low < MIN_CV_GAIN)
    return _fit_fails(f, threshold) + (["G4 segment bound"] if bound else []), f


def _lost_findings(w: WeakData, eq: Equations, shoot: _Shooting, threshold: float
                   ) -> list[str]:
    """The accepted effects of `eq` that no longer pass G1-G3 and G6 at their own step
    (G2 at `threshold`) on the planted record `w`: each refitted on the model of the
    effects accepted before it."""
    lost = []
    for k, fit in enumerate(eq.accepted):
        e = build_equations(w, eq.ctx.mech, eq.accepted[:k], select_until=shoot.select_until,
                            Fc=eq.ctx.Fc)
        f = fit_one(fit.effect, w, e, select_until=shoot.select_until, q=shoot.q,
                    Fs=shoot.Fs)
        if _fit_fails(f, threshold):
            lost.append(fit.effect)
    return lost


def _shooting_limit(name: str, wd: WeakData, eq: Equations, shoot: _Shooting,
                    threshold: float, scan: tuple[float, int, int] = _SHOOT_COARSE
                    ) -> dict[str, Any]:
    """``minimum_detectable`` of the delay or the lag: the smallest planted size [s] from
    which on, up to the top of the effect's grid, its multiple-shooting profile passes
    G1-G3 as the selection scores it.

    The effect is concealed in the record's own command (:func:`_planted_command`), the
    weak form built again on it with the accepted effects (the baseline's timing column
    takes up what it can of a delay, as on a planted record) and the candidate alone
    profiled (:func:`fricq.diagnose.select.fit_one`: segment costs, each fold's pick on
    the other folds, G2 at `threshold` and ``MIN_FOLDS_WON``, G3 on the segment count,
    G1 on the picked value, the catalogue's range; under the block bootstrap also G4's
    segment bound). It must pass on the accepted model and, where a finding of the
    record no longer passes its own gates at its step with the effect planted
    (:func:`_lost_findings`), on the selection's first-step model (``shoot.eq_first``)
    too: a delay planted into BAM's kp 400 ``sin_time_square`` run, whose first step
    accepts a load-dependent friction, passed at 1.5 log samples on top of that friction,
    but 3 and 4 samples hid the friction (nothing named at all) and failed G3 against the
    baseline alone; in the pools of two runs at kp 200 and 800 the friction survived and
    5 samples planted were named.
    The scan (`scan`, :data:`_SHOOT_COARSE`) runs down from the grid's top to the first
    size that fails and bisects above it; G1's floor is its bottom. The pick at the limit
    is stated (``fitted``): the profile reads the record's own timing too. Where the top
    fails but a size below it passes, the limit is that band's lower end and ``up_to``
    [s] its upper one (bisected): on BAM's pools of kp 200 and 400 a delay of 7 log
    samples (37 ms, the grid reaching G6's 50 ms) planted failed G2 while 3-5 passed.
    """
    eff = EFFECTS[name]
    key = eff.parameters[0]
    if name in {f.effect for f in eq.accepted}:
        return {"unit": "s", "basis": "found on this record"}
    grid = eff.grid(wd, eq.ctx)
    # the top: the grid's last value with one above it inside G6's range (the grid ends
    # one beyond the range; a size planted at the range's last value is picked beyond it
    # as often as not, which G6 refuses)
    vals = [float(eff.params(np.zeros(0), nl, wd, eq.ctx)[key]) for nl in grid]
    inside = [v for v in vals if v <= eff.ranges[key][1]]
    top = inside[-2] if len(inside) > 1 else vals[0]
    floor = float(eff.size(eff.params(np.zeros(0), grid[0], wd, eq.ctx), wd, eq.ctx)[1])

    def fails(size: float) -> tuple[list[str], CandidateFit]:
        w = replace(wd, i=_planted_command(wd, name, size))
        bad, f = _shooting_fails(name, w, eq, shoot, threshold)
        if bad or not eq.accepted:
            return bad, f
        # the accepted model is reached only while the record's findings survive the
        # planted effect; a lost one leaves the delay to pass on the baseline alone
        lost = _lost_findings(w, eq, shoot, threshold)
        if not lost:
            return [], f
        bad, f0 = _shooting_fails(name, w, shoot.eq_first, shoot, threshold)
        where = f" on the baseline ({', '.join(lost)} lost with it planted)"
        return [g + where for g in bad], f0 if bad else f

    form = "u(t + d)" if name == "actuator_delay" else "u + tau du/dt"
    basis = f"planted in the command ({form}) and profiled by held-out multiple shooting"
    gates = "G1-G3, G6" + (" and G4's segment bound" if shoot.segment_bound else "")
    ratio, n_bisect, below = scan
    n_sizes = 2 + int(np.floor(np.log(top / floor) / np.log(ratio) - 1e-9))
    sizes = list(np.geomspace(top, floor, max(n_sizes, 2))) if top > floor else [top]
    sizes += [floor * 2.0 ** (-0.5 * j) for j in range(1, below + 1)]
    why, fit = fails(top)
    up_to, why_up, start = top, why, 1
    if why:  # the top fails: the band below it, if a size of the scan passes
        start = 0
        for k in range(1, len(sizes)):
            bad, fit = fails(sizes[k])
            if not bad:
                start = k + 1
                break
        if not start:
            return {key: round(top, 6), "unit": "s", "basis": f"{basis}; not reached: "
                    + ", ".join(why) + " still fail(s) at the grid's top and below it",
                    "note": "not detectable at or below this value"}
        hi, up_to = sizes[start - 2], sizes[start - 1]
        for _ in range(n_bisect):
            mid = float(np.sqrt(hi * up_to))
            bad = fails(mid)[0]
            hi, up_to, why_up = (mid, up_to, bad) if bad else (hi, mid, why_up)
    passed, fit_pass, lo = sizes[start - 1], fit, None
    for size in sizes[start:]:
        why, fit = fails(size)
        if why:
            lo, why_lo = size, why
            break
        passed, fit_pass = size, fit
    if lo is None:
        text = (f"{basis}: {gates} pass down to G1's floor" if not below else
                f"{basis}: {gates} pass down to {2.0 ** (-0.5 * below):.2g} x G1's floor")
        if not below:
            text += (" (below it a smaller one may pass at the grid value above the "
                     "floor: detection_limit scans there)")
    else:
        for _ in range(n_bisect):
            mid = float(np.sqrt(lo * passed))
            bad, f = fails(mid)
            if bad:
                lo, why_lo = mid, bad
            else:
                passed, fit_pass = mid, f
        text = (f"{basis}: {gates} pass from here on to the grid's top (below: "
                + ", ".join(why_lo) + ")")
    out = {key: round(float(passed), 6), "unit": "s", "basis": text,
           "fitted": round(float(fit_pass.params[key]), 6), "grid_top": round(top, 6)}
    if up_to < top:  # a band: longer ones planted fail (the grid reaches G6's 50 ms)
        out["basis"] = text.replace("the grid's top", f"{up_to:.3g} s") + (
            f"; above {up_to:.3g} s: " + ", ".join(why_up))
        out["up_to"] = round(float(up_to), 6)
    return out
