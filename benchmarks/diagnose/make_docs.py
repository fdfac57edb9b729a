"""Regenerate the worked example of docs/diagnose.md and its figures.

The issue's own case: the seed's heavy cart on the independent plant (benchmarks/plant2,
control at 2 kHz, log at 1 kHz, a second-order velocity observer the rig file does not
describe) with a concealed 60 N/m cable spring, seed 100, diagnosed through the CLI as a
user would (``fricq diagnose LOG --rig RIG --json OUT``).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.plant2 import write  # noqa: E402
from fricq.cli import main as cli  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        csv, truth, rig = write(Path(tmp), "heavy-2k-dec2-obs2", "S4", seed=100)
        out = Path(tmp) / "diagnosis.json"
        t0 = time.perf_counter()
        cli(["diagnose", str(csv), "--rig", str(rig), "--json", str(out),
             "--plots", str(ROOT / "docs" / "figures")])
        print(f"diagnosed in {time.perf_counter() - t0:.1f} s")
        print("truth", json.loads(truth.read_text())["parameters"])
        print(rig.read_text())
        data = json.loads(out.read_text())
        print(json.dumps({k: data[k] for k in ("verdict", "baseline", "sensor_chain")},
                         indent=1))
        print(json.dumps(data["findings"], indent=1)[:4000])
        print(json.dumps(data["evidence"]["sanity"], indent=1))


if __name__ == "__main__":
    main()
