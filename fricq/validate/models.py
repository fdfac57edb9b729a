"""Friction models to validate, read from an identify output or a rig file.

Accepted files:

- a ``fricq identify --json`` output (one log, or ``{"logs": [...]}`` for several): every
  method whose parameters make a complete model, plus the assembled ``model`` block when
  it differs from them. Per method (status ``ok`` only):

  * ``Fs±, Fc±, Fv±`` (``ramp``): Karnopp with the method's ``DV`` (else the model
    block's, else the seed's 0.002 m/s);
  * ``Fc±, Fv±`` without ``Fs`` (``karnopp_ls``): Karnopp with the method's ``DV`` and
    ``Fs±`` from the model block;
  * ``Fc±, Fs±`` without ``Fv`` (``ellipse``): Coulomb + static, no viscous term.

- a rig TOML file with a ``[friction]`` table, or a JSON object that is such a table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from fricq.compensate.model import friction_table, read_model_file
from fricq.errors import RigError
from fricq.rig import FrictionParams, rig_from_dict

__all__ = ["load_models"]

_SIDES = ("pos", "neg")
_DV_DEFAULT = FrictionParams().DV


def _number(d: dict[str, Any], key: str) -> float | None:
    v = d.get(key)
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def _values(d: dict[str, Any], kind: str) -> dict[str, float] | None:
    vals = {f"{kind}_{s}": _number(d, f"{kind}_{s}") for s in _SIDES}
    if any(v is None for v in vals.values()):
        return None
    return {k: v for k, v in vals.items() if v is not None}


def _method_model(res: dict[str, Any], block: dict[str, Any] | None) -> dict[str, Any] | None:
    """The ``[friction]`` table a method's flat result makes, or None."""
    if res.get("status") != "ok":
        return None
    fs, fc, fv = (_values(res, k) for k in ("Fs", "Fc", "Fv"))
    if fc is None:
        return None
    if fv is not None:
        if fs is None:
            fs = _values(block, "Fs") if block else None
        if fs is None:
            return None
        dv = _number(res, "DV") or (block and _number(block, "DV")) or _DV_DEFAULT
        return {"model": "karnopp", **fs, **fc, **fv, "DV": dv}
    if fs is not None:
        return {"model": "coulomb_static", **fs, **fc, "Fv_pos": 0.0, "Fv_neg": 0.0}
    return None


def _friction(table: dict[str, Any], source: str) -> FrictionParams:
    return rig_from_dict({"friction": table}, source=source).friction


def _from_report(rep: dict[str, Any], source: str, prefix: str) -> dict[str, FrictionParams]:
    methods = rep.get("methods")
    if not isinstance(methods, dict):
        msg = "'methods' must be an object of method results"
        raise RigError(msg, source=source)
    block = rep.get("model") if isinstance(rep.get("model"), dict) else None
    if block is not None:  # the answer's keys dropped, an undetermined Fs at its lower bound
        block = friction_table(block, source=source)
    out: dict[str, FrictionParams] = {}
    for name, res in methods.items():
        table = _method_model(res, block) if isinstance(res, dict) else None
        if table is None:
            continue
        try:
            out[prefix + name] = _friction(table, source)
        except RigError:
            continue  # e.g. a negative regression estimate: not a friction magnitude
    if block is not None:
        model = _friction(block, source)
        if model not in out.values():
            out[prefix + "model"] = model
    return out


def _from_json(data: Any, source: str) -> dict[str, FrictionParams]:
    if not isinstance(data, dict):
        msg = "expected a JSON object (an identify output or a friction table)"
        raise RigError(msg, source=source)
    if "logs" in data and isinstance(data["logs"], list):
        out: dict[str, FrictionParams] = {}
        for rep in data["logs"]:
            stem = Path(str(rep.get("source", "log"))).name.split(".")[0]
            out.update(_from_report(rep, source, f"{stem}/"))
        return out
    if "methods" in data:
        return _from_report(data, source, "")
    if "model" in data or any(k.startswith(("Fs_", "Fc_", "Fv_")) for k in data):
        return {Path(source).name.split(".")[0]: _friction(data, source)}
    msg = ("not an identify output, a rig file or a friction table (no 'methods', 'model' "
           "or friction keys)")
    raise RigError(msg, source=source)


def load_models(path: str | Path) -> dict[str, FrictionParams]:
    """Read the friction models in `path` (identify JSON, friction JSON or rig TOML).

    Parameters
    ----------
    path : str or Path
        The model file.

    Returns
    -------
    dict of str to FrictionParams
        Model name (method name, ``model``, ``<log>/<method>`` for a multi-log output, or
        the file's stem for a single table) to parameters, in file order.

    Raises
    ------
    RigError
        If the file is missing or unreadable, is neither JSON nor TOML, holds an unknown
        friction key or an impossible value, or holds no usable model.
    """
    p = Path(path)
    source = str(p)
    data = read_model_file(p)
    if p.suffix.lower() == ".toml":
        models = {p.name.split(".")[0]: rig_from_dict(data, source=source).friction}
    else:
        models = _from_json(data, source)
    if not models:
        msg = ("holds no usable friction model (no method with status ok makes a complete "
               "model, and there is no 'model' block)")
        raise RigError(msg, source=source)
    return models
