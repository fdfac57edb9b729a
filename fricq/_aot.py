"""Ahead-of-time compiled kernels: the simulator and the CSV formatter without numba.

Importing numba costs about 0.9 s and loading its cached dispatchers a few tenths more, paid
by every ``fricq simulate`` although the compiled code never changes between runs. This
module compiles the kernels that command needs (:func:`fricq.physics._kernels.simulate_kernel`
and ``init_state``; :mod:`fricq.io._fastfloat`'s ``_digits_kernel`` and ``_write_rows``)
once, with ``numba.pycc``, into a CPython extension in the user cache, which loads in a
millisecond and imports only NumPy. The same Python source goes through the same numba
(same flags: ``error_model="numpy"``, GIL released), so the results are bit-identical to the
JIT path (tests/physics/test_aot.py checks that); the JIT path stays the fallback whenever
the extension is missing, stale or cannot be built.

Cache: ``$FRICQ_CACHE_DIR/aot`` if set, else ``$XDG_CACHE_HOME/fricq/aot``, else
``~/.cache/fricq/aot``. The file name carries a checksum of the kernel sources, of the
build recipe (``_RECIPE``), of numba, NumPy, Python and the machine, so an edit of a
kernel or an upgrade makes a new file (the old one is simply unused). Clear it with
``rm -rf ~/.cache/fricq/aot``. Set ``FRICQ_AOT=0`` to ignore it (and never build it).

Building: ``python -m fricq._aot build`` (in the foreground, about 30 s), or
:func:`request_build`, which ``fricq simulate`` calls: when the extension is missing it
starts that command in a detached low-priority background process, at most one at a time
(a lock file), so the first run is not slowed and later runs are fast. A build goes to a
temporary folder and is renamed into place (two builds at once cannot leave a half file);
a failed build leaves ``<name>.failed`` with the error and is not retried until that file
(or the cache) is removed.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.machinery
import importlib.util
import os
import shutil
import sys
import tempfile
import threading
import time
import zlib
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = ["build", "cache_dir", "extension_path", "kernel", "module", "request_build"]

#: Bump when the exported set or the build recipe below changes (part of the cache key).
_RECIPE = 1
_ROOT = Path(__file__).parent
_SOURCES = (_ROOT / "physics" / "_kernels.py", _ROOT / "io" / "_fastfloat.py")
#: A lock older than this [s] belongs to a build that died.
_STALE_LOCK = 900.0

# The exported kernels: (name in the extension, module, function, numba signature, argument
# kinds for the checks of :class:`_Checked`: arrays by dtype (f8, u8, i8, u1, i2), "!" when
# written to, "/2" when 2-D; scalars int, float or bool).
_A = "f8[:]"
_EXPORTS = (
    ("simulate_kernel", "fricq.physics._kernels", "simulate_kernel",
     f"void({_A}, i8, {_A}, {_A}, {_A}, f8, i8, i8, {_A}, i8, {_A}, {_A}, f8, {_A}, i8, "
     f"{_A}, {_A}, f8[:, :])",
     "f8 int f8 f8 f8 float int int f8! int f8 f8 float f8 int f8 f8! f8!/2"),
    ("init_state", "fricq.physics._kernels", "init_state", f"void({_A}, {_A}, {_A}, b1, {_A})",
     "f8 f8 f8 bool f8!"),
    ("digits_kernel", "fricq.io._fastfloat", "_digits_kernel", "i8(u8[:], u1[:], i8[:], i2[:])",
     "u8 u1! i8! i2!"),
    ("write_rows", "fricq.io._fastfloat", "_write_rows",
     "i8(u8[:], u1[:], i8[:], i2[:], i8, u1[:])", "u8 u1 i8 i2 int u1!"),
)
_DTYPES: dict[str, np.dtype[Any]] = {
    "f8": np.dtype(np.float64), "u8": np.dtype(np.uint64), "i8": np.dtype(np.int64),
    "u1": np.dtype(np.uint8), "i2": np.dtype(np.int16)}


class _Checked:
    """A compiled kernel that checks its arguments, as numba's dispatcher would by typing
    them: an AOT function reads the memory of whatever it is given (an int64 array as
    doubles; a list segfaults). Arguments it was not compiled for go to the JIT kernel,
    which behaves exactly as before; scalars are converted (``int`` only from integers)."""

    __slots__ = ("_fn", "_jit", "_kinds")

    def __init__(self, fn: Any, jit: tuple[str, str], kinds: str) -> None:
        self._fn = fn
        self._jit = jit
        self._kinds: list[tuple[str, np.dtype[Any] | None, int, bool]] = []
        for k in kinds.split():
            if k in ("int", "float", "bool"):
                self._kinds.append((k, None, 0, False))
            else:
                code, _, nd = k.partition("/")
                self._kinds.append(("array", _DTYPES[code[:2]], int(nd or 1), "!" in code))

    def _ok(self, args: tuple[Any, ...]) -> tuple[Any, ...] | None:
        if len(args) != len(self._kinds):
            return None
        conv: list[Any] = []
        for a, (kind, dtype, nd, out) in zip(args, self._kinds, strict=True):
            if kind == "array":
                if not (isinstance(a, np.ndarray) and a.dtype == dtype and a.ndim == nd
                        and a.dtype.isnative and (a.flags.writeable or not out)):
                    return None
                conv.append(a)
            elif kind == "int":
                if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
                    return None
                conv.append(int(a))
            elif kind == "float":
                if not isinstance(a, (int, float, np.integer, np.floating)):
                    return None
                conv.append(float(a))
            else:
                if not isinstance(a, (bool, np.bool_)):
                    return None
                conv.append(bool(a))
        return tuple(conv)

    def __call__(self, *args: Any) -> Any:
        checked = self._ok(args)
        if checked is None:
            import importlib

            mod, name = self._jit
            return getattr(importlib.import_module(mod), name)(*args)
        return self._fn(*checked)


def cache_dir() -> Path:
    """Folder of the compiled extensions (see the module docstring)."""
    base = os.environ.get("FRICQ_CACHE_DIR")
    if base:
        return Path(base) / "aot"
    xdg = os.environ.get("XDG_CACHE_HOME")
    root = Path(xdg) if xdg else Path.home() / ".cache"
    return root / "fricq" / "aot"


def _enabled() -> bool:
    return os.environ.get("FRICQ_AOT", "1").strip().lower() not in ("0", "no", "false", "off")


@functools.lru_cache(maxsize=1)
def _key() -> str:
    """Checksum of everything the compiled code depends on (without importing numba).

    zlib's CRC-32 and Adler-32 (64 bits together), not hashlib: its import alone costs
    more than the rest of this module, and the key guards against edits, not attacks.
    """
    parts = [src.read_bytes() for src in _SOURCES]
    spec = importlib.util.find_spec("numba")
    version = Path(spec.origin).parent / "_version.py" if spec and spec.origin else None
    parts.append(version.read_bytes() if version and version.is_file() else b"no numba")
    machine = os.uname().machine if hasattr(os, "uname") else sys.platform
    parts.append(f"{_RECIPE}|{np.__version__}|{sys.version}|{machine}".encode())
    data = b"\0".join(parts)
    return f"{zlib.crc32(data):08x}{zlib.adler32(data):08x}"


def _name() -> str:
    return f"fricq_aot_{_key()}"


def extension_path() -> Path:
    """Where the extension of the current sources lives (whether or not it exists)."""
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return cache_dir() / f"{_name()}{suffix}"


_LOADED: dict[str, Any] = {}
_LOAD_LOCK = threading.Lock()


def module() -> Any:
    """The compiled kernels of the current sources, or None (missing, disabled, broken).

    An object with one attribute per exported kernel (``simulate_kernel``, ``init_state``,
    ``digits_kernel``, ``write_rows``), each checking its arguments (:class:`_Checked`).
    Never builds and never imports numba; the answer is kept for the process.
    """
    if not _enabled():
        return None
    try:
        path = extension_path()
    except OSError:
        return None
    key = str(path)
    if key in _LOADED:
        return _LOADED[key]
    with _LOAD_LOCK:  # the CSV writer's threads may ask first, at once
        if key not in _LOADED:
            _LOADED[key] = _load(path)
    return _LOADED[key]


def kernel(name: str) -> Any:
    """The exported kernel `name` (a name of ``_EXPORTS``): compiled ahead of time when the
    extension is built, else numba's JIT function it was compiled from (importing numba)."""
    ext = module()
    if ext is not None:
        return getattr(ext, name)
    mod_name, func = next((m, f) for n, m, f, _sig, _kinds in _EXPORTS if n == name)
    return getattr(importlib.import_module(mod_name), func)


def _load(path: Path) -> Any:
    kernels = None
    if path.is_file():
        try:
            spec = importlib.util.spec_from_file_location(path.name.split(".")[0], path)
            if spec is not None and spec.loader is not None:
                mod = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(mod)
                kernels = SimpleNamespace(**{
                    name: _Checked(getattr(mod, name), (mod_name, func), kinds)
                    for name, mod_name, func, _sig, kinds in _EXPORTS})
        except (ImportError, OSError, AttributeError):
            kernels = None
    return kernels


def _flags_class() -> Any:
    """numba compiler flags as the kernels' ``@njit``: numpy error model, GIL released."""
    from numba.core.compiler import Flags

    class _KernelFlags(Flags):  # type: ignore[misc]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.error_model = "numpy"  # type: ignore[assignment]
            # the CSV writer formats in threads while the kernel runs
            self.release_gil = True  # type: ignore[assignment]

    return _KernelFlags


def build() -> Path:
    """Compile the extension of the current sources into :func:`cache_dir`; return its path.

    Needs numba and a C compiler. Safe with several builds at once (each builds in its own
    temporary folder; the finished file is renamed into place).
    """
    import importlib

    import numba.pycc.compiler as pycc_compiler
    from numba.pycc import CC

    from fricq._jit import light_numba_start

    light_numba_start()
    final = extension_path()
    final.parent.mkdir(parents=True, exist_ok=True)
    # the build recipe of numba.pycc uses default compiler flags: use the kernels' own
    pycc_compiler.Flags = _flags_class()  # type: ignore[misc]
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=final.parent))
    try:
        cc = CC(_name())
        cc.output_dir = str(tmp)
        cc.verbose = False
        for name, mod_name, func, sig, _kinds in _EXPORTS:
            dispatcher = getattr(importlib.import_module(mod_name), func)
            cc.export(name, sig)(dispatcher.py_func)
        cc.compile()
        built = tmp / final.name
        if not built.is_file():
            msg = f"numba.pycc wrote no {built.name}"
            raise RuntimeError(msg)
        os.replace(built, final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _LOADED.pop(str(final), None)
    return final


def _lock_path() -> Path:
    return extension_path().with_suffix(".building")


def _failed_path() -> Path:
    return extension_path().with_suffix(".failed")


def request_build() -> bool:
    """Start a background build when the extension is missing; return whether one started.

    Nothing happens when it exists, when ``FRICQ_AOT=0``, when an earlier build failed
    (``<name>.failed``), when another build holds the lock, or when there is no C compiler.
    """
    if not _enabled():
        return False
    try:
        path = extension_path()
        if path.is_file() or _failed_path().is_file():
            return False
        if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
            return False
        path.parent.mkdir(parents=True, exist_ok=True)
        lock = _lock_path()
        with contextlib.suppress(FileNotFoundError):
            if time.time() - lock.stat().st_mtime > _STALE_LOCK:
                lock.unlink()
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        os.close(fd)
        env = dict(os.environ)
        root = str(_ROOT.parent)  # the fricq being run, also from a source tree
        env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
        import subprocess

        subprocess.Popen(  # noqa: S603 (our own interpreter and module)
            [sys.executable, "-m", "fricq._aot", "build", "--background"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env=env, start_new_session=True, close_fds=True)
    except OSError:
        return False
    return True


def _main(argv: list[str]) -> int:
    if not argv or argv[0] != "build":
        print("usage: python -m fricq._aot build", file=sys.stderr)
        return 2
    background = "--background" in argv
    if background and hasattr(os, "nice"):
        with contextlib.suppress(OSError):
            os.nice(10)  # a background build must not slow the user's commands
    try:
        path = build()
    except Exception:
        if background:
            import traceback

            with contextlib.suppress(OSError):
                _failed_path().write_text(traceback.format_exc())
            return 1
        raise
    finally:
        if background:
            with contextlib.suppress(OSError):
                _lock_path().unlink()
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
