"""Diagnose real recordings with planted (concealed) effects (issue 14, item 4).

A real record keeps its real noise, sensor chain and unmodelled dynamics; an effect can be
concealed in it exactly through the logged command. If the applied force is ``g u`` for the
logged command ``u`` (``g`` the drive gain), logging::

    u' = u - F_e(x, v, a, t) / g

makes the record look like a plant with the extra force ``F_e``: the real motion came from
``g u``, and a model that believes ``u'`` needs ``F_e`` on top to explain it. Planted here:

* ``cable_spring``: ``F_e = -k (x - x0)``, ``x0`` the median position;
* ``position_dependent_friction``: ``F_e = -dF sgn(v)`` on the band between the 40th and
  70th percentile of the position;
* ``cogging``: ``F_e = -A sin(2 pi x / pitch + 0.3)``;
* ``payload_mass``: ``F_e = -dM a``;
* ``actuator_delay``: ``u'(t) = u(t + d)`` (the applied command is the logged one, ``d``
  later);
* ``force_constant_error``: ``u' = u / s`` (the drive applies ``s g u'``).

``x`` is the logged position; ``v`` and ``a`` are smoothed from it (a Savitzky-Golay
filter of order 3, the velocity over about 30 ms and at least 7 samples, the acceleration
over the shortest window from there whose noise is at most 5 % of it: :func:`smoothed`),
the "smoothed motion" of the issue.

**Drive gains.** EMPS (current amplifier behind a voltage command): ``g = gtau`` [N/V].
BAM (voltage-driven XL330, the command a PWM duty of ``vin``): the torque is
``kt (vin u - kt w) / R``; with the same motion ``w`` on both sides the back-EMF term is the
same, so ``kt (vin u' - kt w) / R + F_e = kt (vin u - kt w) / R`` gives
``u' = u - F_e R / (kt vin)``: the inversion goes through the duty-to-torque gain
``kt vin / R`` only. The delay shifts the duty, not the back-EMF (which is physics of the
motor, not of the command path). The force-constant error ``u' = u / s`` is an error of
that gain (of the supply or of the duty-to-voltage stage); an error of ``kt`` itself would
also change the back-EMF and cannot be concealed through the duty alone. The planted duty is
not re-quantised to the register's 1/885 steps (the untouched one is).

**Magnitudes** are relative to the record's own friction: ``Fc``, the mean Coulomb level
of the untouched record's weak-form baseline. The spring, cogging and payload are sized so
their rms force over the record is ``level Fc``; the friction patch adds ``dF = level
Fc``. EMPS: levels 0.5 and 1, force-constant errors ``s = 0.9`` and ``0.8``, delays 3 and
6 ms (1 kHz). BAM (single and pooled runs): levels 1 and 2 (0.5 and 1 named nothing on
the first run, 0 of 8), ``s = 0.9`` and ``0.8`` as on EMPS, delays 2 and 3 log samples
(10.6 and 15.9 ms at 189 Hz; a delay must exceed 1.5 log samples to be told from the
command's own timing). DFKI:
levels 0.5, 1 and 2, ``s`` 0.9, 0.8 and 0.7, delays 2 and 3 samples.

**Records.** EMPS: the fixture's 24.8 s record, ``fixtures/realdata/emps/rig.toml``
(published mass). BAM: every run of ``../shared/realdata/rhoban-bam-xl330/raw`` with the
motor driving (``sin_sin``, ``up_and_down``, ``sin_time_square`` at the four servo gains;
``lift_and_drop`` switches the torque off), or the fixture's two runs without
``../shared``; each with the fixture rig, the controller's ``kp`` of its own register gain
(the log's top-level ``kp``) and the joint's inertia and gravity load calibrated on the
untouched record (:func:`calibrated`); ``bam-*_published`` is the untouched record with the
file's own J and mgl, reported only. ``bampool-<kp>``: the ``sin_sin`` and
``sin_time_square`` runs of one servo gain diagnosed together (``fricq diagnose LOG1 LOG2``,
:func:`fricq.diagnose.pipeline.pool_records`), J and mgl calibrated on both, each effect
planted into both runs with one anchor, band and size over their samples (relative to the
pooled baseline's Fc). Those two trajectories calibrate alike at each gain (J 0.0046 and
0.0033, mgl 0.262 and 0.266 kg m^2, N m at kp 100; 0.0050/0.0052, 0.407/0.399 at kp 800);
``up_and_down``, a one-way lift, does not (J 0.0004-0.0017, mgl 0.44-0.63), and pooled
with them its misfit left a friction patch in two untouched pools. ``bampool-all``
(:data:`BAM_ALL`): the same two trajectories at all four gains (8 runs of one servo, 48 s),
each run under its own gain (``diagnose(recs, [rig_1, ...])``, ``fricq diagnose LOG1 ...
--rig R1 ...``), J and mgl calibrated on all eight, each effect planted into all eight
with one anchor, band and size; the table counts it as a set of its own. A record fricq
refuses keeps its one-line error in the table. DFKI: the fixture's 3.9 s system-identification
run, rig file as is.

Scores per planted record: ``named`` when the first finding (the first the untouched
record does not hold) is the planted effect or lists it among its equal alternatives;
``error %`` of the planted parameter (spring ``k``; patch ``dF = gain Fc_diag``; cogging
amplitude; payload ``dM``; delay; ``1 - s`` of the force constant); ``kept`` when every
finding of the untouched record is still found. The second table counts, per set and
effect, the planted records named and those also within 30 % (the issue's target:
>= 80 %).

**Sized by the stated limit** (``--sizing limit``, a second experiment into ``--limit-out``):
each effect at :data:`LIMIT_MULTIPLES` (2x and 4x) the untouched record's own stated limit
(:func:`limit_levels`; a cogging's and patch's at the planted pitch and band), case ids
``<record>/<effect>/x2``; a record stating no limit (or a multiple with ``s <= 0`` or outside
the catalogue's G6 range) is stored as "not plantable" with its reason.

Run: ``PYTHONPATH=. python benchmarks/diagnose/planted.py [--boot 19] [--only bam]
[--force]``; results go to ``benchmarks/diagnose/results_planted.json`` (resumable: a case
already there is not run again), the table is printed (``--table`` prints it without
running). The diagnoses call :func:`fricq.diagnose.diagnose`, the one library function of
``fricq diagnose``, with the rig file's stated keys as the CLI passes them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import savgol_coeffs, savgol_filter

from fricq.diagnose import diagnose
from fricq.diagnose.calibrate import infer_sensor_chain
from fricq.diagnose.catalogue import EFFECTS
from fricq.diagnose.limits import detection_limit
from fricq.diagnose.pipeline import (
    SELECT_SHARE,
    DiagnosisResult,
    pool_records,
)
from fricq.diagnose.rigs import (
    back_emf,
    drive_gain,
    known_force,
    plant_mechanics,
    plant_weak_data,
)
from fricq.diagnose.select import (
    MIN_CV_GAIN,
    MIN_FOLDS_WON,
    N_FOLDS,
    _fold_gain,
    _held_out,
    _segment_costs,
    _shooting_cap,
    build_equations,
    cart_model,
    lsq,
    shooting_horizon,
    slide_segments,
)
from fricq.diagnose.text import limit_not_reached
from fricq.errors import FricqError
from fricq.identify import identify
from fricq.io import read_log
from fricq.io.recording import Recording
from fricq.rig import Rig, load_rig, stated_keys

ROOT = Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures" / "realdata"
OUT = Path(__file__).with_name("results_planted.json")
#: The limit-sized experiment's results (``--sizing limit``).
OUT_LIMIT = Path(__file__).with_name("results_planted_limit.json")
#: The 16 BAM runs in ``<repo>/../shared/realdata`` (or two levels up, from a worktree;
#: read-only; the fixture holds two of them).
BAM_RAW = next((p / "shared" / "realdata" / "rhoban-bam-xl330" / "raw"
                for p in (ROOT.parent, ROOT.parent.parent)
                if (p / "shared" / "realdata").is_dir()), FIX / "bam")
#: The XL330 firmware's P law in duty per rad for its register gain ``kp``:
#: ``kp (4096 / 2 pi) / (256 * 885)`` (fixtures/realdata/bam/rig.toml).
BAM_KP_PER_REGISTER = (4096 / (2 * np.pi)) / (256 * 885)
#: BAM trajectories planted into: every run with the motor driving (``lift_and_drop``
#: switches the torque off, so its logged duty is not the applied command).
BAM_TRAJECTORIES = ("sin_sin", "up_and_down", "sin_time_square")
#: The runs of one servo gain pooled (``bampool-<kp>``), and of every gain
#: (:data:`BAM_ALL`): those whose rigid-joint calibration agrees (see the module docstring).
BAM_POOLED = ("sin_sin", "sin_time_square")
#: The pool of the :data:`BAM_POOLED` runs of all servo gains, each under its own gain.
BAM_ALL = "bampool-all"


#: logs, mapping, rig file, calibrate, the controller's kp per log (or None: the rig file's)
Entry = tuple[tuple[Path, ...], Path, Path, bool, tuple[float, ...] | None]


def _bam_records() -> dict[str, Entry]:
    """BAM runs with the motor on: the 12 of ``../shared`` or, without it, the fixture's 2;
    each alone, the runs of one servo gain pooled (``bampool-<kp>``) and those of every
    gain pooled (:data:`BAM_ALL`, when there are several gains)."""
    logs = sorted(BAM_RAW.glob("*.json")) if BAM_RAW.is_dir() else []
    if not logs:
        logs = sorted((FIX / "bam").glob("*.json"))
    out: dict[str, Entry] = {}
    pools: dict[int, list[Path]] = {}
    for log in logs:
        meta = json.loads(log.read_text())
        if meta.get("trajectory") not in BAM_TRAJECTORIES:
            continue
        name = f"bam-{meta['kp']}-{meta['trajectory']}"
        out[name] = ((log,), FIX / "bam" / "map.toml", FIX / "bam" / "rig.toml", True,
                     (float(meta["kp"]) * BAM_KP_PER_REGISTER,))
        if meta["trajectory"] in BAM_POOLED:
            pools.setdefault(int(meta["kp"]), []).append(log)
    for kp, group in sorted(pools.items()):
        if len(group) > 1:
            out[f"bampool-{kp}"] = (tuple(group), FIX / "bam" / "map.toml",
                                    FIX / "bam" / "rig.toml", True,
                                    (kp * BAM_KP_PER_REGISTER,) * len(group))
    if len(pools) > 1:  # in time order, each run under its own gain
        every = sorted((log, kp) for kp, group in pools.items() for log in group)
        out[BAM_ALL] = (tuple(log for log, _kp in every), FIX / "bam" / "map.toml",
                        FIX / "bam" / "rig.toml", True,
                        tuple(kp * BAM_KP_PER_REGISTER for _log, kp in every))
    return out


#: Records: name -> (logs diagnosed together, mapping, rig file, calibrate J and mgl on the
#: untouched record, per log the controller's kp to state instead of the rig file's, or None)
RECORDS: dict[str, Entry] = {
    "emps": ((ROOT / "fixtures" / "io" / "emps" / "DATA_EMPS.mat",), FIX / "emps" / "map.toml",
             FIX / "emps" / "rig.toml", False, None),
    **_bam_records(),
    "dfki": ((FIX / "dfki" / "sysid_data_measured.csv",), FIX / "dfki" / "map.toml",
             FIX / "dfki" / "rig.toml", False, None),
}


def family(name: str) -> str:
    """``emps``, ``bam`` or ``dfki``: the magnitudes and pitch of a record's set."""
    return name.split("-")[0]


#: Relative magnitudes (see the module docstring) and the cogging pitch per set.
FORCE_LEVELS = {"emps": (0.5, 1.0), "bam": (1.0, 2.0), "bampool": (1.0, 2.0),
                "dfki": (0.5, 1.0, 2.0)}
SCALES = {"emps": (0.9, 0.8), "bam": (0.9, 0.8), "bampool": (0.9, 0.8),
          "dfki": (0.9, 0.8, 0.7)}
DELAYS = {"emps": (0.003, 0.006), "bam": (2, 3), "bampool": (2, 3),
          "dfki": (2, 3)}  # EMPS in s; else samples
PITCH = {"emps": 0.02, "bam": 0.04, "bampool": 0.04, "dfki": 0.04}
#: The parameter scored per effect.
SCORED = {"cable_spring": "k", "position_dependent_friction": "delta_F",
          "cogging": "amplitude", "payload_mass": "delta_M", "actuator_delay": "delay",
          "force_constant_error": "one_minus_scale"}


def calibrated(recs: list[Recording], rig: Rig, given: frozenset[str]
               ) -> tuple[Rig, dict[str, float]]:
    """`rig` with the joint's inertia and gravity load fitted on `recs` in the diagnosis'
    own weak form (the drive gain and back-EMF as the rig file states them); several
    records are pooled as the diagnosis pools them (:func:`fricq.diagnose.pipeline.
    pool_records`), every row used.

    The weak-form rows of :mod:`fricq.diagnose` with a zero inertia and gravity load:
    ``int phi (D + K) = J int phi'' x + mgl int phi sin(x) + int phi F`` on the clean-slide
    windows of the whole record, with the Karnopp baseline's columns for ``F``. (The
    filtered-derivative regression of ``identify --estimate-mass --gravity`` gives
    J = 0.00455 kg m^2, mgl = 0.283 N m on this record, the weak form 0.00501 and 0.361;
    with identify's values the diagnosis of the untouched record finds a 34 %
    force-constant error. Both are stored in the results.)

    With :data:`CALIBRATE_TIMING` (``--no-timing`` turns it off) the command's own timing
    too, as ``[sensors] command_delay`` (:func:`command_timing`): a planted delay is then
    read relative to the record's own timing, as a planted mass is read relative to the
    calibrated inertia (docs/realdata.md, "Delays on a slow log").
    """
    zero = replace(rig, mechanics=replace(rig.mechanics, mgl=0.0))
    chain = infer_sensor_chain(recs[0], zero, given)
    if len(recs) == 1:
        wd = plant_weak_data(recs[0], zero, hold=chain.hold_weight)
    else:
        dt = float(np.median([r.sample_time for r in recs]))
        wd = pool_records([plant_weak_data(r, zero, hold=chain.hold_weight, dt=dt)
                           for r in recs])[0]
    mech = replace(plant_mechanics(zero), M=0.0)
    # every row, the held-out quarter too: on the selection rows alone (the first 4.5 s of
    # a 6 s run) J moved by up to 26 % (kp 100 sin_time_square: 0.0033 -> 0.0025 kg m^2)
    # and the untouched kp 100 and 200 sin_time_square runs named a 5-sample delay or lag
    eq = build_equations(wd, mech, [], select_until=float(wd.t[-1]))
    X = np.column_stack([eq.cart_X, wd.project(wd.x, "ddphi"), wd.project(np.sin(wd.x))])
    c = lsq(X[eq.cart_rows], eq.cart_y[eq.cart_rows])
    J, mgl = float(c[-2]), float(c[-1])
    rig = replace(rig, mechanics=replace(rig.mechanics, J=J, mgl=mgl))
    meta = {"J": J, "mgl": mgl}
    if CALIBRATE_TIMING:
        d = command_timing(recs, rig, chain.hold_weight, chain.x_step_m
                           or chain.x_step_log_m or 1e-6)
        rig = replace(rig, sensors=replace(rig.sensors, command_delay=d))
        meta["command_delay"] = d
    if len(recs) > 1:
        return rig, meta
    rep = identify(recs[0], zero, methods=("karnopp_ls",),
                   options={"karnopp_ls": {"estimate_mass": True, "gravity": True}})
    p = rep.methods["karnopp_ls"].params  # empty where identify finds no model
    return rig, {**meta, "identify_J": float(p.get("M", np.nan)),
                 "identify_mgl": float(p.get("mgl", np.nan))}


def load_record(name: str) -> tuple[list[Recording], list[Rig], frozenset[str]]:
    """The logs of record `name` (:data:`RECORDS`), one rig per log under its own servo
    gain (one rig where they agree; the rig file states kp 400's), and the keys the rig
    file states."""
    logs, mapping, rig_path, _calib, kp = RECORDS[name]
    recs = [read_log(log, mapping) for log in logs]
    rig = load_rig(rig_path)
    rigs = [rig] if kp is None else [replace(rig, controller=replace(rig.controller, kp=k))
                                     for k in kp]
    if all(g == rigs[0] for g in rigs):
        rigs = rigs[:1]
    return recs, rigs, stated_keys(rig_path)


def calibrated_rigs(recs: list[Recording], rigs: list[Rig], given: frozenset[str]
                    ) -> tuple[list[Rig], dict[str, float], frozenset[str]]:
    """`rigs` with the joint's J, mgl and command timing calibrated on `recs`
    (:func:`calibrated`; the controllers stay each rig's own), what was calibrated, and
    the keys then stated."""
    cal, meta = calibrated(recs, rigs[0], given)
    return ([replace(g, mechanics=cal.mechanics, sensors=cal.sensors) for g in rigs], meta,
            given | {"rig.J", "rig.mgl"})


#: Calibrate the command's timing on the untouched record (:func:`command_timing`).
CALIBRATE_TIMING = True
#: Conceal the force effects exactly for the untouched record's own load-dependent
#: friction (``--exact-load``, :func:`own_load_mu`); off, the issue's ``u' = u - F_e / g``.
EXACT_LOAD = False
#: The command shifts [log samples] the timing calibration tries.
TIMING_SHIFTS = np.arange(-6.0, 6.25, 0.25)


def command_timing(recs: list[Recording], rig: Rig, hold: float, q: float) -> float:
    """The untouched record's own command timing [s]: the ``[sensors] command_delay`` whose
    shifted command the delay profile's multiple shooting (:func:`fricq.diagnose.select.
    shooting_horizon`, its capped costs) predicts best, over :data:`TIMING_SHIFTS`, with
    the calibrated inertia and gravity load; pooled records are pooled as the diagnosis
    pools them. 0 where the profile does not resolve it: the best shift at the grid's end,
    or not winning held out against no shift as a delay must (gate G2: a gain of
    ``MIN_CV_GAIN`` in ``MIN_FOLDS_WON`` of ``N_FOLDS`` folds, each fold's own pick)."""
    dt = float(np.median([r.sample_time for r in recs]))
    wds = [plant_weak_data(r, rig, hold=hold, dt=dt) for r in recs]
    wd, t_sel = pool_records(wds) if len(wds) > 1 else (wds[0], float(
        wds[0].t[0] + SELECT_SHARE * (wds[0].t[-1] - wds[0].t[0])))
    eq = build_equations(wd, plant_mechanics(rig), [], select_until=t_sel)
    horizon = shooting_horizon(wd)
    starts = slide_segments(wd, horizon, t0=0.0, t1=t_sel)
    t = wd.t - wd.t[0]
    cur = eq.ctx.current
    raw = np.array([_segment_costs(wd, eq, cart_model(eq, wd, Fs=(0.0, 0.0),
                                                      current=np.interp(t - s * dt, t, cur)),
                                   starts, horizon, q, np.inf) for s in TIMING_SHIFTS])
    zero = TIMING_SHIFTS.size // 2
    costs = np.minimum(raw, _shooting_cap(raw[zero], raw))
    best = int(np.argmin(costs.sum(axis=1)))
    # a timing the profile does not resolve is not stated: on time unless the shift wins
    # held out as a delay must (G2: every fold's own pick), off the grid's ends (G6)
    folds = np.minimum(N_FOLDS - 1, np.arange(starts.size) * N_FOLDS // max(starts.size, 1))
    gain, won = _fold_gain(*_held_out(costs, costs[zero], folds)[:2])
    if best in (0, TIMING_SHIFTS.size - 1) or gain < MIN_CV_GAIN or won < MIN_FOLDS_WON:
        return 0.0
    return float(TIMING_SHIFTS[best] * dt)


#: Largest share of the planted payload's acceleration that its noise may be (rms).
ACCEL_NOISE_SHARE = 0.05


def smoothed(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of the logged position (Savitzky-Golay, order 3).

    The velocity on ~30 ms (at least 7 samples). The acceleration, differentiated once
    more, on the shortest window from there whose noise is at most
    :data:`ACCEL_NOISE_SHARE` of its rms: the position's noise ``s`` is read from the
    residual of the 30 ms cubic (``s^2 = mean(r^2) / (1 - h0)``, ``h0`` the smoother's
    centre weight; quantisation and the log clock's jitter together), the acceleration's
    is ``s |h2|`` with ``h2`` the second-derivative weights. On 30 ms a payload planted on
    BAM's 189 Hz logs was up to 58 % (rms) the encoder's twice-differentiated noise (and
    its jitter's), and on DFKI's position more than the motion: the record then held a
    force no payload exerts, with 74-2500x the untouched command's power above a quarter
    of the log rate.
    """
    dt = float(np.median(np.diff(rec.t)))
    x = np.asarray(rec.x, dtype=float)
    n = max(7, int(round(0.03 / dt)) | 1)
    v = savgol_filter(x, n, 3, deriv=1, delta=dt)
    s = float(np.sqrt(np.mean((x - savgol_filter(x, n, 3)) ** 2)
                      / (1.0 - savgol_coeffs(n, 3)[n // 2])))
    while True:
        a = savgol_filter(x, n, 3, deriv=2, delta=dt)
        noise = s * float(np.linalg.norm(savgol_coeffs(n, 3, deriv=2, delta=dt)))
        if noise <= ACCEL_NOISE_SHARE * float(np.sqrt(np.mean(a**2))) or n + 2 > x.size // 4:
            return v, a
        n += 2


def plant(recs: list[Recording], rig: Rig, effect: str, level: float, fc: float, name: str,
          load_mu: float = 0.0) -> tuple[list[Recording], dict[str, float]]:
    """`recs` with `effect` concealed in their logged commands; returns them and the
    truth. Pooled records get the same effect, sized on all of them together (anchor,
    band and rms over their samples).

    `load_mu`: the untouched record's own load-dependent friction ``mu`` (its finding;
    0 without one). ``u' = u - F_e / g`` is exact only for a friction that does not
    depend on the drive: the record's real friction follows the real drive ``D``, a
    model reading ``u'`` evaluates ``mu |F_ext - D'|`` on ``D' = D - F_e``. With
    `load_mu` the force effects (spring, patch, cogging, payload) are concealed exactly
    for the record's own found model instead (:func:`_conceal`); delay and force
    constant stay as they are (a real delay or gain error shifts the load the same way).

    The force effects are concealed through the rig's command timing: where the
    diagnosis applies the logged command ``tau = [sensors] command_delay`` late (the
    record's own timing, :func:`calibrated`), the force of the motion at ``t`` goes into
    the command logged at ``t - tau``: ``u'(t) = u(t) - F_e(t + tau) / g``. Concealed at
    ``t`` itself the record held ``F_e`` of the motion ``tau`` earlier (on bam-100-sin_time_square,
    14.6 ms: a cogging there was missed at 2x and 4x its stated limit; concealed this way
    it was named at both, within 4 %). Sizes and bands are of the logged motion.
    """
    tau = rig.sensors.command_delay
    motion = [(np.asarray(r.x, dtype=float), *smoothed(r)) for r in recs]
    x, v, a = (np.concatenate(c) for c in zip(*motion, strict=True))
    # the motion tau ahead, the record's last sample held beyond it (np.interp)
    xd, vd, ad = (np.concatenate([np.interp(r.t + tau, r.t, m[j]) for r, m in
                                  zip(recs, motion, strict=True)]) for j in range(3))
    truth: dict[str, float]
    if effect == "cable_spring":
        x0 = float(np.median(x))
        k = level * fc / float(np.sqrt(np.mean((x - x0) ** 2)))
        fe, truth = -k * (xd - x0), {"k": k, "x0": x0}
    elif effect == "position_dependent_friction":
        lo, hi = (float(q) for q in np.percentile(x, [40, 70]))
        dF = level * fc
        fe = -dF * np.sign(vd) * ((xd >= lo) & (xd <= hi))
        truth = {"delta_F": dF, "x_lo": lo, "x_hi": hi}
    elif effect == "cogging":
        pitch = PITCH[family(name)]
        amp = level * fc * np.sqrt(2.0)
        fe, truth = -amp * np.sin(2 * np.pi * xd / pitch + 0.3), {"amplitude": amp,
                                                                  "pitch": pitch}
    elif effect == "payload_mass":
        dM = level * fc / float(np.sqrt(np.mean(a**2)))
        fe, truth = -dM * ad, {"delta_M": dM}
    elif effect == "actuator_delay":
        dt = float(np.median(np.concatenate([np.diff(r.t) for r in recs])))
        d = level if family(name) == "emps" else level * dt
        return ([replace(r, i=np.interp(r.t + d, r.t, r.i), source=f"{r.source}+delay{d:.4g}")
                 for r in recs], {"delay": d})
    elif effect == "force_constant_error":
        return ([replace(r, i=r.i / level, source=f"{r.source}+scale{level:g}")
                 for r in recs], {"scale": level, "one_minus_scale": 1.0 - level})
    else:
        raise ValueError(effect)
    ends = np.cumsum([0] + [r.t.size for r in recs])
    u = np.concatenate([np.asarray(r.i, dtype=float) for r in recs])
    du = _conceal(rig, xd, vd, u, fe, load_mu) - u  # the motion the command acts on
    return [replace(r, i=np.asarray(r.i) + du[ends[k]:ends[k + 1]],
                    source=f"{r.source}+{effect}{level:g}")
            for k, r in enumerate(recs)], truth


def _conceal(rig: Rig, x: np.ndarray, v: np.ndarray, u: np.ndarray, fe: np.ndarray,
             mu: float) -> np.ndarray:
    """The logged command ``u'`` that makes a model with the load friction ``mu |F_ext -
    D| sgn(v)`` (:func:`fricq.diagnose.catalogue.gear_load`: ``D = g u + emf`` the drive
    torque, ``F_ext`` the gravity load) and the extra force `fe` reproduce the motion
    that ``u`` drove: ``D' - mu sgn(v) |F_ext - D'| = D - mu sgn(v) |F_ext - D| - fe``
    [N or N m], solved per sample (its left side rises with ``D'``, slopes ``1 +/- mu``,
    so there is one solution, on the side of ``F_ext`` where ``c`` lies). ``mu = 0``
    gives ``u - fe / g``. Exact for that model up to the smoothed ``v`` (back-EMF, the
    sign of the motion) standing in for the weak form's own."""
    g = drive_gain(rig)
    emf = back_emf(rig, v)
    ext = known_force(rig, x, v) - emf
    s = np.sign(v)
    drive = g * u + emf
    c = drive - mu * s * np.abs(ext - drive) - fe
    above = (c - mu * s * ext) / (1.0 - mu * s)
    below = (c + mu * s * ext) / (1.0 + mu * s)
    return (np.where(c >= ext, above, below) - emf) / g


def cases(name: str, sizing: str = "fc") -> list[tuple[str, str, float]]:
    """``(case id, effect, level)`` of one record, the untouched one first. With `sizing`
    ``"limit"`` (:data:`LIMIT_MULTIPLES`) the level is the multiple of the untouched
    record's stated limit, converted when the case runs (:func:`limit_level`), and the
    case id ends in ``x<multiple>``."""
    out = [(f"{name}/untouched", "", 0.0)]
    if sizing == "limit":
        return out + [(f"{name}/{eff}/x{m:g}", eff, m) for eff in LIMIT_KEY
                      for m in LIMIT_MULTIPLES]
    for eff in ("cable_spring", "position_dependent_friction", "cogging", "payload_mass"):
        out += [(f"{name}/{eff}/{lv:g}", eff, lv) for lv in FORCE_LEVELS[family(name)]]
    out += [(f"{name}/actuator_delay/{d:g}", "actuator_delay", d) for d in DELAYS[family(name)]]
    out += [(f"{name}/force_constant_error/{s:g}", "force_constant_error", s)
            for s in SCALES[family(name)]]
    return out


def summary(d: dict[str, Any]) -> dict[str, Any]:
    """What the table needs from a diagnosis JSON."""
    wf = d["baseline"]["weak_form"]
    return {"verdict": d["verdict"],
            "findings": [{"effect": f["effect"], "parameters": f["parameters"],
                          "alternatives": f["alternatives"],
                          "alternative_parameters": f.get("alternative_parameters", {}),
                          "cv_gain": f["gates"].get("cv_gain")} for f in d["findings"]],
            "fc_weak": 0.5 * (abs(wf["Fc_pos"]) + abs(wf["Fc_neg"])),
            "weak_form": wf, "floor_ratio": d["evidence"].get("floor_ratio"),
            "sanity_flags": d["evidence"].get("sanity", {}).get("flags", []),
            "null": d["evidence"].get("null", {}).get("kind"),
            "strongest_rejected": d["evidence"].get("strongest_rejected"),
            "units": d["baseline"].get("units"),
            # what the detectability check needs: the stated limits, the first step's
            # candidates with their gate values, and the nulls' maxima (gate G4)
            "minimum_detectable": d["minimum_detectable"],
            "candidates": d["candidates"],
            "bootstrap_null_max": d["evidence"].get("bootstrap_null_max")}


def _names(f: dict[str, Any] | None, effect: str) -> bool:
    """`f` names `effect`: it is the effect, lists it as an equal alternative, or is its
    exact confound (a payload and a force-constant error, :func:`score`)."""
    if f is None:
        return False
    return (f["effect"] == effect or effect in f["alternatives"]
            or (effect, f["effect"]) in EXACT_CONFOUNDS)


#: (planted effect, finding) pairs that are the same record exactly (DIAGNOSE.md 0.4): a
#: payload ``dM`` on inertia ``M`` is a drive gain ``s = M / (M + dM)`` with the friction
#: scaled by ``s`` (``s g u = M a + s F``), which the baseline refits; the plant-2 benchmark
#: accepts both ways too (``benchmarks/plant2/cases.py``, S9 and S9m)
EXACT_CONFOUNDS = {("payload_mass", "force_constant_error"),
                   ("force_constant_error", "payload_mass")}


def _confound_value(effect: str, finding: dict[str, Any], inertia: float) -> float:
    """The planted effect's scored parameter that its exact confound `finding` implies:
    ``dM = M (1 / s - 1)`` [kg or kg m^2] from a scale, ``1 - s = dM / (M + dM)`` from a
    payload."""
    if effect == "payload_mass":
        return inertia * (1.0 / finding["parameters"]["scale"] - 1.0)
    dm = finding["parameters"]["delta_M"]
    return dm / (inertia + dm)


def score(effect: str, truth: dict[str, float], s: dict[str, Any],
          untouched: dict[str, Any] | None, inertia: float | None = None) -> dict[str, Any]:
    """Named first (or among equal alternatives), parameter error, untouched findings kept.

    ``named_first`` is strict (the first finding); ``named_first_new`` also counts the
    first finding that the untouched record does not already hold (a real rig's own
    finding may rightly stay first); the parameter is scored on the finding that names it.
    A payload named as its exact confound, a force-constant scale (or the other way), is
    scored on the parameter the confound implies (:func:`_confound_value`; `inertia`: the
    rig's mass [kg] or the joint's inertia [kg m^2] the diagnosis was given).
    """
    old = {f["effect"] for f in untouched["findings"]} if untouched is not None else set()
    first0 = s["findings"][0] if s["findings"] else None
    strict = _names(first0, effect)
    new = [f for f in s["findings"] if f["effect"] not in old]
    first = new[0] if new else None
    if strict:  # the first finding itself (the untouched record may hold the same effect)
        first = first0
    named = _names(first, effect)
    params = None
    if first is not None and first["effect"] == effect:
        params = first["parameters"]
    elif first is not None and effect in first["alternative_parameters"]:
        params = first["alternative_parameters"][effect]
    value = None
    if params is not None:
        if effect == "position_dependent_friction":
            value = params["gain"] * s["fc_weak"]
        elif effect == "force_constant_error":
            value = 1.0 - params["scale"]
        else:
            value = params[SCORED[effect]]
    elif named and first is not None and inertia is not None and (
            effect, first["effect"]) in EXACT_CONFOUNDS:
        value = _confound_value(effect, first, inertia)
    key = SCORED[effect]
    err = None if value is None else 100.0 * (value - truth[key]) / truth[key]
    kept = True
    if untouched is not None:
        have = {f["effect"] for f in s["findings"]}
        kept = all(f["effect"] in have for f in untouched["findings"])
    return {"named_first": strict, "named_first_new": named,
            "first": first0["effect"] if first0 else None,
            "first_new": first["effect"] if first else None,
            "value": value, "truth": truth[key], "error_pct": err, "kept": kept}


#: The coefficient of each planted effect in ``minimum_detectable`` (the patch's is its
#: gain, ``dF`` over the untouched record's Coulomb level).
LIMIT_KEY = {"cable_spring": "k", "position_dependent_friction": "gain",
             "cogging": "amplitude", "payload_mass": "delta_M", "actuator_delay": "delay",
             "force_constant_error": "one_minus_scale"}
#: Gates in the order a candidate meets them (G4, the null, last).
GATE_NAMES = (("effect_size", "G1 effect size"), ("cross_validation", "G2 held out"),
              ("information_criterion", "G3 BIC"), ("physics", "G6 physics"))


def detectability(effect: str, truth: dict[str, float], s: dict[str, Any] | None,
                  sc: dict[str, Any], untouched: dict[str, Any],
                  at_planted: float | None = None) -> dict[str, Any]:
    """The planted magnitude against the untouched record's stated ``minimum_detectable``
    (a cogging's or patch's at the planted pitch or band, `at_planted`, from
    :func:`fricq.diagnose.limits.detection_limit` on the untouched record; else at the
    stated one nearest it, ``by_at``) and, for a miss, why: ``below`` the limit (an
    honest miss) or ``above`` it and then the first gate the planted effect's first-step
    candidate failed (``candidates``), else G4 (its gain not above the first null's
    maximum) or ``outranked`` (it passed every gate and another effect was named), or
    ``parameter`` (named, off by > 30 %)."""
    key = LIMIT_KEY[effect]
    stated = untouched.get("minimum_detectable", {}).get(effect, {})
    lim = stated.get(key)
    # a gridded effect's limit at the stated profiled value nearest the planted one
    near = [(abs(np.log(b["at"] / truth["pitch"])) if effect == "cogging" else
             abs(b["at"][0] - truth["x_lo"]) + abs(b["at"][1] - truth["x_hi"]), b[key])
            for b in stated.get("by_at", []) if effect in ("cogging",
                                                           "position_dependent_friction")]
    if at_planted is not None:
        lim = at_planted
    elif near:
        lim = min(near)[1]
    planted = (truth["delta_F"] / untouched["fc_weak"] if effect ==
               "position_dependent_friction" else truth[SCORED[effect]])
    ratio = None if not lim else float(planted / lim)
    within = sc["error_pct"] is not None and abs(sc["error_pct"]) <= 30.0
    hit = bool(sc["named_first_new"] and within)
    out: dict[str, Any] = {"planted": planted, "limit": lim, "ratio": ratio, "hit": hit,
                           "side": None if ratio is None else
                           ("above" if ratio >= 1.0 else "below"),
                           "limit_note": stated.get("note", "")}
    if hit:
        out["why"] = ""
        return out
    if sc["named_first_new"]:
        out["why"] = "parameter"
        return out
    cand = (s or {}).get("candidates", {}).get(effect)
    if cand is None:
        out["why"] = "refused" if s is None else "no candidate"
        return out
    out["cv_gain"], out["folds_won"], out["dbic"] = (cand["cv_gain"], cand["folds_won"],
                                                     cand["dbic"])
    failed = [label for g, label in GATE_NAMES if not cand["gates"][g]]
    nulls = (s or {}).get("bootstrap_null_max") or [None]
    if failed:
        out["why"] = failed[0]
    elif nulls[0] is not None and cand["cv_gain"] <= nulls[0]:
        out["why"] = "G4 null"
    else:
        out["why"] = "outranked"
    out["null_max"] = nulls[0]
    return out


#: The multiples of the untouched record's stated detection limit ``--sizing limit``
#: plants each effect at (fixed before any result: at 2x-4x the limit the gates G1-G3
#: pass by the limit's own account, so a miss there is the limit or the selection).
LIMIT_MULTIPLES = (2.0, 4.0)
#: The catalogue parameter (its G6 range, ``fricq.diagnose.catalogue``) of each planted
#: effect, from the scored truth: a patch's gain, a force constant's scale, a cogging's
#: pitch.
_G6_PARAM = {"cable_spring": "k", "position_dependent_friction": "gain",
             "cogging": "pitch", "payload_mass": "delta_M", "actuator_delay": "delay",
             "force_constant_error": "scale"}


def stated_limit(effect: str, untouched: dict[str, Any], base: DiagnosisResult | None,
                 truth: dict[str, float]) -> tuple[float | None, dict[str, Any]]:
    """The untouched record's stated limit of `effect` (:data:`LIMIT_KEY`; a cogging's
    or patch's at the pitch or band of `truth`, :func:`_limit_at_planted`) and what the
    record states with it (basis, note); ``None`` with a ``reason`` where it states none
    (no coefficient, or a scan that never passed: "not reached")."""
    stated = untouched.get("minimum_detectable", {}).get(effect, {})
    info = {k: stated[k] for k in ("basis", "note") if k in stated}
    lim = stated.get(LIMIT_KEY[effect])
    if effect in ("cogging", "position_dependent_friction"):
        at = _detection_at_planted(base, effect, truth)
        if at is None:
            return None, {**info, "reason": "no untouched diagnosis to state the limit at "
                          "the planted pitch or band"}
        lim, info = at[LIMIT_KEY[effect]], {k: at[k] for k in ("basis", "note") if k in at}
    if lim is None or not np.isfinite(lim) or lim <= 0:
        return None, {**info, "reason": "no stated limit"}
    if limit_not_reached(info):
        return None, {**info, "limit": float(lim), "reason": "no stated limit: "
                      + info["basis"]}
    return float(lim), info


def limit_level(recs: list[Recording], rig: Rig, effect: str, target: float, fc: float,
                name: str) -> float:
    """The :func:`plant` level that plants `effect` with its limit coefficient
    (:data:`LIMIT_KEY`) equal to `target`: a spring's ``k`` [N/m or N m/rad], a patch's
    gain (``dF / fc``, `fc` the untouched record's Coulomb level as :func:`detectability`
    converts it), a cogging's amplitude, a payload's ``dM``, a delay [s], a force
    constant's ``1 - s``. Every plant but the force constant's is linear in its level, so
    the level is `target` over the parameter :func:`plant` gives at level 1 (one way to
    size them: :func:`plant`'s)."""
    if effect == "force_constant_error":
        return 1.0 - target
    if effect == "position_dependent_friction":
        return target
    unit = plant(recs, rig, effect, 1.0, fc, name)[1][SCORED[effect]]
    return target / unit


def planted_value(effect: str, truth: dict[str, float], fc: float) -> float:
    """The planted limit coefficient (:data:`LIMIT_KEY`) of `truth`: a patch's gain
    ``dF / fc``, else the scored parameter (:data:`SCORED`)."""
    if effect == "position_dependent_friction":
        return truth["delta_F"] / fc
    return truth[SCORED[effect]]


def limit_levels(recs: list[Recording], rig: Rig, name: str, effect: str, multiple: float,
                 untouched: dict[str, Any], base: DiagnosisResult | None
                 ) -> dict[str, Any]:
    """`effect` at `multiple` times the untouched record's stated limit: ``level`` (for
    :func:`plant`), ``limit``, ``target`` (the planted coefficient) and what the record
    states with the limit; or, not plantable, ``level`` None and the ``reason`` (no stated
    limit; ``s <= 0``; the planted parameter outside the catalogue's G6 range)."""
    fc = untouched["fc_weak"]
    unit_truth = plant(recs, rig, effect, 1.0, fc, name)[1]  # the planted pitch and band
    lim, info = stated_limit(effect, untouched, base, unit_truth)
    out: dict[str, Any] = {"multiple": multiple, "limit": lim, **info, "level": None}
    if lim is None:
        return out
    target = multiple * lim
    level = limit_level(recs, rig, effect, target, fc, name)
    out["target"] = target
    p = _G6_PARAM[effect]
    value = {"gain": target, "scale": level, "pitch": unit_truth.get("pitch")}.get(p, target)
    lo, hi = EFFECTS[effect].ranges.get(p, (-np.inf, np.inf))
    if effect == "force_constant_error" and level <= 0:
        out["reason"] = f"not physical: s = 1 - {target:.3g} <= 0"
    elif not lo <= value <= hi:
        out["reason"] = (f"G6: the planted {p} = {value:.4g} lies outside the catalogue's "
                         f"range [{lo:g}, {hi:g}]")
    else:
        out["level"] = level
    return out


def _diagnosed(rec: list[Recording], rig: Rig | list[Rig], n_boot: int,
               given: frozenset[str]
               ) -> tuple[dict[str, Any] | None, str, float, DiagnosisResult | None]:
    """``(summary, error, seconds, result)`` of one diagnosis (`rig`: one, or one per
    log); a record fricq refuses keeps its one-line error (``summary`` None) and is
    reported, not dropped."""
    t0 = time.time()
    try:
        res = diagnose(rec, rig, n_boot=n_boot, given=given)
        s, err = summary(res.to_dict()), ""
    except FricqError as e:
        s, err, res = None, str(e), None
    return s, err, round(time.time() - t0, 1), res


def own_load_mu(untouched: dict[str, Any]) -> float:
    """The untouched record's own load-dependent friction ``mu`` (its finding; 0 without
    one): what :func:`plant` conceals exactly under ``--exact-load``."""
    return next((float(f["parameters"]["mu"]) for f in untouched["findings"]
                 if f["effect"] == "load_dependent_friction"), 0.0)


def run(names: list[str], n_boot: int, force: bool, out: Path = OUT,
        effects: frozenset[str] | None = None, limits_only: bool = False,
        sizing: str = "fc") -> dict[str, Any]:
    """Diagnose the untouched and planted records of ``names`` (only the planted ``effects``
    when given; the untouched record always), storing each case in ``out`` as it ends.
    `limits_only`: diagnose the untouched records only and re-score the stored planted
    ones against their new stated limits (``detect``; a change of ``minimum_detectable``
    alone leaves every diagnosis as it was). `sizing` ``"limit"``: each effect at
    :data:`LIMIT_MULTIPLES` times the untouched record's stated limit
    (:func:`limit_levels`; the untouched record is diagnosed again, its limits at the
    planted pitch and band need the result), a case it cannot be planted at stored with
    its reason."""
    results: dict[str, Any] = json.loads(out.read_text()) if out.exists() else {}

    def store(cid: str, entry: dict[str, Any]) -> None:
        results[cid] = entry
        out.write_text(json.dumps(results, indent=1, default=float))
        s = entry["summary"]
        what = entry["error"] if s is None else (
            f"{s['verdict']}, first {s['findings'][0]['effect'] if s['findings'] else '-'}")
        print(f"{cid}: {what} ({entry['seconds']} s)", file=sys.stderr)

    for name in names:
        logs, mapping, rig_path, calib, kp = RECORDS[name]
        if not all(log.exists() for log in logs):
            print(f"skip {name}: {logs[0]} absent", file=sys.stderr)
            continue
        rec, rigs, given = load_record(name)
        rig = rigs[0]
        meta: dict[str, Any] = {}
        if calib:
            if sizing == "fc" and (force or f"{name}_published/untouched" not in results):
                s, err, sec, _res = _diagnosed(rec, rigs if len(rigs) > 1 else rig, n_boot,
                                               given)
                store(f"{name}_published/untouched",
                      {"effect": "", "level": 0.0, "truth": {}, "summary": s, "error": err,
                       "seconds": sec})
            try:
                rigs, meta, given = calibrated_rigs(rec, rigs, given)
            except FricqError as e:
                store(f"{name}/untouched", {"effect": "", "level": 0.0, "truth": {},
                                            "summary": None, "seconds": 0.0,
                                            "error": f"calibration: {e}"})
                continue
            rig = rigs[0]
        untouched = results.get(f"{name}/untouched", {}).get("summary")
        base: DiagnosisResult | None = None  # the untouched diagnosis, when run here
        for cid, effect, level in cases(name, sizing):
            if (cid in results and not force and (effect or sizing == "fc")) or (
                    effect and effects is not None and effect not in effects):
                continue
            if effect and untouched is None:
                break  # the untouched record was refused: nothing to plant into
            if effect and limits_only:
                if cid in results and results[cid].get("score") is not None:
                    e = results[cid]
                    e["detect"] = detectability(effect, e["truth"], e["summary"], e["score"],
                                                untouched,
                                                _limit_at_planted(base, effect, e["truth"]))
                    store(cid, e)
                continue
            sized: dict[str, Any] = {}
            if effect and sizing == "limit":
                sized = limit_levels(rec, rig, name, effect, level, untouched, base)
                if sized["level"] is None:
                    store(cid, {"effect": effect, "level": None, "sizing": sized,
                                "truth": {}, "summary": None, "seconds": 0.0,
                                "error": f"not plantable: {sized['reason']}"})
                    continue
                level = sized["level"]
            r, truth = (rec, {}) if not effect else plant(
                rec, rig, effect, level, untouched["fc_weak"], name,
                load_mu=own_load_mu(untouched) if EXACT_LOAD else 0.0)
            s, err, sec, res = _diagnosed(r, rigs if len(rigs) > 1 else rig, n_boot, given)
            kps = [g.controller.kp for g in rigs]
            entry = {"effect": effect, "level": level, "truth": truth, "summary": s,
                     "error": err, "seconds": sec, "n_boot": n_boot,
                     "rig": {"kind": rig.kind, "kp": kps[0] if len(kps) == 1 else kps,
                             "inertia": rig.mechanics.inertia, **meta}}
            if sized:
                entry["sizing"] = sized
            if effect and s is not None:
                entry["score"] = score(effect, truth, s, untouched,
                                       inertia=rig.mechanics.inertia)
            elif effect:
                entry["score"] = {"named_first": False, "named_first_new": False,
                                  "first": None, "first_new": None, "value": None,
                                  "truth": truth[SCORED[effect]], "error_pct": None,
                                  "kept": False}
            else:
                untouched, base = s, res
            if effect:
                entry["detect"] = detectability(effect, truth, s, entry["score"], untouched,
                                                _limit_at_planted(base, effect, truth))
                if s is not None:  # the untouched record's limits are the ones compared
                    s.pop("minimum_detectable", None)
            store(cid, entry)
            if not effect and s is None:
                break
    return results


def _detection_at_planted(base: DiagnosisResult | None, effect: str,
                          truth: dict[str, float]) -> dict[str, Any] | None:
    """The untouched record's detection limit of a cogging or patch at the planted pitch
    or band (:func:`fricq.diagnose.limits.detection_limit`); None for another effect or
    without the untouched diagnosis."""
    if base is None or effect not in ("cogging", "position_dependent_friction"):
        return None
    at = truth["pitch"] if effect == "cogging" else (truth["x_lo"], truth["x_hi"])
    return detection_limit(base, effect, at)


def _limit_at_planted(base: DiagnosisResult | None, effect: str, truth: dict[str, float]
                      ) -> float | None:
    """The coefficient of :func:`_detection_at_planted`."""
    at = _detection_at_planted(base, effect, truth)
    return None if at is None else float(at[LIMIT_KEY[effect]])


def table(results: dict[str, Any]) -> str:
    """The Markdown tables of ``docs/realdata.md``: per record, then per set and effect
    (for the limit-sized experiment, ``--sizing limit``, per set, effect and multiple, with
    the records not plantable and the untouched findings kept), then the hits and misses
    by the gate that stopped them."""
    rows = ["| record | planted effect | magnitude | verdict | first finding | first new "
            "finding | its parameter | planted | error % | untouched findings kept | "
            "planted / stated limit | miss: why |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    # per set: hits and misses above and below the untouched record's stated limit, and
    # the misses above it by the gate that stopped them
    det: dict[str, dict[str, int]] = {}
    named = named_new = ok = total = kept = 0
    # limit-sized records whose untouched record does not disclaim the effect (its stated
    # limit not marked "not named at any size" by G6): planted, and of them hits
    claimed = [0, 0]
    # per (set, effect[, multiple]): records planted, named, within 30 %, kept, not plantable
    per: dict[tuple[str, ...], list[int]] = {}
    order = [c for n in RECORDS
             for c in [f"{n}_published/untouched"] + [c for c, _e, _l in cases(n)]
             + [c for c, _e, _l in cases(n, "limit")[1:]]]
    for cid in sorted(results, key=lambda c: order.index(c) if c in order else len(order)):
        e = results[cid]
        rec = cid.split("/")[0]
        s = e["summary"]
        if s is None and not e["effect"]:
            rows.append(f"| {rec} | (untouched) | - | refused: {e['error']} | - | - | - | - | "
                        "- | - | - | - |")
            continue
        first = s["findings"][0] if s is not None and s["findings"] else None
        if not e["effect"]:
            rows.append(f"| {rec} | (untouched) | - | {s['verdict']} | "
                        f"{first['effect'] if first else '-'} | - | "
                        f"{_fmt_params(first['parameters']) if first else '-'} | - | - | - | "
                        "- | - |")
            continue
        sz = e.get("sizing")
        key: tuple[str, ...] = (rec if rec == BAM_ALL else family(rec), e["effect"]) + (
            () if sz is None else (f"x{sz['multiple']:g}",))
        if "score" not in e:  # limit-sized, not plantable: reported with its reason
            per.setdefault(key, [0, 0, 0, 0, 0])[4] += 1
            lim = "-" if sz["limit"] is None else _g(sz["limit"])
            rows.append(f"| {rec} | {e['effect']} | {_magnitude(rec, e)} | {e['error']} | - | "
                        f"- | - | - | - | - | limit {lim} | - |")
            continue
        sc = e["score"]
        total += 1
        named += sc["named_first"]
        named_new += sc["named_first_new"]
        within = sc["error_pct"] is not None and abs(sc["error_pct"]) <= 30.0
        ok += bool(sc["named_first_new"] and within)
        kept += sc["kept"]
        if sz is not None and NOT_NAMED not in sz.get("note", ""):
            claimed[0] += 1
            claimed[1] += bool(sc["named_first_new"] and within)
        # the pool of every gain is its own set (bampool's tally stays the single gains')
        tally = per.setdefault(key, [0, 0, 0, 0, 0])
        tally[0] += 1
        tally[1] += sc["named_first_new"]
        tally[2] += bool(sc["named_first_new"] and within)
        tally[3] += sc["kept"]
        mag = _magnitude(rec, e)
        first_txt = "-" if first is None else first["effect"] + (
            f" (alt. {', '.join(first['alternatives'])})" if first["alternatives"] else "")
        err = "-" if sc["error_pct"] is None else f"{sc['error_pct']:+.0f}"
        verdict = s["verdict"] if s is not None else f"refused: {e['error']}"
        dt = e.get("detect")
        base = results.get(f"{rec}/untouched", {}).get("summary")
        if dt is None and base is not None and "minimum_detectable" in base:
            dt = detectability(e["effect"], e["truth"], s, sc, base)
        ratio = "-" if dt is None or dt["ratio"] is None else f"{dt['ratio']:.2g}"
        why = "-" if dt is None or dt["hit"] else f"{dt['side'] or '?'} limit: {dt['why']}"
        if dt is not None:
            c = det.setdefault(rec if rec == BAM_ALL else family(rec), {})
            tag = ("hit " if dt["hit"] else "miss ") + (dt["side"] or "no limit")
            c[tag] = c.get(tag, 0) + 1
            if not dt["hit"] and dt["side"] == "above":
                c[dt["why"]] = c.get(dt["why"], 0) + 1
        rows.append(f"| {rec} | {e['effect']} | {mag} | {verdict} | {first_txt} | "
                    f"{sc['first_new'] or '-'} | {_g(sc['value'])} | {_g(sc['truth'])} | {err} | "
                    f"{'yes' if sc['kept'] else 'no'} | {ratio} | {why} |")
    unplantable = sum(v[4] for v in per.values())
    if total:
        rows.append("")
        rows.append(f"Planted records: {total}; named first (or among equal alternatives): "
                    f"{named} ({100 * named / total:.0f} %); first among the findings the "
                    f"untouched record lacks: {named_new} ({100 * named_new / total:.0f} %), "
                    f"of them with the parameter within 30 %: {ok} "
                    f"({100 * ok / total:.0f} %); untouched findings kept: {kept} of {total}."
                    + (f" Not plantable: {unplantable}." if unplantable else "")
                    + (f" Where the untouched record does not state the effect unnameable"
                       f" ({NOT_NAMED!r}, G6): {claimed[1]} of {claimed[0]} within 30 %"
                       f" ({100 * claimed[1] / claimed[0]:.0f} %)." if claimed[0] else ""))
    fc_sets = {k: v for k, v in per.items() if len(k) == 2}
    if fc_sets:
        rows += ["", "| set | planted effect | records | named first (new) | and within 30 % "
                 "| target (>= 80 %) |", "|---|---|---|---|---|---|"]
        for (fam, eff), (n, nn, nk, _kept, _u) in fc_sets.items():
            rows.append(f"| {fam} | {eff} | {n} | {nn} ({100 * nn / n:.0f} %) | {nk} "
                        f"({100 * nk / n:.0f} %) | {'met' if nk >= 0.8 * n else 'not met'} |")
    limit_sets = {k: v for k, v in per.items() if len(k) == 3}
    if limit_sets:
        rows += ["", "| set | planted effect | x stated limit | planted | not plantable | "
                 "named first (new) | and within 30 % | untouched findings kept | "
                 "target (>= 80 %) |", "|---|---|---|---|---|---|---|---|---|"]
        for (fam, eff, m), (n, nn, nk, nkept, nu) in limit_sets.items():
            nn_, nk_, kept_ = (f"{c} ({100 * c / n:.0f} %)" if n else "0"
                               for c in (nn, nk, nkept))
            rows.append(f"| {fam} | {eff} | {m} | {n} | {nu} | {nn_} | {nk_} | {kept_} | "
                        f"{'-' if not n else 'met' if nk >= 0.8 * n else 'not met'} |")
    if det:
        rows += ["", "| set | hits above the stated limit | hits below | misses above | "
                 "misses below | misses above, by the gate that stopped them |",
                 "|---|---|---|---|---|---|"]
        for fam, c in det.items():
            gates = ", ".join(f"{k} {v}" for k, v in sorted(c.items())
                              if not k.startswith(("hit ", "miss ")))
            rows.append(f"| {fam} | {c.get('hit above', 0)} | {c.get('hit below', 0)} | "
                        f"{c.get('miss above', 0)} | {c.get('miss below', 0)} | "
                        f"{gates or '-'} |")
    return "\n".join(rows)


#: What a stated limit's note says where gate G6 refuses the effect on the untouched
#: record at every size (`fricq.diagnose.pipeline._sampling_notes`).
NOT_NAMED = "not named at any size"


def _magnitude(rec: str, e: dict[str, Any]) -> str:
    if e.get("sizing") is not None:
        return f"{e['sizing']['multiple']:g}x limit"
    if e["effect"] == "actuator_delay":
        return f"{1e3 * e['truth']['delay']:.3g} ms"
    if e["effect"] == "force_constant_error":
        return f"s = {e['level']:g}"
    return f"{e['level']:g} Fc"


def _g(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _fmt_params(p: dict[str, float]) -> str:
    return ", ".join(f"{k} = {v:.3g}" for k, v in p.items())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--boot", type=int, default=19)
    ap.add_argument("--only", choices=sorted({*RECORDS, *map(family, RECORDS)}),
                    action="append", help="a record, or a set (emps, bam, dfki)")
    ap.add_argument("--force", action="store_true", help="re-run cases already stored")
    ap.add_argument("--table", action="store_true", help="print the stored table only")
    ap.add_argument("--out", type=Path, default=OUT, help="results file (default %(default)s)")
    ap.add_argument("--sizing", choices=("fc", "limit"), default="fc",
                    help="fc: magnitudes relative to the record's Coulomb level; limit: "
                    "2x and 4x the untouched record's stated detection limit, into "
                    "--limit-out")
    ap.add_argument("--limit-out", type=Path, default=OUT_LIMIT,
                    help="results file of --sizing limit (default %(default)s)")
    ap.add_argument("--effects", help="comma-separated planted effects to run (default all;"
                    " the untouched record is always run)")
    ap.add_argument("--limits-only", action="store_true", help="diagnose the untouched "
                    "records only; re-score the stored planted ones against their limits")
    ap.add_argument("--no-timing", action="store_true", help="do not calibrate the "
                    "command timing on the untouched record (command_delay 0)")
    ap.add_argument("--exact-load", action="store_true", help="conceal the force effects "
                    "exactly for the untouched record's own load-dependent friction (plant's "
                    "load_mu; off: u' = u - F_e / g, the issue's concealment)")
    args = ap.parse_args()
    global CALIBRATE_TIMING, EXACT_LOAD
    CALIBRATE_TIMING = not args.no_timing
    EXACT_LOAD = args.exact_load
    if args.table:  # both experiments' tables, each from its own file
        for path, title in ((args.out, "Magnitudes relative to Fc"),
                            (args.limit_out, "At 2x and 4x the stated limit")):
            if path.exists():
                print(f"## {title} ({path.name})\n\n{table(json.loads(path.read_text()))}\n")
        return 0
    only = args.only or list(RECORDS)
    effects = frozenset(args.effects.split(",")) if args.effects else None
    out = args.limit_out if args.sizing == "limit" else args.out
    results = run([n for n in RECORDS if n in only or family(n) in only], args.boot,
                  args.force or args.limits_only, out, effects, args.limits_only,
                  args.sizing)
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
