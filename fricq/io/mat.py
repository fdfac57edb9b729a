"""MATLAB ``.mat`` files: v4/v5/v7 through ``scipy.io``, v7.3 (HDF5) through ``h5py``.

A source names a variable, optionally a struct field path and an index: ``t``,
``data.qm``, ``y[1]``. Vectors (N x 1 or 1 x N) are used as they are; ``[k]`` picks signal
k (0-based) of an N x k or k x N matrix, along its shorter dimension.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import InputError
from fricq.io._assemble import assemble_table
from fricq.io._tables import found, table_specs
from fricq.io.inventory import Channel, LogInventory
from fricq.io.mapping import FieldPath, Mapping, format_field_path, parse_field_path
from fricq.io.recording import Recording

__all__ = ["inventory", "read", "sniff"]

_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def sniff(path: Path) -> bool:
    """True for a ``.mat`` file."""
    return path.is_file() and path.suffix.lower() == ".mat"


def _is_v73(path: Path) -> bool:
    with path.open("rb") as fh:
        head = fh.read(520)
    return b"MATLAB 7.3" in head[:116] or head[512:520] == _HDF5_MAGIC


def _load_v5(path: Path, source: str) -> dict[str, Any]:
    import scipy.io

    try:
        data = scipy.io.loadmat(path, simplify_cells=True)
    except MemoryError as err:
        msg = "cannot read as a MATLAB file (a size in it asks for more memory than exists)"
        raise InputError(msg, source=source) from err
    except Exception as err:  # noqa: BLE001 - scipy's parser fails on corrupt data in
        # many ways (zlib.error, struct.error, IndexError, ...): all mean a damaged file
        msg = f"cannot read as a MATLAB file ({_detail(err)})"
        raise InputError(msg, source=source) from err
    return {k: v for k, v in data.items() if not k.startswith("__")}


def _detail(err: BaseException) -> str:
    text = " ".join(str(err).split())[:200]
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _array(value: Any) -> np.ndarray | None:
    """`value` as an array, or None for what numpy cannot hold (ragged cells)."""
    try:
        return np.asarray(value)
    except (ValueError, TypeError):
        return None


def _load_v73(path: Path, source: str) -> dict[str, Any]:
    try:
        import h5py
    except ImportError as err:
        msg = "MATLAB v7.3 files need h5py: pip install 'fricq[hdf5]'"
        raise InputError(msg, source=source) from err

    def walk(group: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, item in group.items():
            if key.startswith("#"):
                continue  # MATLAB's #refs# bookkeeping
            if isinstance(item, h5py.Group):
                out[key] = walk(item)
            elif item.dtype.kind in "fiub":
                out[key] = np.asarray(item[()]).T  # HDF5 stores MATLAB arrays transposed
        return out

    try:
        with h5py.File(path, "r") as fh:
            return walk(fh)
    except Exception as err:  # noqa: BLE001 - h5py/HDF5 errors on a damaged file
        msg_0 = f"cannot read as MATLAB v7.3/HDF5 ({_detail(err)})"
        raise InputError(msg_0, source=source) from err


def _load(path: Path, source: str) -> dict[str, Any]:
    return _load_v73(path, source) if _is_v73(path) else _load_v5(path, source)


def _resolve(data: dict[str, Any], path: FieldPath, source: str) -> FloatArray:
    """Follow `path` into the variables; return a 1-D float array."""
    obj: Any = data
    spec = format_field_path(path)
    for part in path:
        if isinstance(part, str):
            if not isinstance(obj, dict) or part not in obj:
                have = list(obj) if isinstance(obj, dict) else []
                msg = f"variable {spec!r}: no {part!r} (found: {found(have)})"
                raise InputError(msg, source=source)
            obj = obj[part]
        else:
            arr = _array(obj)
            if arr is None or arr.ndim != 2:
                msg_0 = f"variable {spec!r}: [index] needs a matrix"
                raise InputError(msg_0, source=source)
            axis = 1 if arr.shape[0] >= arr.shape[1] else 0
            if not -arr.shape[axis] <= part < arr.shape[axis]:
                msg = f"variable {spec!r}: index {part} out of range ({arr.shape[axis]} signals)"
                raise InputError(msg, source=source)
            obj = arr[:, part] if axis == 1 else arr[part, :]
    arr = _array(obj)
    if arr is None or arr.dtype.kind == "O":
        msg = f"variable {spec!r} is a cell or struct array (need a numeric vector)"
        raise InputError(msg, source=source)
    if arr.dtype.kind not in "fiub" or (arr.ndim == 2 and min(arr.shape) > 1) or arr.ndim > 2:
        shape = "x".join(map(str, arr.shape))
        msg = f"variable {spec!r} is {shape} {arr.dtype} (need a numeric vector; add [k])"
        raise InputError(msg, source=source)
    return arr.astype(np.float64).ravel()


def read(path: Path, mapping: Mapping | None) -> Recording:
    """Read a ``.mat`` log into a canonical recording.

    Parameters
    ----------
    path : Path
        The ``.mat`` file (v4/v5/v7, or v7.3 with the ``hdf5`` extra).
    mapping : Mapping or None
        Variable names and units; None uses variables ``t, i, x[, theta, ...]``.

    Returns
    -------
    Recording
        SI units, time order; theta None when no rod angle is mapped.

    Raises
    ------
    InputError
        Unreadable file, missing or non-vector variable, length mismatch, bad time stamps.
    """
    source = str(path)
    mapping = mapping or Mapping()
    data = _load(path, source)
    names = list(data)
    specs = table_specs(
        mapping,
        names + [s for s in mapping.signals.values() if _exists(data, s)],
        source=source,
        what="variable",
    )
    arrays: dict[str, FloatArray] = {}
    for signal, spec in specs.items():
        try:
            fpath = parse_field_path(spec)
        except ValueError as err:
            msg = f"variable {spec!r}: {err}"
            raise InputError(msg, source=source) from err
        arrays[signal] = _resolve(data, fpath, source)
    t = arrays.pop("t")
    for signal, v in arrays.items():
        if v.size != t.size:
            msg = f"variable {specs[signal]!r} has {v.size} samples, {specs['t']!r} has {t.size}"
            raise InputError(msg, source=source)
    meta: dict[str, Any] = {
        "format": "mat",
        "origins": {k: f"variable {v!r}" for k, v in specs.items()},
        "notes": [],
        "scalars": _scalars(data),
    }
    return assemble_table(t, arrays, mapping, source=source, meta=meta, row_name="sample")


def _exists(data: dict[str, Any], spec: str) -> bool:
    try:
        _resolve(data, parse_field_path(spec), "")
    except (InputError, ValueError):
        return False
    return True


def _scalars(data: dict[str, Any]) -> dict[str, float]:
    """Scalar numeric variables (gains, constants): kept in meta for provenance."""
    out = {}
    for k, v in data.items():
        arr = _array(v) if not isinstance(v, dict) else None
        if arr is not None and arr.size == 1 and arr.dtype.kind in "fiu":
            out[k] = float(arr.ravel()[0])
    return out


def inventory(path: Path) -> LogInventory:
    """List the variables of a ``.mat`` file with shape, type and the rate of ``t``."""
    source = str(path)
    data = _load(path, source)
    rate = duration = math.nan
    t = _array(data.get("t", data.get("time")))
    if t is not None and t.dtype.kind in "fiub" and t.size > 1:
        tt = t.astype(np.float64).ravel()
        duration = float(tt[-1] - tt[0])
        rate = (tt.size - 1) / duration if duration > 0 and math.isfinite(duration) \
            else math.nan
    channels = []
    for name, arr in _flatten(data):
        kind = f"{arr.dtype} {'x'.join(map(str, arr.shape))}"
        n = max(arr.shape) if arr.ndim else 1
        channels.append(
            Channel(
                name, kind, int(n), rate if n > 1 else math.nan, duration if n > 1 else math.nan
            )
        )
    notes = ("MATLAB v7.3 (HDF5)",) if _is_v73(path) else ()
    return LogInventory(source, "mat", tuple(channels), notes)


def _flatten(data: dict[str, Any], prefix: str = "", depth: int = 0
             ) -> list[tuple[str, np.ndarray]]:
    """Numeric arrays below `data` by dotted name (structs nested at most 32 deep)."""
    out: list[tuple[str, np.ndarray]] = []
    for k, v in data.items():
        if isinstance(v, dict):
            if depth < 32:
                out.extend(_flatten(v, f"{prefix}{k}.", depth + 1))
        elif (arr := _array(v)) is not None and arr.dtype.kind in "fiub":
            out.append((prefix + k, arr))
    return out
