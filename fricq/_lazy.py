"""Packages whose public names load on first use (PEP 562).

A package states where each name lives and installs the two module hooks this returns, so
importing it (or one of its light submodules) does not import the heavy ones: start-up of
the commands (``fricq rig show``, ``fricq run --help``) stays a fraction of a second.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, where: Mapping[str, str], names: Sequence[str]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for `package`: a name of `where` is imported from
    ``package.<where[name]>`` when first asked for and then kept in the package;
    ``dir()`` lists the package's globals and `names` (its ``__all__``)."""
    def getattr_(name: str) -> Any:
        module = where.get(name)
        if module is None:
            msg = f"module {package!r} has no attribute {name!r}"
            raise AttributeError(msg)
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        setattr(sys.modules[package], name, value)
        return value

    def dir_() -> list[str]:
        return sorted({*vars(sys.modules[package]), *names})

    return getattr_, dir_
