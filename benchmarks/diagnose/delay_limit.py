"""Is the stated detection limit of a delay or lag true? (issue 14)

``minimum_detectable["actuator_delay"]`` (and ``["actuator_lag"]``) is the smallest delay
(time constant) [s] that, planted into the record's own command, passes gates G1-G3 of
its held-out multiple-shooting profile (:func:`fricq.diagnose.limits._shooting_limit`).
This benchmark checks it against the truth of planted records: per record, the untouched
record's stated limit (the diagnosis' coarse scan) and the finer one of
:func:`fricq.diagnose.limits.detection_limit`; then the effect planted into the logged
command at :data:`FACTORS` times the finer limit (``u'(t) = u(t + d)`` as
``benchmarks/diagnose/planted.py`` plants a delay; ``u' = u + tau du/dt`` a first-order
lag) and diagnosed: ``named`` when the first finding the untouched record lacks is the
planted effect or lists it as an equal alternative, with its error. Where the limit is
not reached (the profile's grid top), the effect is planted at that top and at half of it.

Records: the real ones of ``planted.py`` (``emps``, ``bam-<kp>-<trajectory>``,
``bampool-<kp>``; J, mgl and the command timing calibrated as there), and independent-
plant records ``p2:<combo>:<case>:<seed>`` (benchmarks/plant2, diagnosed as
``run_plant2.py`` does; N0 is the plant without the effect, S7 / S7l with a 4 ms delay /
3 ms lag: their stated limit is the one of the N0 record of the same combination and seed).

Run: ``PYTHONPATH=. python benchmarks/diagnose/delay_limit.py --records emps,bampool-400
--out benchmarks/diagnose/results_delaylim.json`` (resumable; ``--table`` prints).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.diagnose.planted import RECORDS, calibrated_rigs, load_record  # noqa: E402
from benchmarks.plant2 import write  # noqa: E402
from fricq.diagnose import diagnose  # noqa: E402
from fricq.diagnose.limits import detection_limit  # noqa: E402
from fricq.diagnose.pipeline import DiagnosisResult  # noqa: E402
from fricq.errors import FricqError  # noqa: E402
from fricq.io import read_log  # noqa: E402
from fricq.io.recording import Recording  # noqa: E402
from fricq.rig import Rig, load_rig, stated_keys  # noqa: E402

OUT = Path(__file__).with_name("results_delaylim.json")
#: Planted sizes relative to the finer stated limit.
FACTORS = (2.0, 0.5)
KEYS = {"actuator_delay": "delay", "actuator_lag": "tau"}
N_BOOT = 19


def planted(recs: list[Recording], effect: str, size: float) -> list[Recording]:
    """`recs` with a delay ``d = size`` [s] (``u(t + d)``) or a first-order lag ``tau =
    size`` (``u + tau du/dt``) concealed in their logged commands."""
    if effect == "actuator_delay":
        return [replace(r, i=np.interp(r.t + size, r.t, r.i)) for r in recs]
    return [replace(r, i=np.asarray(r.i) + size * np.gradient(np.asarray(r.i), r.t))
            for r in recs]


def load(name: str, tmp: Path) -> tuple[list[Recording], Rig | list[Rig], frozenset[str],
                                          int]:
    """Records, rig(s), stated keys and seed of a record name (see the module docstring)."""
    if name.startswith("p2:"):
        _p, combo, case, seed = name.split(":")
        csv, _truth, rig_path = write(tmp, combo, case, seed=int(seed))
        return [read_log(csv)], load_rig(rig_path), stated_keys(rig_path), int(seed)
    recs, rigs, given = load_record(name)
    if RECORDS[name][3]:  # as planted.run: J, mgl and the command timing calibrated
        rigs, _meta, given = calibrated_rigs(recs, rigs, given)
    return recs, rigs[0] if len(rigs) == 1 else rigs, given, 0


def limits(res: DiagnosisResult) -> dict[str, Any]:
    """The stated (coarse) and the finer limits of the delay and the lag, and the time the
    finer scan took [s]."""
    out: dict[str, Any] = {}
    for effect, key in KEYS.items():
        t0 = time.perf_counter()
        fine = detection_limit(res, effect)
        out[effect] = {"stated": res.minimum_detectable[effect], "fine": fine,
                       "fine_seconds": round(time.perf_counter() - t0, 2),
                       "reached": fine.get(key) is not None and "note" not in fine}
    return out


def _new_first(res: DiagnosisResult, old: set[str]) -> dict[str, Any] | None:
    new = [f for f in res.to_dict()["findings"] if f["effect"] not in old]
    return new[0] if new else None


def run(names: list[str], out: Path, effects: tuple[str, ...]) -> dict[str, Any]:
    results: dict[str, Any] = json.loads(out.read_text()) if out.exists() else {}

    def store(cid: str, entry: dict[str, Any]) -> None:
        results[cid] = entry
        out.write_text(json.dumps(results, indent=1, default=float))
        print(cid, json.dumps(entry, default=float)[:300], file=sys.stderr)

    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            recs, rig, given, seed = load(name, Path(tmp))
            base_name = name.replace(":S7l:", ":N0:").replace(":S7:", ":N0:")
            t0 = time.perf_counter()
            try:
                res = diagnose(recs if len(recs) > 1 else recs[0], rig, n_boot=N_BOOT,
                               seed=seed, given=given)
            except FricqError as err:  # refused (as planted.py keeps it): reported
                store(f"{name}/untouched", {"error": str(err), "findings": []})
                continue
            sec = round(time.perf_counter() - t0, 1)
            old = {f.effect for f in res.findings}
            entry: dict[str, Any] = {"seconds": sec, "findings": [
                (f.effect, f.parameters, list(f.alternatives)) for f in res.findings]}
            if base_name == name:
                entry["limits"] = limits(res)
            store(f"{name}/untouched", entry)
            if base_name != name:
                continue  # S7, S7l: checked against their own truth and N0's limit
            for effect in effects:
                lim = entry["limits"][effect]
                key = KEYS[effect]
                size0 = float(lim["fine"][key] if lim["fine"].get(key) is not None else 0)
                if size0 <= 0:
                    continue
                for factor in (FACTORS if lim["reached"] else (1.0, 0.5)):
                    cid = f"{name}/{effect}/x{factor:g}"
                    if cid in results:
                        continue
                    size = factor * size0
                    t0 = time.perf_counter()
                    r = diagnose(planted(recs, effect, size) if len(recs) > 1
                                 else planted(recs, effect, size)[0], rig, n_boot=N_BOOT,
                                 seed=seed, given=given)
                    first = _new_first(r, old)
                    named = bool(first and (first["effect"] == effect
                                            or effect in first["alternatives"]))
                    value = None
                    if named and first is not None:
                        p = (first["parameters"] if first["effect"] == effect else
                             first.get("alternative_parameters", {}).get(effect, {}))
                        value = p.get(key)
                    store(cid, {"effect": effect, "factor": factor, "planted": size,
                                "limit": size0, "reached": lim["reached"],
                                "first_new": None if first is None else
                                (first["effect"], first["parameters"]),
                                "named": named, "value": value,
                                "error_pct": None if value is None else
                                round(100.0 * (value - size) / size, 1),
                                "seconds": round(time.perf_counter() - t0, 1)})
    return results


def table(results: dict[str, Any]) -> str:
    lines = ["| record | effect | stated [ms] | fine [ms] | basis | planted x | named | "
             "value [ms] | error % |", "|---|---|---|---|---|---|---|---|---|"]
    for cid, e in results.items():
        if cid.endswith("/untouched") and "limits" in e:
            rec = cid[:-len("/untouched")]
            for effect, lim in e["limits"].items():
                key = KEYS[effect]

                def ms(v: Any) -> str:
                    return "-" if v is None else f"{1e3 * float(v):.3g}"

                lines.append(f"| {rec} | {effect} | {ms(lim['stated'].get(key))} | "
                             f"{ms(lim['fine'].get(key))} | "
                             f"{'reached' if lim['reached'] else 'not reached'} | | | | |")
                for cid2, p in results.items():
                    if cid2.startswith(f"{rec}/{effect}/"):
                        lines.append(f"| | | | | | {p['factor']:g} ({ms(p['planted'])}) | "
                                     f"{'yes' if p['named'] else 'no'} "
                                     f"({(p['first_new'] or ['-'])[0]}) | "
                                     f"{ms(p['value'])} | {p['error_pct']} |")
        elif cid.endswith("/untouched") and "error" in e:
            lines.append(f"| {cid[:-len('/untouched')]} | refused: {e['error'][:60]} "
                         "| | | | | | | |")
        elif cid.endswith("/untouched"):
            lines.append(f"| {cid[:-len('/untouched')]} | found: "
                         f"{', '.join(f[0] for f in e['findings']) or '-'} | | | | | | | |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--records", default="emps")
    ap.add_argument("--effects", default="actuator_delay,actuator_lag")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--table", action="store_true")
    a = ap.parse_args()
    if not a.table:
        run(a.records.split(","), a.out, tuple(a.effects.split(",")))
    print(table(json.loads(a.out.read_text()) if a.out.exists() else {}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
