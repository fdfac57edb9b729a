"""The Karnopp least-squares threshold sweep on arrays (METHODS.md section 3.3).

Model, per direction, on the samples with ``|v| > dv(s)``::

    y = [shared columns] . lambda_shared + Fc_d sgn(v) + Fv_d v

For each threshold ``dv(s) = (s / Z) max|v|``, ``s = 1..S``, the normal equations come from
one pass: every sample is put in the bucket ``floor(|v| Z / max|v|)``, the per-bucket sums
of ``phi phi^T``, ``phi y`` and ``y^2`` are accumulated with ``np.bincount``, and reverse
cumulative sums over the buckets give every threshold's sums at once: O(N + S p^3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fricq._typing import BoolArray, FloatArray, IntArray
from fricq.errors import MethodError

__all__ = ["Sweep", "sweep_thresholds"]

DIRECTIONS = ("pos", "neg")


@dataclass(frozen=True, slots=True, eq=False)
class Sweep:
    """Estimates and scores for every threshold.

    Attributes
    ----------
    names : tuple of str
        Parameter names: the shared columns, then ``Fc_pos, Fv_pos, Fc_neg, Fv_neg``.
    thresholds : ndarray, shape (S,)
        Velocity thresholds ``dv(s)`` [m/s].
    estimates : ndarray, shape (S, p)
        Least-squares estimates per threshold (NaN where too few samples).
    mse : ndarray, shape (2, S)
        Mean squared error ``SSE / (n - p_d)`` of the regression's own samples per direction
        (pos, neg) [N^2]: selects the estimate.
    ise : ndarray, shape (2, S)
        Integral squared error of the whole Karnopp model with ``DV = dv(s)`` over every
        sample of the direction [N^2]: selects the band ``DV`` (NaN-free only with a
        stick residual; otherwise equal to `mse`).
    n : ndarray of int, shape (2, S)
        Samples used per direction.
    selected : tuple of (int, int)
        Threshold index of the estimate per direction (equal when columns are shared).
    band : tuple of (int, int)
        Threshold index of the ``DV`` estimate per direction.
    estimate : ndarray, shape (p,)
        The estimate at the selected thresholds.
    """

    names: tuple[str, ...]
    thresholds: FloatArray
    estimates: FloatArray
    mse: FloatArray
    ise: FloatArray
    n: IntArray
    selected: tuple[int, int]
    band: tuple[int, int]
    estimate: FloatArray

    def with_selection(self, selected: tuple[int, int]) -> Sweep:
        """The same sweep with the estimate taken at threshold indices `selected`."""
        est = self.estimates[selected[0]].copy()
        if len(self.names) == 4:  # directions independent: each from its own threshold
            est[2:] = self.estimates[selected[1], 2:]
        return Sweep(names=self.names, thresholds=self.thresholds, estimates=self.estimates,
                     mse=self.mse, ise=self.ise, n=self.n, selected=selected,
                     band=self.band, estimate=est)


def _design(v: FloatArray, shared: FloatArray) -> FloatArray:
    pos = v > 0
    phi = np.zeros((v.size, shared.shape[1] + 4))
    phi[:, : shared.shape[1]] = shared
    q = shared.shape[1]
    phi[pos, q] = 1.0
    phi[pos, q + 1] = v[pos]
    phi[~pos, q + 2] = -1.0
    phi[~pos, q + 3] = v[~pos]
    return phi


def _direction_sums(v: FloatArray, y: FloatArray, shared: FloatArray, bucket: IntArray,
                    n_buckets: int, d: int) -> tuple[FloatArray, FloatArray, FloatArray,
                                                     FloatArray]:
    """Per-bucket ``sum phi phi^T``, ``sum phi y``, ``sum y^2`` and counts of the samples
    of direction `d` (0: v > 0, 1: v < 0), whose regressors are the shared columns, then
    ``sgn = +-1`` and ``v`` in the direction's two columns; the other columns are zero."""
    q = shared.shape[1]
    p = q + 4
    sgn = 1.0 if d == 0 else -1.0
    cols = [shared[:, j] for j in range(q)] + [None, v]  # None: the constant sgn column
    idx = [*range(q), q + 2 * d, q + 2 * d + 1]
    n = np.bincount(bucket, minlength=n_buckets).astype(float)

    def col_sum(w: FloatArray | None) -> FloatArray:
        if w is None:
            return n
        return np.bincount(bucket, weights=w, minlength=n_buckets).astype(np.float64)

    A = np.zeros((n_buckets, p, p))
    for a_i, (ja, ca) in enumerate(zip(idx, cols, strict=True)):
        for jb, cb in zip(idx[a_i:], cols[a_i:], strict=True):
            if ca is None and cb is None:
                val = n
            elif ca is None or cb is None:
                val = sgn * col_sum(cb if ca is None else ca)
            else:
                val = col_sum(ca * cb)
            A[:, ja, jb] = A[:, jb, ja] = val
    g = np.zeros((n_buckets, p))
    for ja, ca in zip(idx, cols, strict=True):
        g[:, ja] = sgn * col_sum(y) if ca is None else col_sum(ca * y)
    c = col_sum(y * y)
    return A, g, c, n


def _rev_cumsum(a: FloatArray) -> FloatArray:
    return np.flip(np.cumsum(np.flip(a, axis=0), axis=0), axis=0)


def _solve(A: FloatArray, g: FloatArray) -> FloatArray:
    """Solve stacked systems, NaN where singular."""
    out = np.full(g.shape, np.nan)
    det_ok = np.linalg.cond(A) < 1e12
    if np.any(det_ok):
        out[det_ok] = np.linalg.solve(A[det_ok], g[det_ok][..., None])[..., 0]
    return out


def sweep_thresholds(
    y: FloatArray,
    v: FloatArray,
    *,
    shared: FloatArray | None = None,
    shared_names: tuple[str, ...] = (),
    n_thresholds: int = 200,
    Z: int = 1000,
    min_samples: int = 30,
    stick_residual: FloatArray | None = None,
    fixed: float | None = None,
) -> Sweep:
    """Fit the Karnopp sliding law for every velocity threshold and select one.

    Parameters
    ----------
    y : ndarray, shape (n,)
        Left-hand side ``Delta`` [N] (motor force with rod and inertia terms removed).
    v : ndarray, shape (n,)
        Cart velocity [m/s].
    shared : ndarray, shape (n, q), optional
        Regressors common to both directions (acceleration for the mass, ones for an
        offset), with `shared_names`.
    n_thresholds, Z : int
        ``S`` and ``Z`` of ``dv(s) = (s / Z) max|v|`` (seed eq. 3.10), ``S < Z``.
    min_samples : int
        Fewest samples per direction for a threshold to be scored.
    stick_residual : ndarray, shape (n,), optional
        What the Karnopp model leaves unexplained at a sample it calls stuck [N]: the
        inertia force ``M_eff xdd`` (inside the band friction balances the push, so the
        model predicts no acceleration). Without it ``ise`` equals ``mse``.
    fixed : float, optional
        One given threshold [m/s] instead of the sweep (``0``: every moving sample); the
        result then has ``S = 1``.

    Returns
    -------
    Sweep
        Two scores per threshold (documented with a figure in ``docs/identify.md``):

        * the estimate is taken where the mean squared error ``SSE / (n - p)`` of the
          regression's own samples is least. A plain SSE shrinks as samples drop out, so it
          cannot choose; the MSE compares thresholds per sample and favours the cleanly
          sliding samples, away from the break-aways where differentiated data are worst.
        * the band ``DV`` is taken where the integral squared error of the *whole* Karnopp
          model with ``DV = dv(s)`` is least, over every sample of the direction:
          ``sum_{|v| > dv} (y - phi lambda)^2 + sum_{|v| <= dv} stick_residual^2``. Every
          threshold is scored on the same samples; below the true ``DV`` stuck samples spoil
          the fit, above it sliding samples are wrongly called stuck.

    Raises
    ------
    MethodError
        If one direction has fewer than `min_samples` moving samples at every threshold.
    """
    if fixed is None and not 0 < n_thresholds < Z:
        msg = f"need 0 < S < Z, got S = {n_thresholds}, Z = {Z}"
        raise MethodError(msg)
    shared = np.zeros((v.size, 0)) if shared is None else np.asarray(shared, float)
    q = shared.shape[1]
    if v.size < min_samples:  # a short or cut log leaves (almost) nothing to fit
        msg = f"only {v.size} usable samples for the regression (needs {min_samples})"
        raise MethodError(msg)
    vmax = float(np.max(np.abs(v)))
    if not vmax > 0:
        msg = "the axis never moves (velocity is zero throughout)"
        raise MethodError(msg)
    if fixed is not None:
        # two buckets: at or below the threshold, above it
        Z, n_thresholds = 1, 1
        bucket = (np.abs(v) > fixed).astype(np.int64)
    else:
        bucket = np.minimum((np.abs(v) * (Z / vmax)).astype(np.int64), Z)
    names = (*shared_names, "Fc_pos", "Fv_pos", "Fc_neg", "Fv_neg")
    sums = []
    stuck_sse = []
    for d, mask in enumerate((v > 0, v < 0)):
        A, g, c, n = _direction_sums(v[mask], y[mask], shared[mask], bucket[mask], Z + 1, d)
        sums.append(tuple(_rev_cumsum(s)[1: n_thresholds + 1] for s in (A, g, c, n)))
        if stick_residual is not None:
            r2 = np.bincount(bucket[mask], weights=stick_residual[mask] ** 2, minlength=Z + 1)
            # samples below threshold s are those in buckets 0..s-1
            stuck_sse.append(np.cumsum(r2)[:n_thresholds])
    thresholds = (np.array([fixed]) if fixed is not None
                  else np.arange(1, n_thresholds + 1) * vmax / Z)
    (Ap, gp, cp, n_p), (An, gn, cn, nn) = sums
    counts = np.stack([n_p, nn]).astype(np.int64)
    p = len(names)
    if q == 0:
        est = np.full((n_thresholds, p), np.nan)
        mse = np.full((2, n_thresholds), np.nan)
        ise = np.full((2, n_thresholds), np.nan)
        for d, (A, g, c, n) in enumerate(sums):
            cols = [2 * d, 2 * d + 1]
            sub = _solve(A[:, cols][:, :, cols], g[:, cols])
            est[:, cols] = sub
            sse = c - np.einsum("sj,sj->s", sub, g[:, cols])
            mse[d] = np.where(n >= min_samples, sse / np.maximum(n - 2, 1), np.nan)
            if stuck_sse:
                ise[d] = np.where(n >= min_samples, sse + stuck_sse[d], np.nan)
        sel = tuple(_select(mse[d], d) for d in range(2))
        chosen = np.array([est[sel[0], 0], est[sel[0], 1], est[sel[1], 2], est[sel[1], 3]])
    else:
        est = _solve(Ap + An, gp + gn)
        sse = cp + cn - np.einsum("sj,sj->s", est, gp + gn)
        ok = (n_p >= min_samples) & (nn >= min_samples)
        joint = np.where(ok, sse / np.maximum(n_p + nn - p, 1), np.nan)
        mse = np.stack([joint, joint])
        whole = np.where(ok, sse + stuck_sse[0] + stuck_sse[1], np.nan) if stuck_sse else joint
        ise = np.stack([whole, whole])
        s = _select(joint, 0)
        sel = (s, s)
        chosen = est[s]
    if stuck_sse:
        band = tuple(_select(ise[d], d) for d in range(2))
    else:
        band = sel
    return Sweep(names=names, thresholds=thresholds, estimates=est, mse=mse, ise=ise, n=counts,
                 selected=(int(sel[0]), int(sel[1])), band=(int(band[0]), int(band[1])),
                 estimate=chosen)


def _select(mse: FloatArray, d: int) -> int:
    if not np.any(np.isfinite(mse)):
        side = DIRECTIONS[d]
        msg = f"too few samples moving in the {side} direction for the regression"
        raise MethodError(msg)
    return int(np.nanargmin(mse))


def block_sums(
    y: FloatArray, v: FloatArray, shared: FloatArray | None, keep: BoolArray,
    blocks: IntArray, n_blocks: int,
) -> tuple[FloatArray, FloatArray]:
    """Per-block normal-equation sums ``(A, g)`` of the samples in `keep` (bootstrap)."""
    shared = np.zeros((v.size, 0)) if shared is None else shared
    A = np.zeros((n_blocks, shared.shape[1] + 4, shared.shape[1] + 4))
    g = np.zeros((n_blocks, shared.shape[1] + 4))
    for d, mask in enumerate((keep & (v > 0), keep & (v < 0))):
        A_d, g_d, _, _ = _direction_sums(v[mask], y[mask], shared[mask], blocks[mask],
                                         n_blocks, d)
        A += A_d
        g += g_d
    return A, g
