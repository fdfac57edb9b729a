"""Where a compensator's friction model comes from: an identify JSON or a rig file."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

from fricq._files import read_text_file, read_toml_file
from fricq.errors import DataWarning, RigError
from fricq.rig import FrictionParams, rig_from_dict

__all__ = ["SEED_MODEL", "VS_PER_DV", "friction_table", "load_model", "model_from_dict",
           "read_model_file"]

#: ``vs = DV / 0.6`` (the seed's LuGre choice, after Olsson et al.: ``DV = 0.6 vs``).
VS_PER_DV = 1.0 / 0.6

#: The parameters the seed's compensators used on the rig (seed sections 4.2-4.3: Fc, Fv
#: from the Karnopp regression, Fs from the ellipse, DV = 0.004 m/s, the LuGre choices).
SEED_MODEL = FrictionParams(
    model="karnopp", Fs_pos=10.23, Fs_neg=13.79, Fc_pos=5.83, Fc_neg=9.24, Fv_pos=11.00,
    Fv_neg=9.25, DV=0.004, vs=0.004 * VS_PER_DV, sigma0=1100.0,
    sigma1=2.0 * math.sqrt(1100.0))


#: Keys of an identify ``model`` block that describe the answer, not the friction law.
_ANSWER_KEYS = frozenset({"parameters", "complete", "warnings"})


def friction_table(block: dict[str, Any], *, source: str = "<dict>") -> dict[str, Any]:
    """The ``[friction]`` keys of an identify ``model`` block (see :func:`model_from_dict`).

    The answer's keys are dropped; in an incomplete block an undetermined ``Fs`` takes its
    lower bound with a warning, and any other undetermined parameter raises
    :class:`~fricq.errors.RigError`.
    """
    table = {k: v for k, v in block.items() if k not in _ANSWER_KEYS}
    if block.get("complete") is False:
        for name, p in (block.get("parameters") or {}).items():
            if not isinstance(p, dict) or p.get("value") is not None:
                continue
            if name.startswith("Fs_") and isinstance(p.get("lo"), int | float):
                table[name] = float(p["lo"])
                warnings.warn(f"{source}: {name} was not determined ({p.get('reason', '')}); "
                              f"using its lower bound {p['lo']:.4g} {p.get('unit', 'N')} "
                              "(no static excess)",
                              DataWarning, stacklevel=2)
                continue
            msg = (f"the identified model leaves {name} undetermined "
                   f"({p.get('reason', 'see its parameters')}); give it in a rig file's "
                   "[friction] or identify a log that determines it")
            raise RigError(msg, source=source)
    return table


def model_from_dict(block: dict[str, Any], *, source: str = "<dict>") -> FrictionParams:
    """A friction model from an identify ``model`` block or a ``[friction]`` table.

    Keys are those of :class:`~fricq.rig.FrictionParams`; missing ones take its defaults,
    except ``vs``, which follows the block's ``DV`` as ``DV / 0.6`` (an identify model has
    no Stribeck velocity; the LuGre observer needs one).

    An identify ``model`` block also carries its answer (``parameters``, ``complete``,
    ``warnings``); those are read, not passed on. In an incomplete block (``complete =
    false``) an undetermined static friction takes the lower end of the range the log
    bounds it to (``Fs = Fc``: no static excess, which never makes a compensator push
    harder than measured), with a :class:`~fricq.errors.DataWarning` naming it; any
    other undetermined parameter is refused rather than filled with a default.

    Raises
    ------
    RigError
        On an unknown key or an impossible value, naming the key, or an undetermined
        parameter other than ``Fs``.
    """
    table = friction_table(block, source=source)
    if "vs" not in table and "DV" in table and isinstance(table["DV"], int | float):
        table["vs"] = table["DV"] * VS_PER_DV
    return rig_from_dict({"friction": table}, source=source).friction


def read_model_file(path: str | Path) -> Any:
    """The content of a friction-model file: a rig TOML's tables (suffix ``.toml``, which
    must hold ``[friction]``) or the JSON value of anything else. The one reader of model
    files (``compensate --model``, ``validate --model``).

    Raises
    ------
    RigError
        If the file is missing or unreadable, is not valid JSON / TOML, or is a rig file
        without ``[friction]``.
    """
    p = Path(path)
    if p.suffix.lower() == ".toml":
        data = read_toml_file(p, "model")
        if "friction" not in data:
            msg = "rig file has no [friction] table"
            raise RigError(msg, source=str(p))
        return data
    text = read_text_file(p, "model")
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        msg = f"not valid JSON ({err.msg}, line {err.lineno})"
        raise RigError(msg, source=str(p)) from err


def load_model(path: str | Path) -> FrictionParams:
    """Read the friction model of a ``fricq identify --json`` file.

    Accepts the identify report (its ``model`` block), a bare model block, a rig TOML
    file (its ``[friction]``; suffix ``.toml``), or the word ``seed`` for
    :data:`SEED_MODEL`.

    Raises
    ------
    RigError
        If the file is missing or unreadable, holds no model (e.g. the regression failed,
        or a multi-log report), or a bad key or value.
    """
    if str(path) == "seed":
        return SEED_MODEL
    p = Path(path)
    data = read_model_file(p)
    if p.suffix.lower() == ".toml":
        return rig_from_dict(data, source=str(p)).friction
    if isinstance(data, dict) and isinstance(data.get("model"), dict):
        data = data["model"]
    elif isinstance(data, dict) and "logs" in data:
        msg = "a multi-log identify report; identify one log for a model"
        raise RigError(msg, source=str(p))
    if not isinstance(data, dict) or not any(k.startswith(("Fc_", "Fs_")) for k in data):
        msg = "no friction model (expected the 'model' block of fricq identify --json)"
        raise RigError(msg, source=str(p))
    return model_from_dict(data, source=str(p))
