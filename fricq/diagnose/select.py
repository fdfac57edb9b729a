"""Forward selection over the catalogue with the gates of DIAGNOSE.md 3.4.

One *step* fits every candidate effect on top of the currently accepted ones, on the
selection part of the record (the final held-out blocks are never seen here): weak-form
least squares for the linear parameters, a grid profile for the nonlinear one, then hv-block
cross-validation (8 contiguous folds with a gap of one window), and a BIC on the effective
sample size. The parametric-bootstrap gate (G4) runs the identical step on records simulated
from the accepted model and lives in :mod:`fricq.diagnose.pipeline`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from fricq._typing import FloatArray
from fricq.diagnose.catalogue import DDPHI, EFFECTS, SHOOTING, Context
from fricq.diagnose.residuals import WeakData, rod_windows
from fricq.diagnose.shooting import CartModel, kstep_errors, no_force, segment_starts
from fricq.rig import Mechanics

__all__ = ["CandidateFit", "Equations", "N_FOLDS", "build_equations", "cart_model", "fit_one",
           "run_step", "slide_segments", "stick_breakaway_segments"]

#: Multiple-shooting horizon for the delay and lag profiles [samples at 1 kHz: 60 ms].
SHOOT_S = 0.06
#: Per-segment cost cap [counts^2]: one mispredicted stop must not decide a profile.
COST_CAP = 25.0

N_FOLDS = 8
#: Effects whose profiled value must lie inside its grid (G6).
EDGE_CHECKED = ("stribeck", "cogging")
MIN_CV_GAIN = 0.05
MIN_FOLDS_WON = 6
MIN_DBIC = 10.0
#: Stick before, and slide after, the break-away of a presliding segment [s].
PRESLIDE_PRE_S = 0.2
PRESLIDE_POST_S = 0.05


@dataclass(frozen=True, slots=True, eq=False)
class CandidateFit:
    """One candidate effect fitted on top of the accepted model.

    Attributes
    ----------
    effect : str
        Catalogue name.
    nl : object
        Profiled nonlinear value (None without one).
    params : dict
        Public parameters [SI].
    coef : ndarray
        Its linear coefficients (the baseline's are not included).
    gain : float
        Cross-validated relative SSE reduction of its equation [-].
    folds_won : int
        Folds whose held-out SSE fell.
    dbic : float
        BIC(baseline) - BIC(with the term) on the effective sample size (> 0 favours it).
    size, floor : float
        Effect size and its practical floor (gate G1), in `unit`.
    unit : str
        Unit of the effect size.
    """

    effect: str
    nl: Any
    params: dict[str, float]
    coef: FloatArray
    gain: float
    folds_won: int
    dbic: float
    size: float
    floor: float
    unit: str

    at_edge: bool = False

    @property
    def physical(self) -> bool:
        """Gate G6: sign and range plausible (the size function flags a wrong sign), and a
        profiled parameter inside its grid (at the edge it is not identified: the record
        does not sample both sides of it, DIAGNOSE.md 3.6)."""
        if self.size < 0 or self.at_edge:
            return False
        ranges = EFFECTS[self.effect].ranges
        return all(lo <= self.params[k] <= hi for k, (lo, hi) in ranges.items()
                   if k in self.params)

    def gates(self) -> dict[str, bool]:
        """Gates G1, G2, G3 and G6 (G4 is decided against the bootstrap)."""
        return {"effect_size": bool(self.size >= self.floor),
                "cross_validation": bool(self.gain >= MIN_CV_GAIN
                                         and self.folds_won >= MIN_FOLDS_WON),
                "information_criterion": bool(self.dbic >= MIN_DBIC),
                "physics": bool(self.physical)}

    def passes(self) -> bool:
        """All gates but the bootstrap."""
        return all(self.gates().values())


@dataclass(frozen=True, slots=True, eq=False)
class Equations:
    """Weak-form rows of the accepted model.

    Attributes
    ----------
    ctx : Context
        Mechanics, baseline Coulomb level and the accepted model's current.
    cart_y, rod_y : ndarray, shape (n_win,)
        Targets of the cart and rod rows.
    cart_X, rod_X : ndarray, shape (n_win, p)
        Columns of the accepted model (baseline friction first).
    cart_rows, rod_rows : ndarray of bool, shape (n_win,)
        Rows used for selection.
    folds : ndarray of int, shape (n_win,)
        Fold of each row (-1: not in the selection part).
    width : int
        Window length [samples], the CV gap.
    rod_wd : WeakData
        The long windows of the rod equation; ``rod_*`` rows refer to them.
    rod_folds : ndarray of int
        Fold of each rod row.
    """

    ctx: Context
    cart_y: FloatArray
    rod_y: FloatArray
    cart_X: FloatArray
    rod_X: FloatArray
    cart_rows: np.ndarray
    rod_rows: np.ndarray
    folds: np.ndarray
    starts: np.ndarray
    width: int
    rod_wd: WeakData | None = None
    rod_folds: np.ndarray | None = None
    accepted: tuple[CandidateFit, ...] = field(default=())

    def layout(self, equation: str) -> tuple[np.ndarray, np.ndarray, int]:
        """``(folds, starts, width)`` of the rows of `equation`."""
        if equation == "rod" and self.rod_wd is not None and self.rod_folds is not None:
            return self.rod_folds, self.rod_wd.starts, self.rod_wd.width
        return self.folds, self.starts, self.width

    def wd_for(self, equation: str, wd: WeakData) -> WeakData:
        """The windows of `equation` (the rod's long ones, or `wd`)."""
        return self.rod_wd if equation == "rod" and self.rod_wd is not None else wd

    def base_coef(self, equation: str) -> FloatArray:
        """Least-squares coefficients of the accepted model on the selection rows."""
        X, y, rows = self._rows(equation)
        return np.linalg.lstsq(X[rows], y[rows], rcond=None)[0]

    def _rows(self, equation: str) -> tuple[FloatArray, FloatArray, np.ndarray]:
        if equation == "cart":
            return self.cart_X, self.cart_y, self.cart_rows
        return self.rod_X, self.rod_y, self.rod_rows

    def residual(self, equation: str, rows: np.ndarray | None = None) -> FloatArray:
        """Weak residual of the accepted model on `rows` (default: its selection rows)."""
        X, y, sel = self._rows(equation)
        rows = sel if rows is None else rows
        return np.asarray(y[rows] - X[rows] @ self.base_coef(equation), dtype=np.float64)


def build_equations(wd: WeakData, mech: Mechanics, accepted: Sequence[CandidateFit], *,
                    select_until: float, Fc: float | None = None) -> Equations:
    """Weak rows of the baseline plus `accepted`, and the folds of the selection part.

    Parameters
    ----------
    wd : WeakData
        Windows of the record.
    mech : Mechanics
        Nominal mechanics.
    accepted : sequence of CandidateFit
        Effects accepted so far, in order.
    select_until : float
        Windows ending after this time [s] are held out of selection.
    Fc : float, optional
        Baseline Coulomb level [N] (default: fitted on the clean-slide rows).
    """
    # asymmetric Coulomb and a viscous term, as resisting forces (the Karnopp baseline)
    base = [wd.project((wd.v > 0).astype(float)), -wd.project((wd.v < 0).astype(float)),
            wd.project(wd.v)]
    end_t = wd.t[np.minimum(wd.starts + wd.width, wd.t.size - 1)]
    in_sel = end_t <= select_until
    if Fc is None:
        X0 = np.column_stack(base)
        y0 = wd.cart_target(mech)
        rows = wd.slide & in_sel
        c0 = np.linalg.lstsq(X0[rows], y0[rows], rcond=None)[0]
        Fc = float(0.5 * (abs(c0[0]) + abs(c0[1])))
    ctx = Context(mech=mech, Fc=Fc, current=wd.i)
    rwd = rod_windows(wd)
    rod_cols = [rwd.project(np.ones_like(wd.x))]
    for fit in accepted:
        is_rod = EFFECTS[fit.effect].equation == "rod"
        cols, cur = _design(fit.effect, rwd if is_rod else wd, ctx, fit.nl)
        if cur is not None:
            ctx = Context(mech=mech, Fc=Fc, current=cur)
        (rod_cols if is_rod else base).extend(cols)
    rod_end = rwd.t[np.minimum(rwd.starts + rwd.width, rwd.t.size - 1)]
    rod_sel = rod_end <= select_until
    return Equations(ctx=ctx, cart_y=wd.cart_target(mech, ctx.current),
                     rod_y=rwd.rod_target(mech), cart_X=np.column_stack(base),
                     rod_X=np.column_stack(rod_cols), cart_rows=wd.slide & in_sel,
                     rod_rows=rod_sel, folds=_folds(in_sel), starts=wd.starts,
                     width=wd.width, rod_wd=rwd, rod_folds=_folds(rod_sel),
                     accepted=tuple(accepted))


def _folds(sel: np.ndarray) -> np.ndarray:
    idx = np.flatnonzero(sel)
    folds = np.full(sel.size, -1)
    if idx.size:
        folds[idx] = np.minimum(N_FOLDS - 1, np.arange(idx.size) * N_FOLDS // idx.size)
    return folds


def _fold_sse(X: FloatArray, y: FloatArray, rows: np.ndarray, eq: Equations,
              equation: str = "cart") -> FloatArray:
    folds, starts, width = eq.layout(equation)
    out = np.zeros(N_FOLDS)
    for f in range(N_FOLDS):
        test = rows & (folds == f)
        if not np.any(test):
            continue
        t0, t1 = starts[test].min(), starts[test].max()
        train = rows & ((starts < t0 - width) | (starts > t1 + width))
        beta = np.linalg.lstsq(X[train], y[train], rcond=None)[0]
        out[f] = float(np.sum((y[test] - X[test] @ beta) ** 2))
    return out


def _n_eff(resid: FloatArray) -> float:
    r = resid - resid.mean()
    rho = float(np.dot(r[1:], r[:-1]) / max(np.dot(r, r), 1e-300))
    rho = min(max(rho, 0.0), 0.999)
    return max(10.0, resid.size * (1.0 - rho) / (1.0 + rho))


def _design(name: str, wd: WeakData, ctx: Context, nl: Any
            ) -> tuple[list[FloatArray], FloatArray | None]:
    signals, cur = EFFECTS[name].design(wd, ctx, nl)
    kernel = "ddphi" if name in DDPHI else "phi"
    return [wd.project(sig, kernel) for sig in signals], cur


def _symmetric(X: FloatArray) -> FloatArray:
    # the baseline with one Coulomb level for both directions (columns 0 and 1 merged)
    return np.column_stack([X[:, 0] + X[:, 1], X[:, 2:]])


def _fit_candidate(name: str, wd: WeakData, eq: Equations) -> CandidateFit:
    eff = EFFECTS[name]
    X0, y0, rows = eq._rows(eff.equation)  # noqa: SLF001 - same module family
    if name == "rail_tilt":
        # on cart data a constant force is exactly the Coulomb asymmetry: test the
        # asymmetric baseline against a symmetric one and read the offset from it
        return _score(name, None, _symmetric(X0), y0, X0, y0, rows, eq, wd, 1)
    best: tuple[float, Any, FloatArray, FloatArray, list[FloatArray]] | None = None
    ewd = eq.wd_for(eff.equation, wd)
    for nl in eff.grid(wd, eq.ctx):
        cols, cur = _design(name, ewd, eq.ctx, nl)
        y = wd.cart_target(eq.ctx.mech, cur) if cur is not None else y0
        X = np.column_stack([X0, *cols]) if cols else X0
        coef, *_ = np.linalg.lstsq(X[rows], y[rows], rcond=None)
        sse = float(np.sum((y[rows] - X[rows] @ coef) ** 2))
        if best is None or sse < best[0]:
            best = (sse, nl, X, y, cols)
    assert best is not None
    _sse, nl, X, y, cols = best
    k = len(cols) + (1 if len(eff.grid(wd, eq.ctx)) > 1 else 0)
    return _score(name, nl, X0, y0, X, y, rows, eq, wd, k)


def _score(name: str, nl: Any, X0: FloatArray, y0: FloatArray, X: FloatArray, y: FloatArray,
           rows: np.ndarray, eq: Equations, wd: WeakData, k: int) -> CandidateFit:
    eff = EFFECTS[name]
    coef = np.linalg.lstsq(X[rows], y[rows], rcond=None)[0]
    sse = float(np.sum((y[rows] - X[rows] @ coef) ** 2))
    base_res = y0[rows] - X0[rows] @ np.linalg.lstsq(X0[rows], y0[rows], rcond=None)[0]
    sse0 = float(np.sum(base_res**2))
    f0 = _fold_sse(X0, y0, rows, eq, eff.equation)
    f1 = _fold_sse(X, y, rows, eq, eff.equation)
    gain = 1.0 - float(f1.sum()) / max(float(f0.sum()), 1e-300)
    won = int(np.count_nonzero(f1 < f0))
    n_eff = _n_eff(base_res)
    if eff.equation == "rod":
        # 1 s windows at a 50 ms stride: lag-1 correlation is ~1 by construction, so count
        # the non-overlapping windows instead
        _f, starts, width = eq.layout("rod")
        n_eff = max(n_eff, float(np.count_nonzero(rows)) * (starts[1] - starts[0]) / width)
    dbic = -n_eff * np.log(max(sse, 1e-300) / max(sse0, 1e-300)) - k * np.log(n_eff)
    extra = coef[X0.shape[1]:] if name != "rail_tilt" else coef[:2]
    params = eff.params(extra, nl, wd, eq.ctx)
    size, floor, unit = eff.size(params, wd, eq.ctx)
    grid = eff.grid(wd, eq.ctx)
    edge = name in EDGE_CHECKED and len(grid) > 2 and (nl == grid[0] or nl == grid[-1])
    return CandidateFit(effect=name, nl=nl, params=params, coef=extra, gain=gain,
                        folds_won=won, dbic=float(dbic), size=size, floor=floor, unit=unit,
                        at_edge=bool(edge))


def cart_model(eq: Equations, wd: WeakData, *, Fs: tuple[float, float] = (0.0, 0.0),
               current: FloatArray | None = None) -> CartModel:
    """The accepted model's cart equation for multiple shooting.

    Parameters
    ----------
    eq : Equations
        The accepted model (its least-squares coefficients are used).
    wd : WeakData
        The record.
    Fs : (float, float)
        Break-away forces (+, -) [N]; raised to the Coulomb level when lower.
    current : ndarray, optional
        Replace the applied current [A] (a delay or lag candidate).
    """
    c = eq.base_coef("cart")
    rod = eq.base_coef("rod")
    j, jr = 3, 1
    signals: list[tuple[float, FloatArray]] = []
    kw: dict[str, float] = {}
    for fit in eq.accepted:
        eff = EFFECTS[fit.effect]
        sig, _cur = eff.design(wd, eq.ctx, fit.nl)
        if eff.equation == "rod":
            kw["pivot_c"] = float(rod[jr])
            jr += len(sig)
            continue
        if fit.effect == "force_constant_error":
            kw["beta_scale"] = 1.0 - float(c[j])
        elif fit.effect == "payload_mass":
            kw["delta_M"] = float(c[j])
        elif fit.effect == "presliding":
            kw["sigma0"] = float(fit.nl)
        else:
            signals.extend((float(c[j + q]), s) for q, s in enumerate(sig))
        j += len(sig)

    def extra(x: FloatArray, _v: FloatArray, k: np.ndarray) -> FloatArray:
        out = np.zeros_like(x)
        for coef, sig in signals:
            out += coef * sig[k]
        return out

    Fc_pos, Fc_neg = max(float(c[0]), 0.0), max(float(c[1]), 0.0)
    return CartModel(Fc_pos=Fc_pos, Fc_neg=Fc_neg, Fv=float(c[2]),
                     Fs_pos=max(Fs[0], Fc_pos), Fs_neg=max(Fs[1], Fc_neg),
                     current=eq.ctx.current if current is None else current,
                     extra=extra if signals else no_force, **kw)


def slide_segments(wd: WeakData, horizon: int, *, t0: float, t1: float,
                   v_min: float = 0.01) -> np.ndarray:
    """Non-overlapping segment starts in ``[t0, t1]`` where the cart slides throughout."""
    st = segment_starts(wd, horizon, t0=t0, t1=t1)
    keep = [np.min(np.abs(wd.v[s:s + horizon])) > v_min
            and abs(np.sum(np.sign(wd.v[s:s + horizon]))) == horizon for s in st]
    return st[np.asarray(keep, dtype=bool)]


def _segment_costs(wd: WeakData, eq: Equations, model: CartModel, starts: np.ndarray,
                   horizon: int, q: float) -> FloatArray:
    y, y_hat = kstep_errors(wd, eq.ctx.mech, model, starts, horizon)
    return np.minimum(np.mean((y - y_hat) ** 2, axis=1) / q**2, COST_CAP)


def stick_breakaway_segments(wd: WeakData, *, t0: float, t1: float, v_min: float = 0.01
                             ) -> tuple[np.ndarray, int]:
    """Segments of :data:`PRESLIDE_PRE_S` of stick ending in a break-away, in ``[t0, t1]``.

    Stick is ``|v| <= v_min`` throughout (the Karnopp model's resolution); each segment
    runs on for :data:`PRESLIDE_POST_S` into the slide that follows, so it holds the
    force build-up inside stick and the break-away itself.

    Returns
    -------
    starts : ndarray of int
        First sample of each segment.
    horizon : int
        Segment length [samples].
    """
    pre = int(round(PRESLIDE_PRE_S / wd.dt))
    horizon = pre + int(round(PRESLIDE_POST_S / wd.dt))
    fast = np.abs(wd.v) > v_min
    onsets = np.flatnonzero(np.diff(fast.astype(np.int8)) == 1) + 1
    k0 = max(25, int(np.searchsorted(wd.t, t0)))
    k1 = int(np.searchsorted(wd.t, t1)) - horizon
    keep = [s - pre for s in onsets if k0 <= s - pre <= k1 and not fast[s - pre:s].any()]
    return np.asarray(keep, dtype=int), horizon


def _fit_shooting(name: str, wd: WeakData, eq: Equations, *, select_until: float,
                  q: float, Fs: tuple[float, float]) -> CandidateFit:
    eff = EFFECTS[name]
    if name == "presliding":
        # stick rows: the Karnopp model holds the cart still until break-away, LuGre
        # bristles let it creep by F/sigma0 (DIAGNOSE.md 2, "Pre-sliding")
        starts, horizon = stick_breakaway_segments(wd, t0=0.0, t1=select_until)
        base_model = cart_model(eq, wd, Fs=Fs)
        models = []
    else:
        horizon = max(10, int(round(SHOOT_S / wd.dt)))
        starts = slide_segments(wd, horizon, t0=0.0, t1=select_until)
        base_model = cart_model(eq, wd, Fs=Fs)
        models = [cart_model(eq, wd, Fs=Fs, current=eff.design(wd, eq.ctx, nl)[1])
                  for nl in eff.grid(wd, eq.ctx)]
    grid = eff.grid(wd, eq.ctx)
    if starts.size < 2:
        params = eff.params(np.zeros(0), grid[-1], wd, eq.ctx)
        size, floor, unit = eff.size(params, wd, eq.ctx)
        return CandidateFit(effect=name, nl=grid[-1], params=params, coef=np.zeros(0),
                            gain=0.0, folds_won=0, dbic=0.0, size=size, floor=floor,
                            unit=unit)
    folds = np.minimum(N_FOLDS - 1, np.arange(starts.size) * N_FOLDS // max(starts.size, 1))
    base = _segment_costs(wd, eq, base_model, starts, horizon, q)
    if name == "presliding":
        # the whole sigma0 profile in one run: every segment once per grid value
        s0 = np.repeat(np.asarray(grid, dtype=float), starts.size)
        costs = _segment_costs(wd, eq, replace(base_model, sigma0=s0),
                               np.tile(starts, len(grid)), horizon, q
                               ).reshape(len(grid), starts.size)
    else:
        costs = np.array([_segment_costs(wd, eq, m, starts, horizon, q) for m in models])
    test_new, test_old = np.zeros(N_FOLDS), np.zeros(N_FOLDS)
    for f in range(N_FOLDS):
        train, test = folds != f, folds == f
        pick = int(np.argmin(costs[:, train].sum(axis=1)))
        test_new[f], test_old[f] = costs[pick, test].sum(), base[test].sum()
    best = int(np.argmin(costs.sum(axis=1)))
    n_seg = max(starts.size, 2)
    sse, sse0 = float(costs[best].sum()), float(base.sum())
    dbic = -n_seg * np.log(max(sse, 1e-300) / max(sse0, 1e-300)) - np.log(n_seg)
    params = eff.params(np.zeros(0), grid[best], wd, eq.ctx)
    size, floor, unit = eff.size(params, wd, eq.ctx)
    return CandidateFit(effect=name, nl=grid[best], params=params, coef=np.zeros(0),
                        gain=1.0 - float(test_new.sum()) / max(float(test_old.sum()), 1e-300),
                        folds_won=int(np.count_nonzero(test_new < test_old)),
                        dbic=float(dbic), size=size, floor=floor, unit=unit)


def run_step(wd: WeakData, eq: Equations, *, select_until: float, q: float,
             Fs: tuple[float, float] = (0.0, 0.0)) -> dict[str, CandidateFit]:
    """Fit every detectable, not yet accepted effect on top of `eq`.

    Returns
    -------
    dict of str to CandidateFit
        In catalogue order.
    """
    done = {f.effect for f in eq.accepted}
    return {name: fit_one(name, wd, eq, select_until=select_until, q=q, Fs=Fs)
            for name, eff in EFFECTS.items() if eff.detectable and name not in done}


def fit_one(name: str, wd: WeakData, eq: Equations, *, select_until: float, q: float,
            Fs: tuple[float, float] = (0.0, 0.0)) -> CandidateFit:
    """Fit one effect on top of `eq` (weak form; multiple shooting for delay, lag, presliding)."""
    if name in SHOOTING or name == "presliding":
        return _fit_shooting(name, wd, eq, select_until=select_until, q=q, Fs=Fs)
    return _fit_candidate(name, wd, eq)
