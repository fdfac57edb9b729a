"""Plain-text renderings for the terminal (computes nothing)."""

from __future__ import annotations

from collections.abc import Sequence

from fricq.rig import Rig, dump_rig

__all__ = ["format_gains", "format_optional", "format_rig"]


def format_rig(rig: Rig, poles: Sequence[complex]) -> str:
    """The resolved rig as TOML, with the closed-loop poles as a comment."""
    head = f"# rig: {rig.source}\n# closed-loop poles of the linearised rig [1/s]: "
    return head + _poles(poles) + "\n" + dump_rig(rig)


def format_gains(K: Sequence[float], poles: Sequence[complex]) -> str:
    """Designed gains as a ``[controller]`` TOML snippet with the resulting poles."""
    ks = ", ".join(f"{k:.6g}" for k in K)
    return f"# closed-loop poles [1/s]: {_poles(poles)}\n[controller]\nK = [{ks}]\n"


def _poles(poles: Sequence[complex]) -> str:
    out = []
    for p in sorted((complex(z) for z in poles), key=lambda z: (z.real, z.imag)):
        out.append(f"{p.real:.4g}" if abs(p.imag) < 1e-9 else f"{p.real:.4g}{p.imag:+.4g}j")
    return ", ".join(out)


def format_optional(value: float | None, fmt: str, *, scale: float = 1.0, unit: str = "") -> str:
    """A measure that may be missing: ``-`` for None, else ``scale * value`` as `fmt`.

    Parameters
    ----------
    value : float or None
        The measure in SI units (e.g. [m], [s]); None where it does not exist.
    fmt : str
        Format specification of the scaled number, e.g. ``".1f"`` or ``"7.1f"``.
    scale : float
        Factor to the displayed unit, e.g. 1e3 for [m] -> [mm] or [s] -> [ms].
    unit : str
        Displayed unit, appended after a space ("" for none).

    Returns
    -------
    str
        ``-`` (without the unit) when `value` is None.
    """
    if value is None:
        return "-"
    text = format(value if scale == 1.0 else scale * value, fmt)
    return f"{text} {unit}" if unit else text
