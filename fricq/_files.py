"""The one reader of fricq's small input files (rig, mapping, model): text and TOML.

Every such file fails the same ways (missing, a folder or pipe, not UTF-8, not TOML, absurdly
large), and each failure is one :class:`~fricq.errors.RigError` line naming the file, worded
the same for every kind of file. The readers of recordings are in :mod:`fricq.io`; they
start at :func:`existing_log`, which is here so that the commands can check their log
arguments without importing numpy.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from fricq.errors import InputError, RigError
from fricq.outputs import note_input

__all__ = ["existing_log", "read_text_file", "read_toml_file"]


def read_text_file(path: str | Path, what: str, *, max_bytes: int | None = None) -> str:
    """The UTF-8 text of the `what` file (``"rig"``, ``"mapping"``, ``"model"``) at `path`.

    Raises
    ------
    RigError
        If the file is missing or unreadable, not a regular file, larger than `max_bytes`,
        or not UTF-8 text.
    """
    p = Path(path)
    source = str(p)
    try:
        st = p.stat()
    except OSError as err:
        msg = f"cannot read {what} file ({err.strerror})"
        raise RigError(msg, source=source) from err
    if not stat.S_ISREG(st.st_mode):
        msg = f"not a regular file (a {what} file is a small text file)"
        raise RigError(msg, source=source)
    if max_bytes is not None and st.st_size > max_bytes:
        msg = f"{st.st_size} bytes: too large for a {what} file (at most {max_bytes} bytes)"
        raise RigError(msg, source=source)
    try:
        raw = p.read_bytes()
    except OSError as err:
        msg = f"cannot read {what} file ({err.strerror})"
        raise RigError(msg, source=source) from err
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        msg = (f"not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start}); a {what} "
               "file is UTF-8 text")
        raise RigError(msg, source=source) from err


def read_toml_file(path: str | Path, what: str, *, max_bytes: int | None = None
                   ) -> dict[str, Any]:
    """The tables of the TOML `what` file at `path` (see :func:`read_text_file`).

    Raises
    ------
    RigError
        As :func:`read_text_file`, or if the text is not valid TOML.
    """
    text = read_text_file(path, what, max_bytes=max_bytes)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        msg = f"not valid TOML ({err})"
        raise RigError(msg, source=str(path)) from err
    except RecursionError as err:  # tomllib recurses on nested arrays
        msg = "not valid TOML (nested too deeply)"
        raise RigError(msg, source=str(path)) from err


def existing_log(path: str | Path) -> Path:
    """`path` if it is a non-empty, readable regular file or a folder (a bag), noted as
    an input (:func:`fricq.outputs.note_input`: no output may overwrite it).

    The readers of :mod:`fricq.io` start here; the commands call it on their log arguments
    before they import the library, so a missing log fails at once. Named pipes, devices
    and sockets are refused: reading one can wait forever.

    Raises
    ------
    InputError
        Naming the problem: not found, a folder that cannot be read, not a regular file,
        empty, or permission denied.
    """
    p = Path(path)
    source = str(p)
    try:
        st = p.stat()
    except FileNotFoundError:
        msg = "file not found"
        raise InputError(msg, source=source) from None
    except OSError as err:
        msg = f"cannot read ({err.strerror or err})"
        raise InputError(msg, source=source) from err
    if stat.S_ISDIR(st.st_mode):
        if not os.access(p, os.R_OK | os.X_OK):
            msg = "cannot read the folder (permission denied)"
            raise InputError(msg, source=source)
    elif not stat.S_ISREG(st.st_mode):
        kind = ("a named pipe" if stat.S_ISFIFO(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "a device")
        msg = f"not a regular file ({kind}); give a log file or a ROS 2 bag folder"
        raise InputError(msg, source=source)
    elif st.st_size == 0:
        msg = "file is empty (0 bytes)"
        raise InputError(msg, source=source)
    elif not os.access(p, os.R_OK):
        msg = "cannot read (permission denied)"
        raise InputError(msg, source=source)
    note_input(p)
    return p
