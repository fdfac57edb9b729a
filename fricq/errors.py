"""Errors, warnings and exit codes shared by every fricq module.

Every error carries a one-line message (what, problem, hint) so the CLI can print it as
``error: <message>`` without a traceback. The builtin bases let callers catch ``ValueError``
or ``OSError`` as well.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import IntEnum

__all__ = [
    "ConvergenceWarning",
    "DataWarning",
    "DriverError",
    "ExitCode",
    "FricqError",
    "FricqWarning",
    "InputError",
    "MethodError",
    "RigError",
    "SafetyTrip",
    "UsageError",
    "check_choice",
]


class ExitCode(IntEnum):
    """Process exit codes of the ``fricq`` command (documented in the README)."""

    OK = 0
    GATE_FAILED = 1
    INPUT_FAILED = 2
    USAGE = 3
    SAFETY_TRIP = 4
    INTERRUPTED = 130


class FricqError(Exception):
    """Base of every error fricq raises on purpose; ``str(err)`` is one line.

    ``str(err)`` reads ``source: key: message`` (each part only when given): `source` names
    the file, `key` the setting in it or the command-line option, `message` the problem.
    The fields stay separate so a caller can re-raise with another `source` without
    repeating the key.
    """

    exit_code: ExitCode = ExitCode.INPUT_FAILED

    def __init__(self, message: str, *, source: str | None = None,
                 key: str | None = None) -> None:
        self.source = source
        self.key = key
        self.message = message
        text = ": ".join(part for part in (source, key, message) if part)
        super().__init__(" ".join(text.split("\n")))


class InputError(FricqError, ValueError):
    """An unusable log or input file (missing column, NaN, bad time stamps, ...)."""


class RigError(FricqError, ValueError):
    """A bad rig, mapping or model file key or value: a file that cannot be processed
    (exit code 2, like an unusable log). A bad command-line value is a :class:`UsageError`.
    """


class UsageError(FricqError, ValueError):
    """A bad value given on the command line or to an API: an unknown method, compensator,
    effect or option name, an option value out of range, or an optional dependency the
    chosen option needs but that is not installed (exit code 3). `key` names the option
    (``--jobs``) or setting (``cr.wn``)."""

    exit_code = ExitCode.USAGE


def check_choice(kind: str, name: str, known: Iterable[str], *, key: str | None = None) -> str:
    """Return `name` if it is one of `known`; else raise :class:`UsageError`.

    The one registry check for every name a user picks (methods, compensators, effects,
    options): ``check_choice("method", "elipse", METHODS)`` raises
    ``unknown method 'elipse' (known: karnopp_ls, ellipse, ...)``.
    """
    choices = list(known)
    if name not in choices:
        msg = f"unknown {kind} {name!r} (known: {', '.join(choices) or 'none'})"
        raise UsageError(msg, key=key)
    return name


class MethodError(FricqError, RuntimeError):
    """A method cannot produce a result on this data (no oscillation, singular fit, ...)."""


class DriverError(FricqError, OSError):
    """Input/output with a cart driver failed."""


class SafetyTrip(FricqError):
    """The real-time supervisor stopped the run; ``reason`` names the trip."""

    exit_code = ExitCode.SAFETY_TRIP

    def __init__(self, reason: str, detail: str = "") -> None:
        self.reason = reason
        super().__init__(f"safety stop: {reason}" + (f" ({detail})" if detail else ""))


class FricqWarning(UserWarning):
    """Base of fricq's warnings."""


class ConvergenceWarning(FricqWarning):
    """An optimiser or iteration stopped before meeting its tolerance."""


class DataWarning(FricqWarning):
    """The data were usable but something about them deserves attention."""
