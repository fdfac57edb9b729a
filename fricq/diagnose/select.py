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
from fricq.diagnose.catalogue import DDPHI, EFFECTS, RIGID_CREEP_SHARE, SHOOTING, Context
from fricq.diagnose.residuals import WeakData, rod_windows, within_pieces
from fricq.diagnose.shooting import CartModel, kstep_errors, segment_starts
from fricq.rig import Mechanics

__all__ = ["CandidateFit", "Equations", "N_FOLDS", "build_equations", "cart_model",
           "fit_candidate_multi", "fit_one", "heldout_sse", "lsq",
           "presliding_given_input", "rod_free_params", "rod_free_target", "run_step",
           "shooting_horizon", "slide_segments", "stick_breakaway_segments", "weak_form"]

#: Multiple-shooting horizon for the delay and lag profiles [samples at 1 kHz: 60 ms].
SHOOT_S = 0.06
#: ... and at least this many log samples (see :func:`shooting_horizon`). Not longer on a
#: slow log: on BAM's 189 Hz records 20 or 30 samples (106, 159 ms) left a planted 2-3
#: sample delay below gates G2/G3 as 11 did (fewer segments: 26-31 against 55-62).
SHOOT_MIN_SAMPLES = 10
#: Per-segment cost cap [counts^2]: one mispredicted stop must not decide a profile.
COST_CAP = 25.0
#: The delay and lag profiles' cap [counts^2] (12 x the quantisation floor): on an
#: independent plant the capped *mean* at 25 was decided by the 1-2 % of segments the
#: Karnopp predictor mispredicts near a stop, which any low-pass of the current "helps"
#: (a 2-sample lag won 8/8 folds on a null whose median cost sat at the floor).
SHOOT_CAP = 1.0

N_FOLDS = 8
#: Baseline columns of the cart equation: Coulomb +/-, viscous +/- (per direction) and
#: the sub-sample timing of the current (a nuisance column, see build_equations).
N_BASE = 5
#: Consecutive shooting segments per block of the segment bootstrap.
SEGMENT_BLOCK = 5
#: Effects whose profiled value must lie inside its grid (G6).
EDGE_CHECKED = ("stribeck", "cogging")
MIN_CV_GAIN = 0.05
MIN_FOLDS_WON = 6
MIN_DBIC = 10.0
#: Samples before a shooting segment that must lie in its record (pooled records): the
#: settling lead of :func:`fricq.diagnose.shooting.segment_starts`. A longer shift of the
#: current (the delay grid's reach: 57 samples at 1 kHz) holds the piece's first value
#: there, as at a record's start, never the run before (``residuals.per_piece``).
SEGMENT_LEAD = 25
#: Stick before, and slide after, the break-away of a presliding segment [s].
PRESLIDE_PRE_S = 0.2
PRESLIDE_POST_S = 0.05
#: Fixed-point steps of the motor-side mass at each profiled gap width: the weak form's
#: mass column read with the gap's current (the mass column alone read 0.12 kg for the
#: light rig's 0.19 kg behind a gap open a third of the time; its width, tied to the
#: crossing time through m_b w, then came out 1.5-2x too wide).
GAP_MASS_STEPS = 2
#: How far [CV gain] a gap width's weak-form fit may fall below the motor-side mass
#: alone before the weak form refutes that width (the 2-point tie of
#: ``pipeline.TIE_GAIN``): on the heavy rig, where the mass alone leaves 1.9 % of the
#: baseline's held-out SSE, the true width's gap current costs 0.7 points (0.974 against
#: 0.981, plant2 heavy-500 S11 seed 103), and "no worse at all" refused it.
GAP_WEAK_TIE = 0.02
#: Grid values (best first) that an effect with ``Effect.refine`` is refined about. Where
#: the profile is narrower than the grid's step the grid's own SSEs are side lobes and the
#: best one need not bracket the optimum: DFKI with a 0.04 rad cogging concealed in
#: cosine phase, 125 periods of travel, ranks the grid's 0.0368 above 0.0397 (the
#: best alone refined between 0.0341 and 0.0397 and missed it); in the opposite phase
#: the record's own 0.0158 first and 0.0429 second.
REFINE_TOP = 2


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
    #: False when the estimate is not stable under the log's own sampling (see
    #: :func:`fricq.diagnose.pipeline.current_sampling`): not identified from this log (G6)
    identified: bool = True
    #: lower 5 % bound of the held-out gain over a block bootstrap of the segments
    #: (shooting candidates only; None otherwise)
    ci_low: float | None = None
    #: the candidates whose own model it beats held out by multiple shooting (backlash:
    #: payload_mass and force_constant_error, which the weak form cannot order against
    #: it; see :func:`fricq.diagnose.pipeline._prefer_nesting`)
    beats: tuple[str, ...] = ()

    @property
    def physical(self) -> bool:
        """Gate G6: sign and range plausible (the size function flags a wrong sign), and a
        profiled parameter inside its grid (at the edge it is not identified: the record
        does not sample both sides of it, DIAGNOSE.md 3.6)."""
        if self.size < 0 or self.at_edge or not self.identified:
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
    #: the recording's own cart target, when `cart_y` is a bootstrap replicate of it
    target0: FloatArray | None = None
    #: pooled records: the first sample of each piece (``WeakData.pieces``), else None
    pieces: np.ndarray | None = None

    def row_groups(self, rows: np.ndarray) -> np.ndarray | None:
        """The piece (record part) of each cart row in `rows` of pooled records, else
        None: their residuals' correlation does not carry from one run into the next."""
        if self.pieces is None:
            return None
        return np.searchsorted(self.pieces, self.starts[rows], side="right") - 1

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
        return lsq(X[rows], y[rows])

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
    # asymmetric Coulomb and viscous terms, as resisting forces (the Karnopp baseline, per
    # direction: the seed's rig has Fv+ = 30, Fv- = 25 N s/m, and one viscous column
    # left that difference in the residual as missing physics)
    pos, neg = (wd.v > 0).astype(float), (wd.v < 0).astype(float)
    # the current's sub-sample timing (the command's hold, an unstated current loop) is
    # not known from the rig file: a column along beta di absorbs it. On the independent
    # plant a 0.3 ms current loop otherwise left a residual that Stribeck (delta_F 1.4 N
    # on a 0.5 N rig) fitted; with it the baseline recovered Fc and Fv to 1-2 %.
    di = mech.beta * np.concatenate([[0.0], np.diff(wd.i)])
    base = [wd.project(pos), -wd.project(neg), wd.project(wd.v * pos),
            wd.project(wd.v * neg), -wd.project(di)]
    end_t = wd.t[np.minimum(wd.starts + wd.width, wd.t.size - 1)]
    in_sel = end_t <= select_until
    if Fc is None:
        X0 = np.column_stack(base)
        y0 = wd.cart_target(mech)
        rows = wd.slide & in_sel
        c0 = lsq(X0[rows], y0[rows])
        Fc = float(0.5 * (abs(c0[0]) + abs(c0[1])))
    ctx = Context(mech=mech, Fc=Fc, current=wd.i)
    rwd = rod_windows(wd, mech)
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
                     accepted=tuple(accepted), pieces=wd.pieces)


def lsq(X: FloatArray, y: FloatArray) -> FloatArray:
    """Least squares by the column-scaled normal equations (tall, skinny `X`: ~20x faster
    than ``lstsq`` here, which the selection calls thousands of times), falling back to
    ``lstsq`` when they are ill-conditioned."""
    G = X.T @ X
    d = np.sqrt(np.maximum(np.diag(G), 1e-300))
    Gs = G / np.outer(d, d)
    ev = np.linalg.eigvalsh(Gs)
    if ev[0] <= 1e-10 * ev[-1]:
        return np.asarray(np.linalg.lstsq(X, y, rcond=None)[0], dtype=np.float64)
    dd = d[:, None] if y.ndim == 2 else d
    return np.asarray(np.linalg.solve(Gs, (X.T @ y) / dd) / dd, dtype=np.float64)


def _fold_sse_multi(X: FloatArray, Y: FloatArray, rows: np.ndarray, eq: Equations,
                    equation: str) -> FloatArray:
    """:func:`_fold_sse` for many targets at once: shape (N_FOLDS, n_targets)."""
    folds, starts, width = eq.layout(equation)
    out = np.zeros((N_FOLDS, Y.shape[1]))
    for f in range(N_FOLDS):
        test = rows & (folds == f)
        if not np.any(test):
            continue
        t0, t1 = starts[test].min(), starts[test].max()
        train = rows & ((starts < t0 - width) | (starts > t1 + width))
        beta = lsq(X[train], Y[train])
        out[f] = np.sum((Y[test] - X[test] @ beta) ** 2, axis=0)
    return out


def fit_candidate_multi(name: str, wd: WeakData, eq: Equations, Y: FloatArray,
                        cache: dict | None = None) -> list[CandidateFit]:
    """:func:`_fit_candidate` on many replicate targets of one equation at once.

    Parameters
    ----------
    Y : ndarray, shape (n_win, n_rep)
        Replicate targets of the effect's equation (rows of ``eq``); the regressors are
        the recording's, so every least-squares solve is shared.
    """
    eff = EFFECTS[name]
    X0, y0, rows = eq._rows(eff.equation)  # noqa: SLF001 - same module family
    n_rep = Y.shape[1]
    if name == "rail_tilt":
        return _score_multi(name, [None] * n_rep, {None: (X0, Y)}, _symmetric(X0), Y,
                            rows, eq, wd, 1)
    ewd = eq.wd_for(eff.equation, wd)
    grid = eff.grid(wd, eq.ctx)
    best_sse = np.full(n_rep, np.inf)
    best_nl: list[Any] = [None] * n_rep
    designs: dict[Any, tuple[FloatArray, FloatArray]] = {}
    grid_sse = np.empty((len(grid), n_rep))
    for i, nl in enumerate(grid):
        cols, cur = _design(name, ewd, eq.ctx, nl, cache)
        Yc = Y + (_target(wd, eq, cur, cache) - eq.cart_y)[:, None] if cur is not None else Y
        X = np.column_stack([X0, *cols]) if cols else X0
        Xr, Yr = X[rows], Yc[rows]
        coef = lsq(Xr, Yr)
        sse = np.sum((Yr - Xr @ coef) ** 2, axis=0)
        grid_sse[i] = sse
        better = sse < best_sse
        if np.any(better):
            key = repr(nl)
            designs[key] = (X, Yc)
            best_sse = np.where(better, sse, best_sse)
            for j in np.flatnonzero(better):
                best_nl[j] = nl
    # each replicate refined about its own best grid values, as the record is
    # (_fit_candidate): the replicates sharing one such value refine about it together
    picked: dict[str, tuple[Any, list[int]]] = {}
    for rep in range(n_rep):
        ranked = [grid[i] for i in np.argsort(grid_sse[:, rep], kind="stable")]
        for about in _refined_about(name, ranked, grid):
            picked.setdefault(repr(about), (about, []))[1].append(rep)
    for about, js in picked.values():
        for nl in _refinement(name, wd, eq.ctx, about):
            cols, cur = _design(name, ewd, eq.ctx, nl, cache)
            Yc = (Y + (_target(wd, eq, cur, cache) - eq.cart_y)[:, None] if cur is not None
                  else Y)
            X = np.column_stack([X0, *cols]) if cols else X0
            Xr, Yr = X[rows], Yc[rows][:, js]
            sse = np.sum((Yr - Xr @ lsq(Xr, Yr)) ** 2, axis=0)
            better = sse < best_sse[js]
            if np.any(better):
                designs[repr(nl)] = (X, Yc)
                for j, s_j in zip(np.asarray(js)[better], sse[better], strict=True):
                    best_sse[j] = s_j
                    best_nl[j] = nl
    # the refined pitch is the same one profiled parameter: k as for the grid
    k = len(eff.design(ewd, eq.ctx, grid[0])[0]) + (1 if len(grid) > 1 else 0)
    keyed = {repr(nl): nl for nl in best_nl}
    return _score_multi(name, best_nl, {keyed[key]: designs[key] for key in keyed}, X0, Y,
                        rows, eq, wd, k)


def _score_multi(name: str, nls: list[Any], designs: dict[Any, tuple[FloatArray, FloatArray]],
                 X0: FloatArray, Y0: FloatArray, rows: np.ndarray, eq: Equations,
                 wd: WeakData, k: int) -> list[CandidateFit]:
    """:func:`_score` for many replicates; ``designs[nl] = (X, Y)`` of each picked value."""
    eff = EFFECTS[name]
    out: list[CandidateFit | None] = [None] * len(nls)
    b0 = lsq(X0[rows], Y0[rows])
    res0 = Y0[rows] - X0[rows] @ b0
    sse0 = np.sum(res0**2, axis=0)
    f0 = _fold_sse_multi(X0, Y0, rows, eq, eff.equation)
    grid = eff.grid(wd, eq.ctx)
    groups = eq.row_groups(rows) if eff.equation == "cart" else None
    picks: dict[str, list[int]] = {}
    for j, nl in enumerate(nls):
        picks.setdefault(repr(nl), []).append(j)
    lookup = {repr(nl): nl for nl in designs}
    for key, js in picks.items():
        nl = lookup[key]
        X, Y = designs[nl]
        Ys = Y[:, js]
        coef = lsq(X[rows], Ys[rows])
        sse = np.sum((Ys[rows] - X[rows] @ coef) ** 2, axis=0)
        f1 = _fold_sse_multi(X, Ys, rows, eq, eff.equation)
        for col, j in enumerate(js):
            gain = 1.0 - float(f1[:, col].sum()) / max(float(f0[:, j].sum()), 1e-300)
            won = int(np.count_nonzero(f1[:, col] < f0[:, j]))
            n_eff = _n_eff(res0[:, j], groups)
            if eff.equation == "rod":
                _f, starts, width = eq.layout("rod")
                n_eff = max(n_eff, float(np.count_nonzero(rows)) * (starts[1] - starts[0])
                            / width)
            dbic = (-n_eff * np.log(max(float(sse[col]), 1e-300) / max(float(sse0[j]), 1e-300))
                    - k * np.log(n_eff))
            c = coef[:, col]
            extra = c[X0.shape[1]:] if name != "rail_tilt" else c[:2]
            params = eff.params(extra, nl, wd, eq.ctx)
            size, floor, unit = eff.size(params, wd, eq.ctx)
            edge = name in EDGE_CHECKED and len(grid) > 2 and (nl == grid[0]
                                                                or nl == grid[-1])
            out[j] = CandidateFit(effect=name, nl=nl, params=params, coef=extra, gain=gain,
                                  folds_won=won, dbic=float(dbic), size=size, floor=floor,
                                  unit=unit, at_edge=bool(edge))
    return [f for f in out if f is not None]


def _folds(sel: np.ndarray) -> np.ndarray:
    idx = np.flatnonzero(sel)
    folds = np.full(sel.size, -1)
    if idx.size:
        folds[idx] = np.minimum(N_FOLDS - 1, np.arange(idx.size) * N_FOLDS // idx.size)
    return folds


def _fold_sse(X: FloatArray, y: FloatArray, rows: np.ndarray, eq: Equations,
              equation: str = "cart") -> FloatArray:
    """Held-out SSE per fold [N^2] of the least-squares fit of `y` on `X`."""
    return _fold_sse_multi(X, y[:, None], rows, eq, equation)[:, 0]


def _n_eff(resid: FloatArray, groups: np.ndarray | None = None) -> float:
    """Effective sample size ``n (1 - rho1) / (1 + rho1)`` of a residual (at least 10).

    `groups` (pooled records: the piece of each row, :meth:`Equations.row_groups`): the
    sum of each piece's own, about its own mean. Runs are independent, so their
    effective sizes add; read off the concatenation, a residual level that differs
    between runs counts as correlation (two BAM runs at servo gain 800 pooled: 26 from
    the concatenated 537 rows, 32 summed per run; with a concealed spring 10.6 and 15.7).
    """
    if groups is not None:
        return max(10.0, float(sum(_n_eff_raw(resid[groups == g])
                                   for g in np.unique(groups))))
    return max(10.0, _n_eff_raw(resid))


def _n_eff_raw(resid: FloatArray) -> float:
    if resid.size < 3:
        return float(resid.size)
    r = resid - resid.mean()
    rho = float(np.dot(r[1:], r[:-1]) / max(np.dot(r, r), 1e-300))
    rho = min(max(rho, 0.0), 0.999)
    return resid.size * (1.0 - rho) / (1.0 + rho)


def _design(name: str, wd: WeakData, ctx: Context, nl: Any, cache: dict | None = None
            ) -> tuple[list[FloatArray], FloatArray | None]:
    key = (id(wd), id(ctx), name, repr(nl))
    if cache is not None and key in cache:
        return cache[key]
    signals, cur = EFFECTS[name].design(wd, ctx, nl)
    kernel = "ddphi" if name in DDPHI else "phi"
    out = [wd.project(sig, kernel) for sig in signals], cur
    if cache is not None:
        cache[key] = out
    return out


def _symmetric(X: FloatArray) -> FloatArray:
    # the baseline with one Coulomb level for both directions (columns 0 and 1 merged)
    return np.column_stack([X[:, 0] + X[:, 1], X[:, 2:]])


def _target(wd: WeakData, eq: Equations, cur: FloatArray, cache: dict | None
            ) -> FloatArray:
    # an input-path candidate changes the target; on a bootstrap replicate the change is
    # added to the replicate's own target (the change is deterministic given the log)
    key = (id(wd), id(eq.ctx), "target", id(cur))
    if cache is not None and key in cache:
        delta = cache[key]
    else:
        delta = wd.cart_target(eq.ctx.mech, cur) - (
            eq.target0 if eq.target0 is not None else eq.cart_y)
        if cache is not None:
            cache[key] = delta
    return eq.cart_y + delta


def _fit_candidate(name: str, wd: WeakData, eq: Equations, cache: dict | None = None
                   ) -> CandidateFit:
    eff = EFFECTS[name]
    X0, y0, rows = eq._rows(eff.equation)  # noqa: SLF001 - same module family
    if name == "rail_tilt":
        # on cart data a constant force is exactly the Coulomb asymmetry: test the
        # asymmetric baseline against a symmetric one and read the offset from it
        return _score(name, None, _symmetric(X0), y0, X0, y0, rows, eq, wd, 1)
    best: tuple[float, Any, FloatArray, FloatArray, list[FloatArray]] | None = None
    ewd = eq.wd_for(eff.equation, wd)
    grid = eff.grid(wd, eq.ctx)
    grid_sse: list[float] = []

    def profile(values: list[Any]) -> None:
        nonlocal best
        for nl in values:
            cols, cur = _design(name, ewd, eq.ctx, nl, cache)
            y = _target(wd, eq, cur, cache) if cur is not None else y0
            X = np.column_stack([X0, *cols]) if cols else X0
            coef = lsq(X[rows], y[rows])
            sse = float(np.sum((y[rows] - X[rows] @ coef) ** 2))
            grid_sse.append(sse)
            if best is None or sse < best[0]:
                best = (sse, nl, X, y, cols)

    profile(grid)
    assert best is not None
    ranked = [grid[i] for i in np.argsort(grid_sse[:len(grid)], kind="stable")]
    for about in _refined_about(name, ranked, grid):
        profile(_refinement(name, wd, eq.ctx, about))
    _sse, nl, X, y, cols = best
    # a refined value is the same one profiled parameter: k as for the grid
    k = len(cols) + (1 if len(grid) > 1 else 0)
    return _score(name, nl, X0, y0, X, y, rows, eq, wd, k, cache)


def _refined_about(name: str, ranked: list[Any], grid: list[Any]) -> list[Any]:
    """The grid values to refine about: the best :data:`REFINE_TOP` interior ones of
    `ranked` (the grid, best first); none when the best is at the grid's ends, where G6
    judges the pick as it stands, or the effect has no ``Effect.refine``."""
    if (EFFECTS[name].refine is None or len(grid) <= 2 or ranked[0] == grid[0]
            or ranked[0] == grid[-1]):
        return []
    return [nl for nl in ranked if not (nl == grid[0] or nl == grid[-1])][:REFINE_TOP]


def _refinement(name: str, wd: WeakData, ctx: Context, nl: Any) -> list[Any]:
    """The effect's local values about the interior grid value `nl` (``Effect.refine``),
    one of :func:`_refined_about`'s (which leaves out the grid's ends and effects
    without a refinement)."""
    refine = EFFECTS[name].refine
    assert refine is not None  # _refined_about offers none without it
    return list(refine(wd, ctx, nl))


def _score(name: str, nl: Any, X0: FloatArray, y0: FloatArray, X: FloatArray, y: FloatArray,
           rows: np.ndarray, eq: Equations, wd: WeakData, k: int, cache: dict | None = None
           ) -> CandidateFit:
    eff = EFFECTS[name]
    coef = lsq(X[rows], y[rows])
    sse = float(np.sum((y[rows] - X[rows] @ coef) ** 2))
    # the accepted model's own fit and folds are the same for every candidate of a step:
    # once per step (the entry holds its arrays, so a hit is never a reused id)
    key = ("base_fit", id(X0), id(y0), id(rows), eff.equation)
    hit = cache.get(key) if cache is not None else None
    if hit is not None and hit[0] is X0 and hit[1] is y0 and hit[2] is rows:
        base_res, f0 = hit[3], hit[4]
    else:
        base_res = y0[rows] - X0[rows] @ lsq(X0[rows], y0[rows])
        f0 = _fold_sse(X0, y0, rows, eq, eff.equation)
        if cache is not None:
            cache[key] = (X0, y0, rows, base_res, f0)
    sse0 = float(np.sum(base_res**2))
    f1 = _fold_sse(X, y, rows, eq, eff.equation)
    gain = 1.0 - float(f1.sum()) / max(float(f0.sum()), 1e-300)
    won = int(np.count_nonzero(f1 < f0))
    n_eff = _n_eff(base_res, eq.row_groups(rows) if eff.equation == "cart" else None)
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


#: Effects whose reported parameter is read on the rod-free cart equation
#: (:func:`rod_free_params`): the drive gain and the mass, the two read against the inertia.
ROD_FREE_EFFECTS = ("force_constant_error", "payload_mass")


def rod_free_target(wd: WeakData, mech: Mechanics, current: FloatArray) -> FloatArray:
    """The cart target with the rod's acceleration eliminated through the rod equation [N s].

    The cart equation's coupling ``-m L d^2 sin(theta) / dt^2`` reaches the weak form as
    ``int phi'' sin(theta)`` of the *counted* angle, where each count edge is a step; the
    control law steps at the same edges (its ``K_theta theta + K_omega omega``), so that
    error is correlated with the current and moves every gain read against the inertia.
    The rod equation ``a theta'' = m L (g sin(theta) + cos(theta) x'') - B_p omega`` gives
    ``theta''`` from the cart's acceleration instead, which leaves the angle only
    undifferentiated (gravity) or once (the pivot's viscous term)::

        y = int phi beta i - M_r int phi'' x + (m L)^2 g / a int phi sin cos theta
            + (m L / a) B_p int phi' sin(theta),   M_r = M + m - (m L)^2 / a

    (``cos^2 theta ~ 1`` in ``M_r`` and the centripetal ``m L sin(theta) omega^2`` dropped:
    both below 1e-5 of the terms kept near upright). Measured on the replicate plant's
    force-constant records (scale 0.88-1.08): the timing column's coefficient 5 samples ->
    at most 0.06 (-0.01..0.09 with ideal encoders), the scale within 0.0009 (was
    -0.0045..+0.0063); benchmarks/diagnose/gain_reading.py. Rigs without a rod: the cart
    target itself.
    """
    y = wd.cart_target(mech, current)
    if not mech.has_rod:
        return y
    a = mech.J + mech.m * mech.L**2
    mL = mech.m * mech.L
    s = np.sin(wd.theta)
    return np.asarray(y - mL * wd.project(s, "ddphi") + mL**2 / a * wd.project(wd.x, "ddphi")
                      + mL**2 * mech.g / a * wd.project(s * np.cos(wd.theta))
                      + mL / a * mech.pivot_viscous * wd.project(s, "dphi"), dtype=np.float64)


def rod_free_params(fit: CandidateFit, wd: WeakData, eq: Equations) -> dict[str, float]:
    """`fit`'s parameters read again on :func:`rod_free_target` (the same columns and rows
    of the step's equations `eq`); the selection's own for effects outside
    :data:`ROD_FREE_EFFECTS` or rigs without a rod. The gates stay the selection's: this
    only reports the parameter without the rod encoder's share in it."""
    mech = eq.ctx.mech
    if fit.effect not in ROD_FREE_EFFECTS or not mech.has_rod:
        return dict(fit.params)
    cols, _cur = _design(fit.effect, wd, eq.ctx, fit.nl)
    X, rows = np.column_stack([eq.cart_X, *cols]), eq.cart_rows
    coef = lsq(X[rows], rod_free_target(wd, mech, eq.ctx.current)[rows])
    return EFFECTS[fit.effect].params(coef[eq.cart_X.shape[1]:], fit.nl, wd, eq.ctx)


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
    j, jr = N_BASE, 1
    ratio = 1.0  # break-away force [Fc] of an accepted elasto-plastic contact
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
        elif fit.effect in ("payload_mass", "backlash"):
            # backlash: its motor-side mass (its current is already eq.ctx.current)
            kw["delta_M"] = kw.get("delta_M", 0.0) + float(c[j])
        elif fit.effect == "presliding":
            kw["law"], kw["sigma0"], ratio = fit.nl[0], float(fit.nl[1]), fit.nl[2]
        else:
            signals.extend((float(c[j + q]), s) for q, s in enumerate(sig))
        j += len(sig)

    # the accepted weak-form effects are forces of time alone: one array for the kernels
    force: FloatArray | None = None
    if signals:
        force = np.zeros_like(wd.x)
        for coef, signal in signals:
            force += coef * signal

    Fc_pos, Fc_neg = max(float(c[0]), 0.0), max(float(c[1]), 0.0)
    return CartModel(Fc_pos=Fc_pos, Fc_neg=Fc_neg, Fv=float(c[2]), Fv_neg=float(c[3]),
                     Fs_pos=max(Fs[0], ratio * Fc_pos), Fs_neg=max(Fs[1], ratio * Fc_neg),
                     current=eq.ctx.current if current is None else current,
                     force=force, **kw)  # type: ignore[arg-type]  # kw: floats by name


def slide_segments(wd: WeakData, horizon: int, *, t0: float, t1: float,
                   v_min: float = 0.01) -> np.ndarray:
    """Non-overlapping segment starts in ``[t0, t1]`` where the cart slides throughout."""
    st = segment_starts(wd, horizon, t0=t0, t1=t1)
    st = st[within_pieces(wd, st, horizon, SEGMENT_LEAD)]  # pooled records: inside one
    keep = [np.min(np.abs(wd.v[s:s + horizon])) > v_min
            and abs(np.sum(np.sign(wd.v[s:s + horizon]))) == horizon for s in st]
    return st[np.asarray(keep, dtype=bool)]


def shooting_horizon(wd: WeakData) -> int:
    """Samples of the delay and lag profiles' shooting segments: :data:`SHOOT_S`, at least
    :data:`SHOOT_MIN_SAMPLES`."""
    return max(SHOOT_MIN_SAMPLES, int(round(SHOOT_S / wd.dt)))


def _segment_costs(wd: WeakData, eq: Equations, model: CartModel, starts: np.ndarray,
                   horizon: int, q: float, cap: float = COST_CAP) -> FloatArray:
    y, y_hat = kstep_errors(wd, eq.ctx.mech, model, starts, horizon)
    return np.minimum(np.mean((y - y_hat) ** 2, axis=1) / q**2, cap)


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
    keep = np.asarray([s - pre for s in onsets
                       if k0 <= s - pre <= k1 and not fast[s - pre:s].any()], dtype=int)
    return keep[within_pieces(wd, keep, horizon, SEGMENT_LEAD)], horizon


def _shooting_cap(base: FloatArray, costs: FloatArray) -> float:
    """The per-segment cost cap of a delay or lag profile [counts^2].

    12 x the typical (median) segment cost of the *best* model on the profile -- the
    baseline or any grid value --, at least :data:`SHOOT_CAP` (12 x the quantisation
    floor). A cap relative to the baseline alone (issue 14: on EMPS, whose model error is
    ~1000 x the floor, the fixed cap capped every segment) grows with the very effect
    being profiled: plant2's light rig with a 4 ms delay has a baseline median of
    2.05 counts^2 against 0.089 at the true delay, so the cap rose to 24.6 and the 1-2 %
    of segments the Karnopp predictor loses from a poor start (200-700 counts^2 each, a
    predicted stop the cart never made) decided the profile: a 6 ms lag beat the delay.

    Parameters
    ----------
    base : ndarray, shape (n_seg,)
        Uncapped segment costs of the model the profile is tested against.
    costs : ndarray, shape (n_grid, n_seg)
        Uncapped segment costs per grid value.
    """
    typical = min(float(np.median(base)), float(np.min(np.median(costs, axis=1))))
    return max(SHOOT_CAP, 12.0 * typical)


def _held_out(costs: FloatArray, base: FloatArray, folds: np.ndarray
              ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Blocked CV of a profiled grid: each fold's grid value is picked on the other folds.

    `costs` are the segment costs per grid value (shape (grid, segments)), `base` those of
    the model it is tested against, `folds` each segment's fold. Returns the held-out sums
    per fold of the pick and of `base`, and each segment's cost under its fold's pick.
    """
    test_new, test_old = np.zeros(N_FOLDS), np.zeros(N_FOLDS)
    held = np.empty(costs.shape[1])
    for f in range(N_FOLDS):
        train, test = folds != f, folds == f
        pick = int(np.argmin(costs[:, train].sum(axis=1)))
        test_new[f], test_old[f] = costs[pick, test].sum(), base[test].sum()
        held[test] = costs[pick, test]
    return test_new, test_old, held


def _fold_gain(test_new: FloatArray, test_old: FloatArray) -> tuple[float, int]:
    """Held-out gain [-] of per-fold costs `test_new` over `test_old`, and the folds won."""
    gain = 1.0 - float(test_new.sum()) / max(float(test_old.sum()), 1e-300)
    return gain, int(np.count_nonzero(test_new < test_old))


def _presliding_costs(wd: WeakData, eq: Equations, base_model: CartModel,
                      starts: np.ndarray, horizon: int, q: float, grid: Sequence[Any]
                      ) -> tuple[FloatArray, FloatArray]:
    """Capped stick-segment costs [counts^2] of `base_model` (Karnopp) and of its contact
    law per ``(law, sigma0, ratio)`` of `grid`, shape (len(grid), n_seg)."""
    base = _segment_costs(wd, eq, base_model, starts, horizon, q, COST_CAP)
    costs = np.empty((len(grid), starts.size))
    m = base_model
    for law, ratio in dict.fromkeys((g[0], g[2]) for g in grid):
        rows = [r for r, g in enumerate(grid) if (g[0], g[2]) == (law, ratio)]
        # the whole sigma0 profile of a law in one run: every segment once per value
        s0 = np.repeat(np.asarray([grid[r][1] for r in rows], dtype=float), starts.size)
        model = replace(m, sigma0=s0, law=law, Fs_pos=max(m.Fs_pos, ratio * m.Fc_pos),
                        Fs_neg=max(m.Fs_neg, ratio * m.Fc_neg))
        costs[rows] = _segment_costs(wd, eq, model, np.tile(starts, len(rows)), horizon, q,
                                     COST_CAP).reshape(len(rows), starts.size)
    return base, costs


@dataclass(frozen=True, slots=True)
class _Compliance:
    """The presliding profile's test: a creep of a count or more against a rigid contact.

    Attributes
    ----------
    best : int
        Grid index of the pick (the creeping value with the least cost), -1 if none.
    gain : float
        Held-out gain [-] of the creeping pick over the rigid one, each chosen per fold on
        the other folds.
    folds_won : int
    dbic : float
        Of the pick over the best rigid model, in-sample.
    ci_low : float
        Lower 5 % bound of the gain over the segment bootstrap.
    """

    best: int
    gain: float
    folds_won: int
    dbic: float
    ci_low: float


def _presliding_profile(wd: WeakData, eq: Equations, base_model: CartModel,
                        starts: np.ndarray, horizon: int, q: float) -> _Compliance:
    """Compliance on the stick segments, against the same contact laws made rigid.

    The grid (``catalogue._presliding_grid``) holds each contact law from a creep of 50
    counts to the stiffest it integrates. The values whose creep Fc/sigma0 reaches one
    count (G1) are the candidates; the reference is the best of Karnopp and every law
    that creeps half a count at most (:data:`RIGID_CREEP_SHARE`), chosen per fold like
    the candidate. So the gain measures compliance, not the form of the low-speed model:
    on plant 2's light null (seed 100) LuGre at a creep of 0.003 count costs 2 counts^2
    against Karnopp's 337, and on its heavy null the elasto-plastic law at 0.6 count 9
    against 78 (scored against Karnopp alone, an elasto-plastic prototype called that
    null a 1.7-count creep and the replicate plant's B0 a 5.5-count one).
    """
    eff = EFFECTS["presliding"]
    grid = eff.grid(wd, eq.ctx)
    base, costs = _presliding_costs(wd, eq, base_model, starts, horizon, q, grid)
    sizes = [eff.size(eff.params(np.zeros(0), g, wd, eq.ctx), wd, eq.ctx) for g in grid]
    creeps = np.asarray([size >= floor for size, floor, _unit in sizes])
    rigid = np.asarray([size <= RIGID_CREEP_SHARE * floor for size, floor, _unit in sizes])
    cand = np.flatnonzero(creeps)
    ref = np.vstack([base[None, :], costs[rigid]])
    n = starts.size
    if cand.size == 0 or n < 2:
        return _Compliance(best=-1, gain=0.0, folds_won=0, dbic=0.0, ci_low=0.0)
    folds = np.minimum(N_FOLDS - 1, np.arange(n) * N_FOLDS // n)
    test_new, _, held = _held_out(costs[cand], base, folds)
    test_old, _, held_ref = _held_out(ref, base, folds)
    gain, won = _fold_gain(test_new, test_old)
    best = int(cand[np.argmin(costs[cand].sum(axis=1))])
    sse, sse0 = float(costs[best].sum()), float(ref.sum(axis=1).min())
    dbic = -n * np.log(max(sse, 1e-300) / max(sse0, 1e-300)) - np.log(n)
    return _Compliance(best=best, gain=gain, folds_won=won, dbic=float(dbic),
                       ci_low=_segment_ci_low(held, held_ref))


def presliding_given_input(pre: CandidateFit, fits: dict[str, CandidateFit], wd: WeakData,
                           eq: Equations, *, select_until: float, q: float,
                           Fs: tuple[float, float]) -> CandidateFit:
    """`pre` (the presliding candidate), or it not identified (G6) when its compliance is
    what the best input-path candidate (delay or lag through its own gates) explains.

    The two are scored on different segments -- presliding on stick segments ending in a
    break-away against a rigid contact, a delay or lag on sliding segments -- so their
    gains are not on one footing. A lagged or delayed force rises more slowly at each
    break-away, which the LuGre predictor reads as soft bristles (replicate plant B7l, a
    3 ms lag: sigma0 3.4e4 N/m, creep 1.0 count, against the plant's own 1e5; with the
    3 ms lag in the predictor the profile returns to 1.04e5). So the profile
    (:func:`_presliding_profile`) is run again on the same stick segments with that
    candidate's current in every predictor; presliding stays identified only if it still
    passes there: held-out gain >= MIN_CV_GAIN and >= MIN_FOLDS_WON folds won.
    """
    inputs = [f for n, f in fits.items() if n in SHOOTING and f.passes()]
    if not inputs or not pre.passes():
        return pre
    best_in = max(inputs, key=lambda f: f.gain)
    eff_in = EFFECTS[best_in.effect]
    starts, horizon = stick_breakaway_segments(wd, t0=0.0, t1=select_until)
    cur = eff_in.design(wd, eq.ctx, best_in.nl)[1]
    prof = _presliding_profile(wd, eq, cart_model(eq, wd, Fs=Fs, current=cur), starts,
                               horizon, q)
    kept = prof.best >= 0 and prof.gain >= MIN_CV_GAIN and prof.folds_won >= MIN_FOLDS_WON
    return pre if kept else replace(pre, identified=False)


def _fit_presliding(wd: WeakData, eq: Equations, *, select_until: float, q: float,
                    Fs: tuple[float, float]) -> CandidateFit:
    """Presliding on stick rows: the Karnopp model holds the cart still until break-away,
    a compliant contact lets it creep by F/sigma0 first (DIAGNOSE.md 2, "Pre-sliding");
    the test is :func:`_presliding_profile`."""
    eff = EFFECTS["presliding"]
    starts, horizon = stick_breakaway_segments(wd, t0=0.0, t1=select_until)
    grid = eff.grid(wd, eq.ctx)
    prof = _presliding_profile(wd, eq, cart_model(eq, wd, Fs=Fs), starts, horizon, q)
    nl = grid[prof.best] if prof.best >= 0 else grid[-1]
    params = eff.params(np.zeros(0), nl, wd, eq.ctx)
    size, floor, unit = eff.size(params, wd, eq.ctx)
    return CandidateFit(effect="presliding", nl=nl, params=params, coef=np.zeros(0),
                        gain=prof.gain, folds_won=prof.folds_won, dbic=prof.dbic,
                        size=size, floor=floor, unit=unit,
                        ci_low=prof.ci_low if prof.best >= 0 else None)


def _fit_shooting(name: str, wd: WeakData, eq: Equations, *, select_until: float,
                  q: float, Fs: tuple[float, float]) -> CandidateFit:
    eff = EFFECTS[name]
    horizon = shooting_horizon(wd)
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
    raw = _segment_costs(wd, eq, base_model, starts, horizon, q, np.inf)
    costs = np.array([_segment_costs(wd, eq, m, starts, horizon, q, np.inf) for m in models])
    cap = _shooting_cap(raw, costs)
    base, costs = np.minimum(raw, cap), np.minimum(costs, cap)
    test_new, test_old, held = _held_out(costs, base, folds)
    best = int(np.argmin(costs.sum(axis=1)))
    n_seg = max(starts.size, 2)
    sse, sse0 = float(costs[best].sum()), float(base.sum())
    dbic = -n_seg * np.log(max(sse, 1e-300) / max(sse0, 1e-300)) - np.log(n_seg)
    params = eff.params(np.zeros(0), grid[best], wd, eq.ctx)
    size, floor, unit = eff.size(params, wd, eq.ctx)
    gain, won = _fold_gain(test_new, test_old)
    return CandidateFit(effect=name, nl=grid[best], params=params, coef=np.zeros(0),
                        gain=gain, folds_won=won,
                        dbic=float(dbic), size=size, floor=floor, unit=unit,
                        ci_low=_segment_ci_low(held, base))


def _fit_backlash(wd: WeakData, eq: Equations, *, select_until: float, q: float,
                  Fs: tuple[float, float]) -> CandidateFit:
    """Backlash: a dead zone between a motor-side mass ``m_b`` and the cart.

    The log holds the cart alone. Engaged, the motor side moves with the cart, an inertia
    ``m_b`` beyond the rig's M where the rig file's mass is the cart's: fitted in the weak
    form (a column on phi''), and without it the width is not identified (G6). Crossing
    the gap the cart gets no drive force, for a few milliseconds at every reversal of the
    drive (:func:`fricq.diagnose.catalogue._gap_current`, with the accepted model's
    friction for the cart's own acceleration): the 100 ms weak-form windows average that
    away, the 60 ms multiple-shooting prediction of the position sees it (the cart
    coasts). So the width is profiled by multiple shooting on slide segments, like a
    delay, against the motor-side mass alone; the gap is identified when it wins there
    held out (every fold's own pick: gain >= MIN_CV_GAIN, >= MIN_FOLDS_WON folds won, and
    the lower 5 % bound of the segment bootstrap above 0). Its width is the profile's
    pick among the widths whose gap current fits the weak form no worse than the mass
    alone (held-out SSE, within :data:`GAP_WEAK_TIE`): the shooting predictor has no
    current loop, the weak form a timing column that takes one up, and an unstated loop
    otherwise widened the gap.
    The candidate is scored in the weak form like its nested alternative
    ``payload_mass`` (the mass column: what the weak form resolves of it); ``beats``
    names the rivals the weak form cannot order against it (the mass alone, a
    force-constant scale) whose k-step prediction the gap's beats held out.
    """
    eff = EFFECTS["backlash"]
    X0, y0, rows = eq.cart_X, eq.cart_y, eq.cart_rows
    mech = eq.ctx.mech
    X = np.column_stack([X0, wd.project(wd.x, "ddphi")])
    m_b = float(lsq(X[rows], y0[rows])[-1])
    c = eq.base_coef("cart")
    friction = (max(float(c[0]), 0.0), max(float(c[1]), 0.0), float(c[2]), float(c[3]))
    grid = eff.grid(wd, eq.ctx)
    fit = _score("backlash", (grid[0], m_b, friction), X0, y0, X, y0, rows, eq, wd, 2)
    horizon = max(10, int(round(SHOOT_S / wd.dt)))
    starts = slide_segments(wd, horizon, t0=0.0, t1=select_until)
    if starts.size < 2 * N_FOLDS or fit.size < 0:
        return replace(fit, identified=False)
    base_model = cart_model(eq, wd, Fs=Fs)
    solid_model = replace(base_model, delta_M=base_model.delta_M + m_b)
    raw = _segment_costs(wd, eq, base_model, starts, horizon, q, np.inf)
    # the cap relative to the baseline, as delay and lag had it before _shooting_cap
    # (which is not measured on backlash yet)
    cap = max(SHOOT_CAP, 12.0 * float(np.median(raw)))
    solid = _segment_costs(wd, eq, solid_model, starts, horizon, q, cap)
    # the weak form's held-out SSE of the motor-side mass alone (the width-0 case) and
    # the tie a width's may exceed it by, in the baseline's CV-gain units
    weak_solid = float(_fold_sse(X, y0, rows, eq).sum())
    weak_solid += GAP_WEAK_TIE * float(_fold_sse(X0, y0, rows, eq).sum())
    rows_cost = []
    masses = []
    weak_ok = []
    for w in grid:
        mw = m_b
        for _ in range(GAP_MASS_STEPS):
            cur = eff.design(wd, eq.ctx, (w, mw, friction))[1]
            assert cur is not None  # an input-path effect always gives its current
            mw = max(float(lsq(X[rows], wd.cart_target(mech, cur)[rows])[-1]), 0.0)
        cur = eff.design(wd, eq.ctx, (w, mw, friction))[1]
        assert cur is not None
        masses.append(mw)
        model = replace(base_model, delta_M=base_model.delta_M + mw, current=cur)
        rows_cost.append(_segment_costs(wd, eq, model, starts, horizon, q, cap))
        # a width whose gap current fits the weak form worse than no gap (beyond the
        # tie) is contradicted by it: the weak form's timing column (build_equations)
        # takes up an unstated current loop, which the shooting predictor does not
        # have, so there the gap grows to stand in for that lag (plant2 light-1k S11
        # seed 100: 299 um for 200 with the law's current, 179 um with the plant's own
        # lagged drive; the weak form's gain, 0.676 for the mass alone, is 0.68-0.73 up
        # to 212 um, 0.62 at 252 um, 0.38 at 299 um)
        weak_ok.append(float(_fold_sse(X, wd.cart_target(mech, cur), rows, eq).sum())
                       <= weak_solid)
    costs = np.array(rows_cost)
    folds = np.minimum(N_FOLDS - 1, np.arange(starts.size) * N_FOLDS // starts.size)
    # is there a gap: the whole profile against the motor-side mass alone, held out
    test_new, test_solid, held = _held_out(costs, solid, folds)
    gap_gain, gap_won = _fold_gain(test_new, test_solid)
    gap_ci = _segment_ci_low(held, solid)
    identified = bool(gap_gain >= MIN_CV_GAIN and gap_won >= MIN_FOLDS_WON and gap_ci > 0.0
                      and any(weak_ok))
    # its width: the shooting's pick among the widths the weak form does not contradict
    total = np.where(weak_ok, costs.sum(axis=1), np.inf)
    best = int(np.argmin(total))
    nl = (grid[best], masses[best], friction)
    params = eff.params(fit.coef, nl, wd, eq.ctx)
    size, floor, unit = eff.size(params, wd, eq.ctx)
    beats: tuple[str, ...] = ()
    if identified:
        # the held-out k-step cost against the models the weak form ties it with: the
        # motor-side mass alone is payload_mass's; a force-constant scale is refitted
        # in the weak form and predicted on the same segments
        X_s = np.column_stack([X0, wd.project(mech.beta * eq.ctx.current)])
        scale = 1.0 - float(lsq(X_s[rows], y0[rows])[-1])
        gain_model = replace(base_model, beta_scale=base_model.beta_scale * scale)
        rivals = {"payload_mass": solid,
                  "force_constant_error": _segment_costs(wd, eq, gain_model, starts, horizon,
                                                         q, cap)}
        beats = tuple(n for n, r in rivals.items() if _beats(held, r, folds))
    return replace(fit, nl=nl, params=params, size=size, floor=floor, unit=unit,
                   at_edge=best in (0, len(grid) - 1), identified=identified, beats=beats)


def _beats(held: FloatArray, rival: FloatArray, folds: np.ndarray) -> bool:
    """Held-out segment costs `held` beat `rival`'s: the gates of a shooting candidate
    (gain >= MIN_CV_GAIN, >= MIN_FOLDS_WON folds, segment-bootstrap bound above 0)."""
    new, old, _ = _held_out(held[None, :], rival, folds)  # one model: its own costs
    gain, won = _fold_gain(new, old)
    return bool(gain >= MIN_CV_GAIN and won >= MIN_FOLDS_WON
                and _segment_ci_low(held, rival) > 0.0)


def _segment_ci_low(new: FloatArray, old: FloatArray, n_boot: int = 200) -> float:
    """Lower 5 % bound of ``1 - sum(new) / sum(old)`` over a moving-block bootstrap of
    the segments (blocks of :data:`SEGMENT_BLOCK`): the shooting candidates' calibration
    when no faithful replicate plant is at hand."""
    n = new.size
    block = min(SEGMENT_BLOCK, n)
    rng = np.random.default_rng(0)
    starts = rng.integers(0, n - block + 1, (n_boot, -(-n // block)))
    idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(n_boot, -1)[:, :n]
    gains = 1.0 - new[idx].sum(axis=1) / np.maximum(old[idx].sum(axis=1), 1e-300)
    return float(np.percentile(gains, 5))


def weak_form(name: str) -> bool:
    """`name` is scored on the weak form's rows (not by multiple shooting)."""
    return not (name in SHOOTING or name in ("presliding", "backlash"))


def heldout_sse(eq: Equations, equation: str = "cart") -> float:
    """Held-out SSE of the accepted model on the selection rows of `equation`, summed
    over the folds: the reference of its candidates' CV gains (their held-out SSE is
    ``(1 - gain)`` times it) [N^2 or (N m)^2]."""
    X, y, rows = eq._rows(equation)  # noqa: SLF001 - same module
    return float(_fold_sse(X, y, rows, eq, equation).sum())


def run_step(wd: WeakData, eq: Equations, *, select_until: float, q: float,
             Fs: tuple[float, float] = (0.0, 0.0), weak_only: bool = False,
             cache: dict | None = None) -> dict[str, CandidateFit]:
    """Fit every detectable, not yet accepted effect on top of `eq`.

    The presliding candidate is then checked against the best passing delay or lag on its
    own stick segments (:func:`presliding_given_input`).

    Parameters
    ----------
    weak_only : bool
        Only the weak-form candidates (a bootstrap replicate of the weak rows holds no
        positions for multiple shooting).
    cache : dict, optional
        Design columns shared between calls on the same record and model.

    Returns
    -------
    dict of str to CandidateFit
        In catalogue order.
    """
    done = {f.effect for f in eq.accepted}
    out = {}
    cache = {} if cache is None else cache
    for name, eff in EFFECTS.items():
        if not eff.detectable or name in done:
            continue
        shooting = not weak_form(name)
        if weak_only and shooting:
            continue
        out[name] = (fit_one(name, wd, eq, select_until=select_until, q=q, Fs=Fs)
                     if shooting else _fit_candidate(name, wd, eq, cache))
    if "presliding" in out:
        # presliding against the best delay or lag on the stick segments (one footing)
        out["presliding"] = presliding_given_input(out["presliding"], out, wd, eq,
                                                   select_until=select_until, q=q, Fs=Fs)
    return out


def fit_one(name: str, wd: WeakData, eq: Equations, *, select_until: float, q: float,
            Fs: tuple[float, float] = (0.0, 0.0)) -> CandidateFit:
    """Fit one effect on top of `eq` (weak form; multiple shooting for delay, lag,
    presliding and backlash)."""
    if name == "backlash":
        return _fit_backlash(wd, eq, select_until=select_until, q=q, Fs=Fs)
    if name == "presliding":
        return _fit_presliding(wd, eq, select_until=select_until, q=q, Fs=Fs)
    if name in SHOOTING:
        return _fit_shooting(name, wd, eq, select_until=select_until, q=q, Fs=Fs)
    return _fit_candidate(name, wd, eq)
