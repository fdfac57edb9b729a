"""The ahead-of-time compiled kernels (fricq._aot) give bit for bit what numba's JIT gives.

The extension is built once per machine into the user cache (as ``fricq simulate`` does on
first use; about 30 s of one core), then reused; the tests skip without a C compiler.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from fricq import _aot
from fricq.compensate import COMPENSATORS
from fricq.io import _fastfloat, _rowfmt
from fricq.physics import _kernels, _layout
from fricq.rig import FRICTION_MODELS, FrictionParams, Rig

ROOT = Path(__file__).parents[2]
# the module (fricq.physics.simulate is also the name of its main function)
sim_mod = importlib.import_module("fricq.physics.simulate")


def test_numba_free_layouts_equal_the_kernels_own() -> None:
    names = [k for k in vars(_layout) if k.isupper()]
    assert len(names) > 40
    assert {k: getattr(_layout, k) for k in names} == {k: getattr(_kernels, k) for k in names}
    for k in ("OK", "FALLBACK", "ZERO", "INF", "NAN", "MAX_FIELD"):
        assert getattr(_rowfmt, k) == getattr(_fastfloat, k)


@pytest.fixture(scope="module")
def ext():
    if os.environ.get("FRICQ_AOT", "1") == "0":
        pytest.skip("FRICQ_AOT=0")
    mod = _aot.module()
    if mod is None:
        if shutil.which("cc") is None and shutil.which("gcc") is None:
            pytest.skip("no C compiler")
        lock = _aot.extension_path().with_suffix(".building")
        deadline = time.monotonic() + 180.0
        while lock.exists() and time.monotonic() < deadline:  # a CLI test started a build
            time.sleep(1.0)
        _aot._LOADED.clear()
        if _aot.module() is None:
            try:
                _aot.build()
            except ImportError as exc:  # numba.pycc needs setuptools
                pytest.skip(f"numba.pycc cannot run here ({exc})")
            except OSError as exc:
                pytest.skip(f"cannot write the cache ({exc})")
        _aot._LOADED.clear()
        mod = _aot.module()
    assert mod is not None
    return mod


def _run(monkeypatch, kernels, **kw):
    monkeypatch.setattr(sim_mod, "_run_kernels", lambda: kernels)
    return sim_mod.simulate(**kw)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.all(a.view(np.uint64) == b.view(np.uint64)))


_FIELDS = ("i", "x", "theta", "xdot", "thetadot", "x_true", "theta_true", "v_true",
           "omega_true", "friction", "u_c", "u_f")


def _friction(model: str) -> FrictionParams:
    return FrictionParams(model=model, Fs_pos=2.1, Fs_neg=1.8, Fc_pos=1.5, Fc_neg=1.2,
                          Fv_pos=3.0, Fv_neg=2.5, DV=0.002, vs=0.01, sigma0=1e5, sigma1=300.0)


def _cases():
    rig = Rig()
    for model in FRICTION_MODELS:
        f = _friction(model)
        yield f"closed-{model}", {"rig": rig.with_friction(f), "duration": 3.0}
        yield f"ramp-{model}", {"rig": rig.with_friction(f), "duration": 6.0, "mode": "ramp"}
    t = np.linspace(0.0, 2.0, 41)
    yield "open", {"rig": rig, "duration": 2.0, "mode": "open",
                   "i_open": (t, 0.4 * np.sin(7.0 * t)), "x0": (0.0, np.pi - 0.2, 0.0, 0.0)}
    for name, cls in COMPENSATORS.items():
        comp = cls.from_model(_friction("lugre"), rig.mechanics)
        yield f"comp-{name}", {"rig": rig, "duration": 3.0, "compensator": comp, "seed": 3}


@pytest.mark.parametrize(("label", "kw"), list(_cases()), ids=[c[0] for c in _cases()])
def test_simulator_is_bit_identical_to_the_jit(ext, monkeypatch, label, kw) -> None:
    jit = _run(monkeypatch, (_kernels.init_state, _kernels.simulate_kernel), **kw)
    aot = _run(monkeypatch, (ext.init_state, ext.simulate_kernel), **kw)
    for name in _FIELDS:
        assert _same(getattr(jit, name), getattr(aot, name)), (label, name)
    assert np.all(np.isfinite(jit.x_true)) and np.ptp(jit.x_true) > 0  # a real run


def test_formatter_is_byte_identical_to_the_jit(ext) -> None:
    rng = np.random.default_rng(16)
    bits = rng.integers(0, 2**64, 200_000, dtype=np.uint64, endpoint=False)
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 1.7976931348623157e308,
                        2.2250738585072014e-308, 0.1, 1e16, 1e17, 123456789.0, 0.5])
    values = np.concatenate([bits.view(np.float64), special,
                             rng.normal(0, 1, 50_000), np.arange(50_000) * 0.0005])
    jit = _rowfmt.RowFormatter((_fastfloat._digits_kernel, _fastfloat._write_rows))
    aot = _rowfmt.RowFormatter((ext.digits_kernel, ext.write_rows))
    rows = values[: values.size // 6 * 6].reshape(-1, 6)
    assert bytes(jit(rows)) == bytes(aot(rows))


def test_the_kernel_releases_the_gil(ext) -> None:
    # the CSV writer formats in threads while the kernel runs: a GIL held through the call
    # would let the counting loop below run only before and after it
    n = 400_000
    rig = Rig()
    st = np.zeros(_layout.N_STATE)
    ext.init_state(np.array([0.0, 0.001, 0.0, 0.0, 0.0]), np.array([1e-5, 1e-3, 200.0]),
                   np.ones(5), True, st)
    out = np.empty((_layout.N_OUT, n))
    args = (sim_mod.mechanics_vector(rig.mechanics), 1, np.full(10, 1.0), np.array(
        [1e-5, 1e-3, 200.0]), np.asarray(rig.controller.K, float), rig.controller.sample_time,
        8, n, st, 0, np.zeros(n), np.ones(5), 0.0, np.zeros(n), 0, np.zeros(1), np.zeros(1),
        out)
    started = threading.Event()

    def work() -> None:
        started.set()
        ext.simulate_kernel(*args)

    worker = threading.Thread(target=work)
    worker.start()
    started.wait()
    k = 0
    while worker.is_alive():
        k += 1
    worker.join()
    assert k > 1000


_NO_NUMBA = """
import sys
from fricq import _aot
assert _aot.module() is not None
from fricq.physics.simulate import simulate_to_file
from fricq.rig import Rig
simulate_to_file(Rig(), sys.argv[1], duration=1.0)
bad = sorted(m for m in sys.modules if m.split(".")[0] in ("numba", "llvmlite", "scipy"))
assert not bad, bad
print("ok")
"""


def test_simulate_to_csv_with_the_extension_imports_no_numba(ext, tmp_path) -> None:
    run = subprocess.run([sys.executable, "-c", _NO_NUMBA, str(tmp_path / "s.csv")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, check=False,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "ok"
    assert (tmp_path / "s.csv").read_text().count("\n") == 2001  # header + 1 s at 2 kHz


def test_switched_off_and_locked_builds(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("FRICQ_CACHE_DIR", str(tmp_path))
    assert _aot.cache_dir() == tmp_path / "aot"
    monkeypatch.setenv("FRICQ_AOT", "0")
    assert _aot.module() is None
    assert _aot.request_build() is False
    monkeypatch.setenv("FRICQ_AOT", "1")
    assert _aot.module() is None  # nothing built in the fresh cache
    lock = _aot.extension_path().with_suffix(".building")
    lock.parent.mkdir(parents=True)
    lock.write_text("")
    assert _aot.request_build() is False  # another build holds the lock
    lock.unlink()
    _aot.extension_path().with_suffix(".failed").write_text("no compiler")
    assert _aot.request_build() is False  # an earlier build failed: not retried
    assert not list((tmp_path / "aot").glob("fricq_aot_*.so"))


def test_arguments_it_was_not_compiled_for_go_to_the_jit(ext) -> None:
    # an AOT function would read an int64 array's memory as doubles (and crash on a list)
    x0 = np.array([0, 1, 0, 0, 0])  # int64
    sens = np.array([0, 0, 0])
    got, want = np.zeros(_layout.N_STATE), np.zeros(_layout.N_STATE)
    ext.init_state(x0, sens, np.ones(5), True, got)
    _kernels.init_state(x0, sens, np.ones(5), True, want)
    assert _same(got, want) and got[_layout.ST_TH] == 1.0
    ext.init_state([0.0, 2.0, 0.0, 0.0, 0.0], np.zeros(3), np.ones(5), True, got)
    assert got[_layout.ST_TH] == 2.0
    values = np.array([0.1, 2.5, -3.0])
    fmt = _rowfmt.RowFormatter((ext.digits_kernel, ext.write_rows))
    assert bytes(fmt(values[None, :])) == b"0.1,2.5,-3\n"
