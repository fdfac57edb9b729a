"""Rigs, sensor chains, concealed-effect cases and the files a user's rig would write.

Every case is written the way a user's rig would log it: a CSV with ``t, i, x, theta``
(and ``xdot, thetadot`` when the chain logs velocities), a rig TOML holding only what a
user knows (nominal mechanics, encoder resolutions, the controller gains and limit, the
control period only where the chain says the user states it; no friction, no observer, no
current noise), and a truth JSON (the true rig, chain, effect and parameters).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.plant2.plant import Chain, PlantRig, lqr, simulate

__all__ = ["CASES", "COMBOS", "Case", "Combo", "make", "write"]

#: The seed's gains in newtons (METHODS.md 1).
SEED_K = (-220.23, 514.11, -169.67, 106.34)
_TH_RES = 2.0 * math.pi / 4096.0

#: The seed's heavy cart with seed Table 3.1 friction (asymmetric Karnopp magnitudes).
HEAVY = PlantRig("heavy", M=3.22, m=0.23, L=0.3302, J=0.0079, beta=32.396, K=SEED_K,
                 x_res=2.275e-5, th_res=_TH_RES, Fc_pos=5.0, Fc_neg=9.0, Fs_pos=6.0,
                 Fs_neg=10.0, Fv_pos=30.0, Fv_neg=25.0)
#: An IP02-like light cart (B_eq = 4.3 N s/m of the public IP02 parameters), own LQR.
LIGHT = PlantRig("light", M=0.94, m=0.23, L=0.3302, J=0.0079, beta=4.48,
                 K=lqr(0.94, 0.23, 0.3302, 0.0079, 4.48), x_res=2.275e-5, th_res=_TH_RES,
                 Fc_pos=0.55, Fc_neg=0.45, Fs_pos=0.75, Fs_neg=0.65, Fv_pos=4.3, Fv_neg=3.6,
                 current_limit=5.0)


@dataclass(frozen=True, slots=True)
class Combo:
    """A rig with a sensor chain; ``states_period``: the rig TOML gives the control period."""

    name: str
    rig: PlantRig
    chain: Chain
    states_period: bool = True


COMBOS: dict[str, Combo] = {c.name: c for c in (
    # the issue's measurement: 2 kHz control, 1 kHz log, a 2nd-order observer
    Combo("heavy-2k-dec2-obs2", HEAVY, Chain("2k/2 obs2 30Hz", 2000.0, 2, 2, 30.0, 0.8,
                                              2e-4, 0.003)),
    Combo("light-1k-obs1", LIGHT, Chain("1k/1 obs1 40Hz", 1000.0, 1, 1, 40.0, 0.8, 3e-4,
                                        0.02)),
    Combo("light-2k-dec4-obs2-novel", LIGHT,
          Chain("2k/4 obs2 25Hz no velocities", 2000.0, 4, 2, 25.0, 0.7, 2e-4, 0.01,
                log_velocities=False), states_period=False),
    Combo("heavy-500-obs1", HEAVY, Chain("500/1 obs1 20Hz", 500.0, 1, 1, 20.0, 0.8, 3e-4,
                                         0.003)),
    Combo("light-1k-dec5-obs2", LIGHT, Chain("1k/5 obs2 15Hz", 1000.0, 5, 2, 15.0, 0.9,
                                             3e-4, 0.02)),
)}


@dataclass(frozen=True, slots=True)
class Case:
    """One concealed effect; parameters per rig [SI] and relative tolerances."""

    name: str
    effect: str | None
    heavy: dict[str, float] = field(default_factory=dict)
    light: dict[str, float] = field(default_factory=dict)
    tolerance: dict[str, float] = field(default_factory=dict)
    alternatives_ok: tuple[str, ...] = ()
    #: the expected verdict: nothing_missing (null), explained (catalogue), unexplained
    expect: str = "explained"

    def parameters(self, rig: PlantRig) -> dict[str, float]:
        """The parameters on `rig`."""
        return dict(self.heavy if rig.name == "heavy" else self.light)


def _tilt(rig: PlantRig, deg: float = 1.0) -> float:
    return (rig.M + rig.m) * rig.g * math.sin(math.radians(deg))


CASES: dict[str, Case] = {c.name: c for c in (
    Case("N0", None, expect="nothing_missing"),
    Case("S1", "stribeck", {"vs": 0.02, "delta_F": 2.0}, {"vs": 0.02, "delta_F": 0.25},
         {"delta_F": 0.3}),
    Case("S2", "presliding", {"sigma0": 7.0e4}, {"sigma0": 5.5e3}, {"sigma0": 0.5}),
    Case("S3", "position_dependent_friction", {"x_lo": 0.005, "x_hi": 0.02, "gain": 0.6},
         {"x_lo": 0.005, "x_hi": 0.02, "gain": 0.6}, {"gain": 0.3}),
    Case("S4", "cable_spring", {"k": 60.0, "x0": 0.01}, {"k": 4.0, "x0": 0.01}, {"k": 0.3}),
    Case("S5", "rail_tilt", {"force": _tilt(HEAVY)}, {"force": _tilt(LIGHT)}, {"force": 0.3},
         ("asymmetric_coulomb",)),
    Case("S6", "pivot_friction", {"b": 0.0, "c": 3e-3}, {"b": 0.0, "c": 1e-3}, {"c": 0.35}),
    Case("S7", "actuator_delay", {"delay": 0.004}, {"delay": 0.004}, {"delay": 0.3}),
    Case("S7l", "actuator_lag", {"tau": 0.003}, {"tau": 0.003}, {"tau": 0.35},
         ("actuator_delay",)),
    Case("S8", "current_saturation", {"i_max": 0.0}, {"i_max": 0.0}, {"i_max": 0.1}),
    Case("S9", "force_constant_error", {"scale": 0.92}, {"scale": 0.92}, {"scale": 0.3},
         ("payload_mass",)),
    Case("S9m", "payload_mass", {"delta_M": 0.4}, {"delta_M": 0.15}, {"delta_M": 0.3},
         ("force_constant_error",)),
    Case("S10", "cogging", {"amplitude": 1.5, "pitch": 0.0127},
         {"amplitude": 0.12, "pitch": 0.0127}, {"amplitude": 0.3, "pitch": 0.05}),
    Case("S11", "backlash", {"width": 2e-4}, {"width": 2e-4}, {"width": 0.3}),
    # friction that grows with the force the pinion transmits, mu |F_drive| on top of the
    # Coulomb level: mu rms(F_drive) about 0.4 Fc on the heavy rig (rms 9.7 N, Fc 7 N),
    # 0.5 Fc on the light one (rms 2.5 N, Fc 0.5 N), as on BAM's servo
    Case("S12", "load_dependent_friction", {"mu": 0.3}, {"mu": 0.1}, {"mu": 0.3}),
    # outside the catalogue: a periodic force from outside the rig (a fan, a vibrating
    # table), to come out `unexplained` with its frequency
    Case("X1", "periodic_force", {"amplitude": 1.5, "frequency": 1.7},
         {"amplitude": 0.12, "frequency": 1.7}, {"frequency": 0.1}, expect="unexplained"),
)}


def _saturation_level(combo: Combo, seed: int, duration: float) -> float:
    # the level the null record's command exceeds 10 % of the time (its 90th percentile of
    # |i|), so it clips the peaks around a break-away and leaves the balancing alone. It
    # was 60 % of the 99.5th percentile, a ratio to the peaks whose relation to the body
    # depends on the chain: on heavy-2k-dec2-obs2 that clipped 17-22 % of the null's
    # samples and the pendulum fell in half the seeds (|theta| to 5.8 rad, the cart 8 m
    # down the rail); on heavy-500 and light-1k the two rules agree within 5 %
    null = simulate(combo.rig, combo.chain, duration=min(duration, 20.0), seed=seed)
    return round(float(np.percentile(np.abs(null["i"]), 90.0)), 4)


def make(combo: str, case: str, *, seed: int, duration: float = 60.0
         ) -> tuple[dict[str, np.ndarray], dict[str, Any], str]:
    """Simulate one case: the logged columns, the truth and the rig TOML text."""
    cb, cs = COMBOS[combo], CASES[case]
    params = cs.parameters(cb.rig)
    if cs.effect == "current_saturation":
        params["i_max"] = _saturation_level(cb, seed, duration)
    cols = simulate(cb.rig, cb.chain, effect=cs.effect, params=params, duration=duration,
                    seed=seed)
    truth = {"plant": "benchmarks/plant2", "combo": combo, "case": case,
             "effect": cs.effect, "parameters": params, "tolerance": cs.tolerance,
             "alternatives_ok": list(cs.alternatives_ok), "expect": cs.expect, "seed": seed,
             "duration_s": duration, "rig": asdict(cb.rig), "chain": asdict(cb.chain),
             "log_rate_hz": cb.chain.control_hz / cb.chain.decimation}
    return cols, truth, rig_toml(cb)


def rig_toml(cb: Combo) -> str:
    """What a user of this rig would write: nominal mechanics, encoders, the controller."""
    r = cb.rig
    K = ", ".join(f"{k:.6g}" for k in r.K)
    lines = ["[rig]", f"M = {r.M}", f"m = {r.m}", f"L = {r.L}", f"J = {r.J}",
             f"beta = {r.beta}", "", "[sensors]", f"x_resolution = {r.x_res:.6g}",
             f"theta_resolution = {r.th_res:.9g}", "", "[controller]", f"K = [{K}]"]
    if cb.states_period:
        lines.append(f"sample_time = {1.0 / cb.chain.control_hz:.6g}")
    if r.current_limit:
        lines.append(f"current_limit = {r.current_limit}")
    return "\n".join(lines) + "\n"


def write(directory: Path, combo: str, case: str, *, seed: int, duration: float = 60.0
          ) -> tuple[Path, Path, Path]:
    """Write ``<combo>_<case>_<seed>.csv``, ``.truth.json`` and ``.rig.toml``."""
    cols, truth, toml = make(combo, case, seed=seed, duration=duration)
    directory.mkdir(parents=True, exist_ok=True)
    stem = directory / f"{combo}_{case}_{seed}"
    names = list(cols)
    data = np.column_stack([cols[k] for k in names])
    csv = stem.with_suffix(".csv")
    np.savetxt(csv, data, delimiter=",", header=",".join(names), comments="", fmt="%.9g")
    truth_path = stem.with_suffix(".truth.json")
    truth_path.write_text(json.dumps(truth, indent=1, default=float) + "\n", encoding="utf-8")
    rig_path = stem.with_suffix(".rig.toml")
    rig_path.write_text(toml, encoding="utf-8")
    return csv, truth_path, rig_path
