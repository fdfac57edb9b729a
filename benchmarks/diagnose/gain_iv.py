"""The drive gain read three ways on real records with a logged reference (issue 14).

For each record of ``planted.py`` (BAM's single runs and pools, J and mgl calibrated as
the benchmark calibrates them; EMPS as is), untouched and with a force-constant error
``u' = u / s`` planted (``s`` 0.9 and 0.8, :func:`benchmarks.diagnose.planted.plant`):
the scale with the drive as the regressor (``pipeline._current_gain``, what the
``force_constant_error`` candidate reads), as the target (``_current_gain_forward``), and
by instrumental variables on the logged reference (:func:`gain_iv`) with several
instrument sets (:data:`SETS`), each with its first stage's partial R^2 and F and its
over-identification statistic; also the share of the duty's unexplained part that the
reference explains, every column instrumented, and the readings with the load-dependent
friction's column in the model. Records without a reference (plant2's carts, the
replicate plant) have no IV reading (:func:`reference_wd` is None). ``--noise``: the
readings with noise on one side of the equation only (:func:`noise_check`), the check
that the IV reading does what it is for. A reading tool: the diagnosis does not use it
(docs/_incoming_fciv.md says why).

    PYTHONPATH=. python benchmarks/diagnose/gain_iv.py --only bam,bampool,emps --published \
        --out benchmarks/diagnose/results_gain_iv_fciv.json
    PYTHONPATH=. python benchmarks/diagnose/gain_iv.py --noise \
        --only bampool-400,bam-400-sin_time_square,emps \
        --out benchmarks/diagnose/results_gain_iv_noise_fciv.json
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from scipy.signal import savgol_filter  # noqa: E402

from benchmarks.diagnose import planted  # noqa: E402
from fricq.diagnose import pipeline  # noqa: E402
from fricq.diagnose.catalogue import gear_load  # noqa: E402
from fricq.diagnose.pipeline import pool_records  # noqa: E402
from fricq.diagnose.residuals import SG_S, WeakData  # noqa: E402
from fricq.diagnose.select import N_BASE, _n_eff, lsq  # noqa: E402


def reference_wd(base: Any) -> WeakData | None:
    """The diagnosis' weak form with the logged reference ``x_ref`` [m or rad] as its
    position (each record's reference on its own samples, pooled records pooled again as
    :func:`fricq.diagnose.pipeline.pool_records` pools them, so the rows are the
    diagnosis' own); None where a record logs no reference."""
    recs, wds = base.records, base.record_wds
    if not recs or len(recs) != len(wds) or any(r.x_ref is None for r in recs):
        return None
    refs = [replace(w, x=np.interp(w.t, r.t, np.asarray(r.x_ref, dtype=float)))
            for w, r in zip(wds, recs, strict=True)]
    return refs[0] if len(refs) == 1 else pool_records(refs)[0]


#: Instruments of :func:`gain_iv`: weak-form projections (kernel, signal) of the logged
#: reference ``r``: the inertia column and the gravity load applied to ``r``, ``r`` itself
#: (a P loop's drive is ``kp (r - x)``) and its rate (the timing column's).
INSTRUMENTS: tuple[tuple[str, str], ...] = (("ddphi", "r"), ("phi", "sin"), ("phi", "r"),
                                            ("dphi", "r"))


def instrument(ref: WeakData, kernel: str, signal: str) -> np.ndarray:
    """One instrument column: ``int kernel_k f(r)``, ``f`` the reference, its sine or
    cosine."""
    f = {"r": ref.x, "sin": np.sin(ref.x), "cos": np.cos(ref.x)}[signal]
    return ref.project(f, kernel)


def gain_iv(base: Any, ref: WeakData,
            instruments: tuple[tuple[str, str], ...] = INSTRUMENTS,
            timing_exogenous: bool = False) -> dict[str, float]:
    """The force-constant scale by two-stage least squares [-] on the baseline's rows.

    The current-as-regressor equation of ``pipeline._current_gain`` (the drive as the
    weak form holds it, with its hold), the drive column and the timing column
    ``-beta di`` (which carries the same command, unless `timing_exogenous`)
    instrumented by projections of the reference (`ref`: :func:`reference_wd`), the
    friction columns their own instruments. Returns ``scale``, the first stage's
    ``partial_r2`` (the drive's variance beyond the exogenous columns that the
    instruments explain) and ``partial_f`` (on the rows; the windows overlap, so an upper
    bound), and Sargan's over-identification statistic on the residual's effective size
    (``sargan``, chi^2 with ``overid_df`` degrees of freedom where the instruments are
    valid).
    """
    eq = base.eq
    rows, drive, X0, y = _drive_rows(base)
    # the baseline's last column is the timing column (select.build_equations)
    exog = X0 if timing_exogenous else X0[:, :N_BASE - 1]
    endog = np.column_stack([drive] if timing_exogenous else [X0[:, N_BASE - 1], drive])
    Z = np.column_stack([exog, *(instrument(ref, k, s)[rows] for k, s in instruments)])
    W_hat = Z @ lsq(Z, endog)
    coef = lsq(np.column_stack([exog, W_hat]), y)
    r_ex = drive - exog @ lsq(exog, drive)
    r_z = drive - W_hat[:, -1]
    ss_ex, ss_z = float(r_ex @ r_ex), float(r_z @ r_z)
    q, n = len(instruments), int(np.count_nonzero(rows))
    r2 = 1.0 - ss_z / ss_ex if ss_ex > 0 else 0.0
    f = (r2 / q) / max(1.0 - r2, 1e-300) * (n - Z.shape[1])
    e = y - np.column_stack([exog, endog]) @ coef
    e_z = e - Z @ lsq(Z, e)
    overid = 1.0 - float(e_z @ e_z) / max(float(e @ e), 1e-300)
    return {"scale": float(1.0 - coef[-1]), "partial_r2": float(r2), "partial_f": float(f),
            "overid_r2": overid, "sargan": overid * _n_eff(e, eq.row_groups(rows)),
            "overid_df": float(q - endog.shape[1])}


R, SIN, COS = "r", "sin", "cos"
#: Instrument sets: (name, instruments, timing column exogenous)
SETS: list[tuple[str, tuple[tuple[str, str], ...], bool]] = [
    ("default", INSTRUMENTS, False),
    ("default_timing_exog", INSTRUMENTS, True),
    *((f"drop_{k}_{s}", tuple(i for i in INSTRUMENTS if i != (k, s)), False)
      for k, s in INSTRUMENTS),
    ("plus_cos_dsin", (*INSTRUMENTS, ("phi", COS), ("dphi", SIN)), False),
    ("ddr_only_timing_exog", (("ddphi", R),), True),
    ("r_only_timing_exog", (("phi", R),), True),
    ("sin_only_timing_exog", (("phi", SIN),), True),
]


def readings(base: Any) -> dict[str, Any]:
    """The three readings (every IV set) on one baseline."""
    wd, mech, until, eq = base.wd, base.mech, base.t_sel, base.eq
    out: dict[str, Any] = {
        "regressor": round(pipeline._current_gain(wd, mech, until, eq), 4),  # noqa: SLF001
        "forward": round(pipeline._current_gain_forward(wd, mech, until, eq), 4),  # noqa: SLF001
    }
    out["share"] = round(out["regressor"] / out["forward"], 4)
    ref = reference_wd(base)
    if ref is None:
        out["iv"] = None
        return out
    out["iv"] = {}
    for name, ins, texo in SETS:
        r = gain_iv(base, ref, ins, texo)
        out["iv"][name] = {k: round(v, 4) for k, v in r.items()}
    out["iv"]["all_instrumented"] = {k: round(v, 4) for k, v in all_instrumented(
        base, ref).items()}
    out["unexplained_on_reference"] = round(unexplained_on_reference(base, ref), 4)
    out["with_load_friction"] = {k: round(v, 4) for k, v in with_load(base, ref).items()}
    return out


def with_load(base: Any, ref: Any) -> dict[str, float]:
    """The three readings with the load-dependent friction's column (BAM's m4 gear load,
    ``catalogue.gear_load``) in the model: the regressor and forward readings with it a
    free column; IV with it exogenous and with it instrumented as well (two more
    instruments: the cosine and the rate of the sine of the reference)."""
    rows, drive, X0, y = _drive_rows(base)
    wd, eq = base.wd, base.eq
    L = wd.project(gear_load(wd, eq.ctx) * np.sign(wd.v))[rows]
    XL = np.column_stack([X0, L])
    reg = 1.0 - float(lsq(np.column_stack([XL, drive]), y)[-1])
    fwd = 1.0 / float(lsq(np.column_stack([XL, drive - y]), drive)[-1])
    Zr = _ref_instruments(base, ref, rows)
    extra = np.column_stack([instrument(ref, "phi", "cos")[rows],
                             instrument(ref, "dphi", "sin")[rows]])
    out = {"regressor": reg, "forward": fwd}
    for label, exog, endog, Z in (
            ("iv_load_exogenous", XL[:, [0, 1, 2, 3, 5]], np.column_stack([X0[:, 4], drive]),
             np.column_stack([XL[:, [0, 1, 2, 3, 5]], Zr])),
            ("iv_load_instrumented", X0[:, :4], np.column_stack([X0[:, 4], L, drive]),
             np.column_stack([X0[:, :4], Zr, extra]))):
        W_hat = Z @ lsq(Z, endog)
        out[label] = 1.0 - float(lsq(np.column_stack([exog, W_hat]), y)[-1])
    return out


def _drive_rows(base: Any) -> tuple[Any, Any, Any, Any]:
    wd, eq = base.wd, base.eq
    rows = eq.cart_rows
    cur = (1.0 - wd.hold) * wd.i + wd.hold * np.concatenate([wd.i[:1], wd.i[:-1]])
    return rows, wd.project(base.mech.beta * cur)[rows], eq.cart_X[rows], eq.cart_y[rows]


def _ref_instruments(base: Any, ref: Any, rows: Any) -> Any:
    return np.column_stack([instrument(ref, k, s)[rows]
                            for k, s in INSTRUMENTS])


def all_instrumented(base: Any, ref: Any) -> dict[str, float]:
    """2SLS with every column endogenous (friction too, its instruments the Coulomb and
    viscous columns of the reference's own rate, Savitzky-Golay as the weak form's)."""
    rows, drive, X0, y = _drive_rows(base)
    rv = savgol_filter(ref.x, max(5, int(round(SG_S / ref.dt)) | 1), 2, deriv=1,
                       delta=ref.dt)
    pos, neg = (rv > 0).astype(float), (rv < 0).astype(float)
    fz = [ref.project(pos), -ref.project(neg), ref.project(rv * pos), ref.project(rv * neg)]
    Z = np.column_stack([*(z[rows] for z in fz), _ref_instruments(base, ref, rows)])
    W = np.column_stack([X0, drive])
    W_hat = Z @ lsq(Z, W)
    coef = lsq(W_hat, y)
    r = drive - W_hat[:, -1]
    return {"scale": float(1.0 - coef[-1]),
            "r2_drive_on_instruments": float(1.0 - (r @ r) / (drive @ drive))}


def unexplained_on_reference(base: Any, ref: Any) -> float:
    """Share of the duty's unexplained part (the drive's residual on the rest of the
    equation, friction and timing columns: what the explained share leaves) that the
    reference's projections explain beyond the friction and timing columns."""
    rows, drive, X0, y = _drive_rows(base)
    rest = drive - y
    X = np.column_stack([X0, rest])
    e = drive - X @ lsq(X, drive)
    Z = np.column_stack([X, _ref_instruments(base, ref, rows)])
    ez = e - Z @ lsq(Z, e)
    return float(1.0 - (ez @ ez) / (e @ e))


def _base(recs: list[Any], rigs: list[Any], given: frozenset[str]) -> Any:
    if len(recs) == 1:
        return pipeline._baseline(recs[0], rigs[0], None, given)  # noqa: SLF001
    rigs = rigs if len(rigs) == len(recs) else rigs * len(recs)
    return pipeline._pooled(recs, rigs, None, given)  # noqa: SLF001


#: Noise added to a record's log for :func:`noise_check`: (what, size, seeds). The duty
#: noise is logging noise (the applied drive, hence the motion, unchanged), sized
#: relative to the logged command's standard deviation; the position noise in encoder
#: counts (the rig's resolution) on the logged position only.
NOISE = (("duty", 0.3), ("duty", 1.0), ("position", 1.0), ("position", 3.0))
NOISE_SEEDS = (1, 2, 3)


def noise_check(name: str) -> dict[str, Any]:
    """The three readings with noise on one side of the equation only (:data:`NOISE`):
    the regressor reading shrinks under duty noise, the forward one under position
    noise, the IV reading should move under neither (J, mgl calibrated on the clean
    record)."""
    recs, rigs, given = planted.load_record(name)
    calib = planted.RECORDS[name][3]
    if calib:
        rigs, _meta, given = planted.calibrated_rigs(recs, rigs, given)
    q = rigs[0].sensors.x_resolution or 1e-6
    out: dict[str, Any] = {"clean": _short(readings(_base(recs, rigs, given)))}
    for what, size in NOISE:
        for seed in NOISE_SEEDS:
            rng = np.random.default_rng(seed)
            noisy = []
            for r in recs:
                if what == "duty":
                    sd = size * float(np.std(r.i))
                    noisy.append(replace(r, i=r.i + rng.normal(0.0, sd, r.i.size)))
                else:
                    noisy.append(replace(r, x=r.x + rng.normal(0.0, size * q, r.x.size)))
            cid = f"{what}{size:g}/seed{seed}"
            try:
                out[cid] = _short(readings(_base(noisy, rigs, given)))
            except Exception as err:  # noqa: BLE001 - reported per case
                out[cid] = {"error": str(err)}
            print(name, cid, out[cid], flush=True)
    return out


def _short(row: dict[str, Any]) -> dict[str, Any]:
    iv = row.get("iv") or {}
    return {"regressor": row["regressor"], "forward": row["forward"], "share": row["share"],
            "iv": iv.get("default", {}).get("scale"),
            "iv_all_instrumented": iv.get("all_instrumented", {}).get("scale")}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="bam,bampool,emps")
    ap.add_argument("--noise", action="store_true",
                    help="the noise check (noise_check) on the --only records instead")
    ap.add_argument("--published", action="store_true",
                    help="BAM also with the rig file's J and mgl (uncalibrated)")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    fams = a.only.split(",")
    names = [n for n in planted.RECORDS if n in fams or planted.family(n) in fams]
    names = [n for n in names if n != planted.BAM_ALL]
    out: dict[str, Any] = json.loads(a.out.read_text()) if a.out.exists() else {}
    if a.noise:
        for name in names:
            out[name] = noise_check(name)
            a.out.write_text(json.dumps(out, indent=1))
        return 0
    for name in names:
        logs, _m, _r, calib, _kp = planted.RECORDS[name]
        if not all(p.exists() for p in logs):
            continue
        recs, rigs, given = planted.load_record(name)
        variants = []
        if calib and a.published:
            variants.append(("published", rigs, given))
        if calib:
            crigs, _meta, cgiven = planted.calibrated_rigs(recs, rigs, given)
            variants.append(("calibrated", crigs, cgiven))
        else:
            variants.append(("as_is", rigs, given))
        for label, rg, gv in variants:
            for s in (1.0, 0.9, 0.8):
                cid = f"{name}/{label}/s{s:g}"
                if cid in out:
                    continue
                rr = recs if s == 1.0 else planted.plant(recs, rg[0], "force_constant_error",
                                                         s, 1.0, name)[0]
                try:
                    row = readings(_base(rr, list(rg), gv))
                except Exception as err:  # noqa: BLE001 - reported per record
                    row = {"error": str(err)}
                out[cid] = row
                d = row.get("iv") or {}
                print(cid, row.get("regressor"), row.get("forward"), row.get("share"),
                      d.get("default"), flush=True)
                a.out.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
