"""JSON logs of sample records: ``{"<run metadata>": ..., "entries": [{...}, {...}]}``.

Robot test benches often log one JSON object per run with the run's settings at the top
level and the samples as a list of flat objects under one key (the Rhoban BAM recorder:
``{"kp": 400, "vin": 7.4, "trajectory": "sin_sin", "entries": [{"timestamp": ...,
"position": ..., "load": ...}, ...]}``). A top-level list of sample objects is read too.

The mapping names record fields like table columns (``t = "timestamp"``, ``x =
"position"``); ``LIST:FIELD`` (``entries:position``) picks the list when the object holds
more than one. Booleans read as 0/1, a field missing from a record as NaN (dropped or
refused like any non-finite row). The top-level numbers and strings go to
``meta["run"]``, so the run's gains and supply voltage travel with the recording.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from fricq._typing import FloatArray
from fricq.errors import InputError
from fricq.io._assemble import assemble_table
from fricq.io._tables import found, table_specs
from fricq.io.inventory import Channel, LogInventory
from fricq.io.mapping import Mapping
from fricq.io.recording import Recording

__all__ = ["inventory", "read", "sniff"]

#: Largest JSON log read into memory [bytes] (the text is parsed whole).
MAX_BYTES = 512 * 1024 * 1024


def sniff(path: Path) -> bool:
    """True for a ``.json`` file whose text starts like a JSON object or list."""
    if not (path.is_file() and path.suffix.lower() == ".json"):
        return False
    with path.open("rb") as fh:
        head = fh.read(64).lstrip()
    return head[:1] in (b"{", b"[")


def _load(path: Path, source: str) -> Any:
    size = path.stat().st_size
    if size > MAX_BYTES:
        msg = f"JSON log of {size} bytes is larger than {MAX_BYTES} (split the run)"
        raise InputError(msg, source=source)
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as err:
        msg = f"not UTF-8 text (byte offset {err.start})"
        raise InputError(msg, source=source) from err
    except json.JSONDecodeError as err:
        msg = f"not valid JSON ({err.msg} at line {err.lineno}, column {err.colno})"
        raise InputError(msg, source=source) from err
    except RecursionError as err:
        msg = "JSON nested too deeply"
        raise InputError(msg, source=source) from err


def _is_records(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(r, dict) for r in value)


def _record_lists(doc: Any) -> dict[str, list[dict[str, Any]]]:
    """The lists of sample objects in `doc`, by key (``""`` for a top-level list)."""
    if _is_records(doc):
        return {"": doc}
    if isinstance(doc, dict):
        return {k: v for k, v in doc.items() if _is_records(v)}
    return {}


def _run_meta(doc: Any) -> dict[str, Any]:
    if not isinstance(doc, dict):
        return {}
    return {k: v for k, v in doc.items()
            if isinstance(v, str | bool) or (isinstance(v, int | float) and math.isfinite(v))}


def _choose(lists: dict[str, list[dict[str, Any]]], specs: list[str], source: str
            ) -> tuple[str, list[dict[str, Any]]]:
    named = {s.partition(":")[0] for s in specs if ":" in s}
    if len(named) > 1:
        msg = f"the mapping names fields of several lists ({', '.join(sorted(named))})"
        raise InputError(msg, source=source)
    if named:
        key = named.pop()
        if key not in lists:
            msg = f"no list of sample objects under {key!r} (found: {found(list(lists))})"
            raise InputError(msg, source=source)
        return key, lists[key]
    if not lists:
        msg = "no list of sample objects (expected e.g. {\"entries\": [{...}, ...]})"
        raise InputError(msg, source=source)
    if len(lists) > 1:
        msg = (f"several lists of sample objects ({', '.join(sorted(lists))}); name one in "
               "the mapping as LIST:FIELD")
        raise InputError(msg, source=source)
    return next(iter(lists.items()))


def _field_names(records: list[dict[str, Any]]) -> list[str]:
    names: dict[str, None] = {}
    for rec in records[:100]:
        names.update(dict.fromkeys(rec))
    return list(names)


def _column(records: list[dict[str, Any]], name: str, source: str) -> FloatArray:
    out = np.empty(len(records))
    for k, rec in enumerate(records):
        v = rec.get(name)
        if v is None:
            out[k] = math.nan
        elif isinstance(v, bool):
            out[k] = 1.0 if v else 0.0
        elif isinstance(v, int | float):
            out[k] = float(v)  # a huge integer becomes inf, refused as non-finite later
        else:
            msg = f"sample {k}: field {name!r} is {type(v).__name__} {v!r:.40}, not a number"
            raise InputError(msg, source=source)
    return out


def read(path: Path, mapping: Mapping | None) -> Recording:
    """Read a JSON log of sample records into a canonical recording.

    Parameters
    ----------
    path : Path
        The ``.json`` file.
    mapping : Mapping or None
        Field names and units (``LIST:FIELD`` or ``FIELD``); None uses fields ``t, i, x``.

    Returns
    -------
    Recording
        SI units, time order; ``meta["run"]`` holds the top-level numbers and strings.

    Raises
    ------
    InputError
        Unreadable or non-JSON file, no list of sample objects, missing or non-numeric
        field, bad time stamps.
    """
    source = str(path)
    mapping = mapping or Mapping()
    doc = _load(path, source)
    key, records = _choose(_record_lists(doc), list(mapping.signals.values()), source)
    fields = _field_names(records)
    # the list is chosen: the mapping's sources are plain field names from here on
    prefixed = replace(mapping, signals={k: v.partition(":")[2] if ":" in v else v
                                         for k, v in mapping.signals.items()})
    specs = table_specs(prefixed, fields, source=source, what="field")
    arrays = {signal: _column(records, spec, source) for signal, spec in specs.items()}
    t = arrays.pop("t")
    meta: dict[str, Any] = {
        "format": "json",
        "origins": {k: f"field {v!r}" + (f" of {key!r}" if key else "")
                    for k, v in specs.items()},
        "notes": [],
        "run": _run_meta(doc),
    }
    return assemble_table(t, arrays, prefixed, source=source, meta=meta, row_name="sample",
                          owned=True)


def inventory(path: Path) -> LogInventory:
    """List the numeric fields of the sample records, with counts and the time rate."""
    source = str(path)
    doc = _load(path, source)
    lists = _record_lists(doc)
    channels: list[Channel] = []
    notes = [f"run: {k} = {v!r}" for k, v in _run_meta(doc).items()]
    for key, records in lists.items():
        fields = _field_names(records)
        tname = next((f for f in fields if f in ("t", "time", "timestamp")), None)
        rate = duration = math.nan
        if tname is not None:
            tt = _column(records, tname, source)
            if tt.size > 1 and np.all(np.isfinite(tt)):
                duration = float(tt[-1] - tt[0])
                rate = (tt.size - 1) / duration if duration > 0 else math.nan
        for f in fields:
            sample = records[0].get(f)
            if isinstance(sample, bool | int | float):
                kind = "bool" if isinstance(sample, bool) else "float64"
                name = f"{key}:{f}" if key and len(lists) > 1 else f
                channels.append(Channel(name, kind, len(records), rate, duration))
    return LogInventory(source, "json", tuple(channels), tuple(notes))
