"""fricq's identified models and the publishers' models on three real rigs, on held-out data.

For each data set: identify with fricq on the fit part, then simulate fricq's model and the
published one against the held-out part with the same measures (position RMSE and fit % of
the re-created run, RMS error of the 50 ms predictions from measured states), through
:func:`fricq.validate.validate`. Prints the table of ``docs/realdata.md``.

- EMPS (Janot et al. 2019): only the estimation record is stored, so the record is split
  into halves, fit on one and validated on the other (both ways). PD loop on ``qg``. Beside
  the published models: their IDIM-LS recipe re-run on the fit half (:func:`idim_ls_asym`).

Every set also gets fricq's model refined by the 50 ms prediction error on its fit part
(``identify(refine="kstep")``, ``fricq identify --refine kstep``).
- DFKI simple pendulum: the system-identification run split into halves, both ways; the
  logged torque is replayed open loop.
- Rhoban BAM XL330: fit on the ``sin_sin`` and ``up_and_down`` runs (4 servo gains each),
  validate on the four ``sin_time_square`` runs; the servo's own P loop on ``goal_position``.
  ``lift_and_drop`` runs switch the torque off (an open H-bridge: no back-EMF braking),
  which the logs show only as a flag, so they are left out of both sides.

Run: ``PYTHONPATH=. python benchmarks/realdata.py [--json out.json]`` (needs
``../shared/realdata``; 20-30 s).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from fricq.identify import identify
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import FrictionParams, Rig, load_rig
from fricq.validate import validate

ROOT = Path(__file__).resolve().parents[1]
# <repo>/../shared (a checkout beside it) or, for a git worktree under <x>/wt/, <x>/shared
SHARED = next((p for p in (ROOT.parent / "shared" / "realdata",
                           ROOT.parent.parent / "shared" / "realdata") if p.is_dir()),
              ROOT.parent / "shared" / "realdata")
FIX = ROOT / "fixtures" / "realdata"
EMPS_MAT = ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat"
KSTEP_S = 0.05
#: the row of fricq's refined model (the Stribeck curve where the fit half supports it)
REFINED = "fricq model, k-step refined (`--refine kstep`)"

#: XL330 firmware: duty = kp_fw * ERROR_GAIN * (goal - position) (BAM, dynamixel/actuator.py)
XL330_ERROR_GAIN = (4096 / (2 * np.pi)) / (256 * 885)


def coulomb(fc_pos: float, fc_neg: float, fv_pos: float, fv_neg: float) -> FrictionParams:
    """A published Coulomb + viscous model (no static friction) as fricq parameters."""
    return FrictionParams(model="coulomb", Fc_pos=fc_pos, Fc_neg=fc_neg, Fs_pos=fc_pos,
                          Fs_neg=fc_neg, Fv_pos=fv_pos, Fv_neg=fv_neg)


def with_offset(fc: float, fv: float, offset: float) -> FrictionParams:
    """``Fc sgn(v) + Fv v + offset`` while sliding: the offset shifts Fc per direction."""
    return coulomb(fc + offset, fc - offset, fv, fv)


def halves(rec: Recording) -> tuple[Recording, Recording]:
    """The first and the second half of `rec` (by time)."""
    mid = rec.t[0] + 0.5 * rec.duration
    return (rec.select(rec.t < mid), rec.select(rec.t >= mid))


def regression_model(model: FrictionParams) -> FrictionParams:
    """The regression part of fricq's model alone: Coulomb + viscous, no static friction
    (the published models' form; fricq's ``Fs`` comes from a separate search)."""
    return coulomb(model.Fc_pos, model.Fc_neg, model.Fv_pos, model.Fv_neg)


def fricq_model(rec: Recording, rig: Rig, options: dict[str, Any], *, refine: str = "none"
                ) -> tuple[FrictionParams, dict[str, float]]:
    """fricq's Karnopp model and the regression's extra estimates (M, mgl) on `rec`
    (``refine="kstep"``: refined by the k-step prediction error on `rec`, as
    ``fricq identify --refine kstep``)."""
    rep = identify(rec, rig, methods=("karnopp_ls",), options={"karnopp_ls": options},
                   refine=refine, refine_horizon_s=KSTEP_S)
    if rep.model is None:
        msg = f"identify failed on {rec.source}: {rep.methods['karnopp_ls'].reason}"
        raise SystemExit(msg)
    extra = {k: v for k, v in rep.methods["karnopp_ls"].params.items() if k in ("M", "mgl")}
    return rep.model, extra


def measures(rec: Recording, rig: Rig, friction: FrictionParams) -> dict[str, float]:
    """Position RMSE, fit % and k-step RMSE of `friction` on `rig` against `rec`."""
    r = validate(rec, rig, friction, kstep_s=KSTEP_S)
    return {"rmse": float(r.rmse_x or 0.0), "fit": r.fit_x_pct,
            "kstep": float(r.kstep_rmse_x or 0.0)}


def mean_measures(rows: list[dict[str, float]]) -> dict[str, float]:
    """Mean of each measure over held-out runs."""
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


def idim_ls_asym(rec: Recording, gtau: float) -> tuple[float, FrictionParams]:
    """The publishers' asymmetric IDIM-LS recipe (``Script_IDIM_LS_Asym_Fric.m`` as
    ``Script_IDIM_LS_CTV.m`` shows its steps) on `rec`: 4th-order 100 Hz Butterworth
    ``filtfilt`` on ``qm``, central differences, 49 border samples dropped, every column
    of the observation matrix (``sgn`` included) and the force decimated by 10 (parallel
    filtering), least squares. Returns ``M`` [kg] and the friction."""
    from scipy.signal import butter, decimate, filtfilt

    fs = 1.0 / rec.sample_time
    b, a = butter(4, 2 * 100.0 / fs)
    q = filtfilt(b, a, rec.x)
    dq = np.gradient(q, 1.0 / fs)
    ddq = np.gradient(dq, 1.0 / fs)
    pos, neg = dq > 0, dq < 0
    X = np.column_stack([ddq, dq * pos, dq * neg, 1.0 * pos, -1.0 * neg])[49:]
    Xd = np.column_stack([decimate(c, 10) for c in X.T])
    yd = decimate(gtau * rec.i[49:], 10)
    (M, fv_p, fv_n, fc_p, fc_n), *_ = np.linalg.lstsq(Xd, yd, rcond=None)
    return float(M), coulomb(float(fc_p), float(fc_n), float(fv_p), float(fv_n))


def emps() -> list[dict[str, Any]]:
    """EMPS: two folds of the estimation record."""
    rig = load_rig(FIX / "emps" / "rig.toml")
    rec = read_log(EMPS_MAT, FIX / "emps" / "map.toml")
    published = {
        "published IDIM-LS (sym. + offset)": (95.1089, with_offset(20.3935, 203.5034, -3.1648)),
        "published IDIM-LS (asym.)": (95.1540, coulomb(20.1440, 20.6277, 166.7061, 240.4236)),
    }
    opts = {"fs": 1000.0, "estimate_mass": True}
    rows: dict[str, list[dict[str, float]]] = {}
    fits = []

    def with_mass(M: float) -> Rig:
        return replace(rig, mechanics=replace(rig.mechanics, M=M))

    a, b = halves(rec)
    per_fold: dict[str, list[float]] = {}
    for fit, held in ((a, b), (b, a)):
        model, extra = fricq_model(fit, rig, opts)
        refined, r_extra = fricq_model(fit, rig, opts, refine="kstep")
        coul, c_extra = fricq_model(fit, rig, opts, refine="kstep_coulomb")
        fits.append({"M": extra["M"], **_friction_summary(model),
                     "refined": {"M": r_extra["M"], **_friction_summary(refined)},
                     "refined_coulomb": {"M": c_extra["M"], **_friction_summary(coul)}})
        m_rig, r_rig = with_mass(extra["M"]), with_mass(r_extra["M"])
        rows.setdefault("fricq model (Karnopp; M estimated)", []).append(
            measures(held, m_rig, model))
        rows.setdefault("fricq regression (Fc, Fv; M estimated)", []).append(
            measures(held, m_rig, regression_model(model)))
        rows.setdefault(REFINED, []).append(measures(held, r_rig, refined))
        rows.setdefault("fricq, k-step refined, Coulomb + viscous only "
                        "(`--refine kstep_coulomb`)", []).append(
            measures(held, with_mass(c_extra["M"]), regression_model(coul)))
        for name, (M, fr) in published.items():
            rows.setdefault(name, []).append(measures(held, with_mass(M), fr))
        M_h, fr_h = idim_ls_asym(fit, rig.mechanics.beta)
        rows.setdefault("published recipe (IDIM-LS asym.) fitted on the fit half",
                        []).append(measures(held, with_mass(M_h), fr_h))
    # the publishers fitted the whole record, held-out half included: fricq the same way
    whole, extra = fricq_model(rec, rig, opts)
    whole_r, extra_r = fricq_model(rec, rig, opts, refine="kstep")
    for held in (a, b):
        rows.setdefault("fricq regression fitted on the whole record (as published)",
                        []).append(measures(held, with_mass(extra["M"]),
                                            regression_model(whole)))
        rows.setdefault("fricq model, k-step refined on the whole record (as published)",
                        []).append(measures(held, with_mass(extra_r["M"]), whole_r))
    for k, v in rows.items():
        per_fold[k] = [r["kstep"] for r in v]
    return [{"set": "EMPS", "model": k, **mean_measures(v), "per_fold_kstep": per_fold[k],
             "fits": fits if "fricq" in k else None} for k, v in rows.items()]


def dfki() -> list[dict[str, Any]]:
    """DFKI pendulum: two folds of the system-identification run."""
    rig = load_rig(FIX / "dfki" / "rig.toml")
    src = SHARED / "dfki-simple-pendulum" / "sysid_data_measured.csv"
    rec = read_log(src if src.exists() else FIX / "dfki" / "sysid_data_measured.csv",
                   FIX / "dfki" / "map.toml")
    pub_fr = with_offset(0.1839, 0.04707, -0.07586)
    rows: dict[str, list[dict[str, float]]] = {}
    fits = []
    a, b = halves(rec)
    for fit, held in ((a, b), (b, a)):
        # the published J and mgl: this log does not determine them (docs/realdata.md)
        model, _ = fricq_model(fit, rig, {"edge_s": 0.1})
        refined, _ = fricq_model(fit, rig, {"edge_s": 0.1}, refine="kstep")
        fits.append({**_friction_summary(model), "refined": _friction_summary(refined)})
        rows.setdefault("fricq model (Karnopp; published J, mgl)", []).append(
            measures(held, rig, model))
        rows.setdefault("fricq regression (Fc, Fv; published J, mgl)", []).append(
            measures(held, rig, regression_model(model)))
        rows.setdefault("fricq model, k-step refined", []).append(
            measures(held, rig, refined))
        rows.setdefault("published (sysid_system_identification.txt)", []).append(
            measures(held, rig, pub_fr))
    return [{"set": "DFKI pendulum", "model": k, **mean_measures(v),
             "fits": fits if "fricq" in k else None} for k, v in rows.items()]


def _bam_runs() -> list[tuple[Path, Recording]]:
    out = []
    for path in sorted((SHARED / "rhoban-bam-xl330" / "raw").glob("*.json")):
        out.append((path, read_log(path, FIX / "bam" / "map.toml")))
    return out


def bam_rig(base: Rig, rec: Recording) -> Rig:
    """The BAM rig with the run's firmware gain and supply voltage."""
    run = rec.meta["run"]
    ctrl = replace(base.controller, kp=float(run["kp"]) * XL330_ERROR_GAIN)
    act = replace(base.actuator, supply=float(run["vin"]))
    return replace(base, controller=ctrl, actuator=act)


def bam() -> list[dict[str, Any]]:
    """BAM: fit on sin_sin + up_and_down, validate on sin_time_square.

    fricq estimates the joint inertia and the gravity load beside the friction (BAM's m1
    kt and R convert the logged duty to torque): the logged duty is exactly the firmware's
    P law, but a rigid pendulum with m1's J and mgl does not explain the drive torque
    these constants give (docs/realdata.md), so fixing them would push that mismatch into
    the friction. A run whose regression fails is left out of the median (reported).
    """
    base = load_rig(FIX / "bam" / "rig.toml")
    runs = _bam_runs()
    fit_runs = [r for _, r in runs if r.meta["run"]["trajectory"] in ("sin_sin", "up_and_down")]
    held_runs = [r for _, r in runs if r.meta["run"]["trajectory"] == "sin_time_square"]
    pooled = {refine: _bam_pool(base, fit_runs, refine) for refine in ("none", "kstep")}
    pub = coulomb(0.0069659724474934286, 0.0069659724474934286, 0.010494765451601431,
                  0.010494765451601431)
    rows: dict[str, list[dict[str, float]]] = {}
    for rec in held_runs:
        rig = bam_rig(base, rec)
        for refine, (model, J, mgl, n_fits, _) in pooled.items():
            m_rig = replace(rig, mechanics=replace(rig.mechanics, J=J, mgl=mgl))
            if refine == "none":
                rows.setdefault(f"fricq model (Karnopp; J, mgl estimated; median of "
                                f"{n_fits} runs)", []).append(measures(rec, m_rig, model))
                rows.setdefault("fricq regression (Fc, Fv; J, mgl estimated)", []).append(
                    measures(rec, m_rig, regression_model(model)))
            else:
                rows.setdefault("fricq model, k-step refined (median of the refined runs)",
                                []).append(measures(rec, m_rig, model))
        rows.setdefault("published BAM m1 (commit af22604)", []).append(
            measures(rec, rig, pub))
    summary = [{"refine": k, "J": J, "mgl": mgl, **_friction_summary(m), "failed": failed}
               for k, (m, J, mgl, _, failed) in pooled.items()]
    return [{"set": "BAM XL330", "model": k, **mean_measures(v),
             "fits": summary if "fricq" in k else None}
            for k, v in rows.items()]


def _bam_pool(base: Rig, fit_runs: list[Recording], refine: str
              ) -> tuple[FrictionParams, float, float, int, list[str]]:
    """The median model of the BAM fit runs: friction, J [kg m^2], mgl [N m], the number
    of runs fitted and the names of those whose regression failed."""
    fits, failed = [], []
    for r in fit_runs:
        rep = identify(r, bam_rig(base, r), methods=("karnopp_ls",),
                       options={"karnopp_ls": {"estimate_mass": True, "gravity": True}},
                       refine=refine, refine_horizon_s=KSTEP_S)
        if rep.model is None:
            failed.append(Path(r.source).name)
            continue
        p = rep.methods["karnopp_ls"].params
        fits.append((rep.model, p["M"], p["mgl"]))  # the joint's whole load
    keys = ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "DV")
    # the median of Karnopp models: a run refined to a Stribeck curve would not pool so
    if any(m.model == "stribeck" for m, _, _ in fits):
        msg = "a BAM run was refined to a Stribeck curve: pool it explicitly"
        raise SystemExit(msg)
    med = {k: statistics.median([getattr(m, k) for m, _, _ in fits]) for k in keys}
    fs = {s: max(statistics.median([getattr(m, f"Fs_{s}") for m, _, _ in fits]),
                 med[f"Fc_{s}"]) for s in ("pos", "neg")}
    model = FrictionParams(model="karnopp", Fs_pos=fs["pos"], Fs_neg=fs["neg"], **med)
    J = statistics.median([f[1] for f in fits])
    mgl = statistics.median([f[2] for f in fits])
    return model, J, mgl, len(fits), failed


def _friction_summary(fr: FrictionParams) -> dict[str, Any]:
    keys = ("Fc_pos", "Fc_neg", "Fv_pos", "Fv_neg", "Fs_pos", "Fs_neg", "DV") + (
        ("vs",) if fr.model == "stribeck" else ())
    return {"model": fr.model, **{k: float(getattr(fr, k)) for k in keys}}


def _unit(name: str) -> tuple[float, str]:
    return (1e6, "um") if name == "EMPS" else (1e3, "mrad")


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown table of ``docs/realdata.md``."""
    head = ("| set | model | position RMSE | fit % | 50 ms prediction RMSE |\n"
            "|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        f, u = _unit(r["set"])
        lines.append(f"| {r['set']} | {r['model']} | {r['rmse'] * f:.4g} {u} | "
                     f"{r['fit']:.3f} | {r['kstep'] * f:.4g} {u} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the three sets, print the table (and the fitted parameters)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    if not SHARED.is_dir():
        print(f"needs {SHARED} (the real data sets)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows = emps() + dfki() + bam()
    print(table(rows))
    for r in rows:
        if r.get("per_fold_kstep"):
            folds = ", ".join(f"{v * 1e6:.2f}" for v in r["per_fold_kstep"])
            print(f"{r['set']} | {r['model']} | 50 ms per fold (um): {folds}")
    shown = set()
    for r in rows:
        if r.get("fits") and r["set"] not in shown:
            shown.add(r["set"])
            print(f"{r['set']}: fricq fits {json.dumps(r['fits'])}")
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
