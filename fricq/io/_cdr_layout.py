"""Byte offsets of the fields of one serialised ROS message (CDR or ROS 1), for bulk decoding.

A topic whose messages all have the same serialised layout (same length, same string and
sequence sizes) keeps every field at the same byte offset in every payload. :func:`find_layout`
walks one payload along its type definition and returns those offsets, plus the offset and
value of every length prefix, so the bulk reader can check the layout of every other message
with one vectorised comparison.

The rules are those of the ``rosbags`` deserialisers (``rosbags/serde/cdr.py``, ``ros1.py``):

* CDR (ROS 2): a 4-byte encapsulation header (byte 1: 1 = little endian, 0 = big endian);
  positions and alignment count from the byte after it; a primitive of size ``s`` (1, 2, 4,
  8) starts at a multiple of ``s``; strings are a uint32 length (NUL included), the bytes and
  the NUL; sequences a uint32 count (4-aligned) then the elements, aligned to the element;
  fixed arrays have no count; a nested message aligns to its first field.
* ROS 1: no header, no alignment, little endian; strings a uint32 length without NUL;
  sequences a uint32 count; fixed arrays no count.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

from fricq.io.mapping import FieldPath

__all__ = ["Layout", "LayoutError", "find_layout"]

#: Size [bytes] and NumPy kind of each primitive ROS type.
_PRIMS: dict[str, tuple[int, str]] = {
    "bool": (1, "u1"),
    "byte": (1, "u1"),
    "char": (1, "u1"),
    "octet": (1, "u1"),
    "int8": (1, "i1"),
    "uint8": (1, "u1"),
    "int16": (2, "i2"),
    "uint16": (2, "u2"),
    "int32": (4, "i4"),
    "uint32": (4, "u4"),
    "int64": (8, "i8"),
    "uint64": (8, "u8"),
    "float32": (4, "f4"),
    "float64": (8, "f8"),
}
#: More walking steps than this (huge arrays of nested messages) is not worth a bulk path.
_MAX_STEPS = 20_000
_STAMP = (("header", "stamp", "sec"), ("header", "stamp", "nanosec"))


class LayoutError(ValueError):
    """The payload cannot be laid out (type unknown, truncated, exotic type)."""


@dataclass(frozen=True, slots=True)
class Layout:
    """Where the wanted fields sit in every payload of a fixed-layout topic.

    Attributes
    ----------
    size : int
        Payload length [bytes], encapsulation header included.
    head : bytes
        The first 4 bytes for CDR (encapsulation), empty for ROS 1.
    prefixes : tuple of (int, int)
        Offset [bytes from payload start] and value of every string length and sequence
        count: equal values in every message mean equal offsets for every field.
    fields : dict of FieldPath to (int, str)
        Offset and NumPy dtype (``"<f8"``) of each wanted numeric field.
    stamp : tuple of (int, str) or None
        Offsets and dtypes of ``header.stamp.sec`` and ``.nanosec``; None without a header.
    """

    size: int
    head: bytes
    prefixes: tuple[tuple[int, int], ...]
    fields: dict[FieldPath, tuple[int, str]]
    stamp: tuple[tuple[int, str], tuple[int, str]] | None


class _Walker:
    """Walk one payload along a type definition, recording offsets of wanted leaves."""

    def __init__(self, typestore: Any, raw: bytes, *, cdr: bool, wanted: set[FieldPath]) -> None:
        self.defs = typestore.fielddefs
        self.raw = raw
        self.cdr = cdr
        self.base = 4 if cdr else 0
        self.end = "<" if (not cdr or raw[1] == 1) else ">"
        self.pos = self.base
        self.wanted = wanted
        self.found: dict[FieldPath, tuple[int, str]] = {}
        self.prefixes: list[tuple[int, int]] = []
        self.steps = 0

    def _align(self, size: int) -> None:
        if self.cdr and size > 1:
            rel = self.pos - self.base
            self.pos = self.base + ((rel + size - 1) & -size)

    def _u32(self) -> int:
        self._align(4)
        if self.pos + 4 > len(self.raw):
            msg = f"payload ends inside a length at byte {self.pos}"
            raise LayoutError(msg)
        (value,) = struct.unpack_from(self.end + "I", self.raw, self.pos)
        self.prefixes.append((self.pos, value))
        self.pos += 4
        return int(value)

    def _tick(self, n: int = 1) -> None:
        self.steps += n
        if self.steps > _MAX_STEPS:
            msg = "message too large to lay out"
            raise LayoutError(msg)

    def _first_align(self, desc: tuple[Any, Any]) -> int:
        """Alignment of a field: its first primitive (4 for strings and sequences)."""
        kind, sub = desc
        kind = int(kind)
        if kind == 1:  # BASE
            return 4 if sub[0] in ("string", "wstring") else _PRIMS[sub[0]][0]
        if kind == 2:  # NAME
            fields = self._fields(sub)
            return self._first_align(fields[0][1]) if fields else 1
        if kind == 3:  # ARRAY
            return self._first_align(sub[0])
        return 4  # SEQUENCE

    def _fields(self, typename: str) -> list[tuple[str, tuple[Any, Any]]]:
        try:
            return list(self.defs[typename][1])
        except KeyError:
            msg = f"type {typename} unknown"
            raise LayoutError(msg) from None

    def message(self, typename: str, path: FieldPath) -> None:
        for name, desc in self._fields(typename):
            self.field(desc, (*path, name))

    def field(self, desc: tuple[Any, Any], path: FieldPath) -> None:
        self._tick()
        kind, sub = desc
        kind = int(kind)
        if kind == 1:
            self.base_value(sub[0], path)
        elif kind == 2:
            if self.cdr:
                self._align(self._first_align(desc))
            self.message(sub, path)
        elif kind == 3:
            self.elements(sub[0], int(sub[1]), path)
        elif kind == 4:
            count = self._u32()
            if count and self.cdr:
                self._align(self._first_align(sub[0]))
            self.elements(sub[0], count, path)
        else:
            msg = f"unknown field kind {kind}"
            raise LayoutError(msg)

    def elements(self, sub: tuple[Any, Any], count: int, path: FieldPath) -> None:
        kind, name = int(sub[0]), sub[1]
        if kind == 1 and name[0] in _PRIMS:
            size, code = _PRIMS[name[0]]
            if count:  # rosbags aligns the elements of a non-empty sequence only
                self._align(size)
            for k in range(count):
                if (*path, k) in self.wanted:
                    self.found[(*path, k)] = (self.pos + k * size, self.end + code)
            self.pos += count * size
            if self.pos > len(self.raw):
                msg = "payload ends inside an array"
                raise LayoutError(msg)
            return
        self._tick(count)
        for k in range(count):
            self.field(sub, (*path, k))

    def base_value(self, name: str, path: FieldPath) -> None:
        if name in ("string", "wstring"):
            if name == "wstring":
                msg = "wstring fields are not laid out"
                raise LayoutError(msg)
            n = self._u32()
            if self.cdr and n == 0:
                msg = "CDR string without terminator"
                raise LayoutError(msg)
            self.pos += n
            if self.pos > len(self.raw):
                msg = "payload ends inside a string"
                raise LayoutError(msg)
            return
        if name not in _PRIMS:
            msg = f"primitive {name} not laid out"
            raise LayoutError(msg)
        size, code = _PRIMS[name]
        self._align(size)
        if path in self.wanted:
            self.found[path] = (self.pos, self.end + code)
        self.pos += size
        if self.pos > len(self.raw):
            msg = "payload ends inside a field"
            raise LayoutError(msg)


def find_layout(
    typestore: Any, msgtype: str, raw: bytes, paths: list[FieldPath], *, cdr: bool
) -> Layout:
    """Lay out one payload of `msgtype`: offsets of `paths`, the header stamp and prefixes.

    Parameters
    ----------
    typestore : rosbags Typestore
        Knows `msgtype` and its nested types.
    msgtype : str
        ``pkg/msg/Type``.
    raw : bytes
        One serialised message (with the CDR encapsulation header when `cdr`).
    paths : list of FieldPath
        Wanted numeric fields (``("position", 0)``, ``("linear", "x")``).
    cdr : bool
        CDR (ROS 2) rules, else ROS 1.

    Raises
    ------
    LayoutError
        Unknown type, truncated payload, trailing bytes, a wanted path that is not a numeric
        leaf, or a message too large to lay out.
    """
    if cdr and (len(raw) < 4 or raw[:2] not in (b"\x00\x00", b"\x00\x01")):
        msg = "not a CDR payload (encapsulation header)"
        raise LayoutError(msg)
    wanted = set(paths) | set(_STAMP)
    w = _Walker(typestore, raw, cdr=cdr, wanted=wanted)
    w.message(msgtype, ())
    # CDR payloads may be padded to 4 bytes after the last field; ROS 1 must end exactly.
    if w.pos > len(raw) or (not cdr and w.pos != len(raw)) or (cdr and len(raw) - w.pos > 3):
        msg = f"payload is {len(raw)} bytes, the type lays out {w.pos}"
        raise LayoutError(msg)
    missing = [p for p in paths if p not in w.found]
    if missing:
        msg = f"field {missing[0]} is not a numeric leaf"
        raise LayoutError(msg)
    stamp = None
    if all(p in w.found for p in _STAMP):
        stamp = (w.found[_STAMP[0]], w.found[_STAMP[1]])
    return Layout(
        size=len(raw),
        head=raw[:4] if cdr else b"",
        prefixes=tuple(w.prefixes),
        fields={p: w.found[p] for p in paths},
        stamp=stamp,
    )
