"""Safe outputs: never over an input, atomic, one-line errors; terminal-safe text.

Every file a command writes goes through :func:`write_text`, :func:`write_bytes` or
:func:`atomic_path`:

* a target that *is* one of the command's inputs (the same file, compared with
  :func:`os.path.samefile` semantics, i.e. device and inode, so hard links and symbolic
  links count) is refused before anything is written;
* the data go to a temporary file in the target's folder, renamed into place when complete,
  so a failed or interrupted write leaves the old file (or nothing) and never half a file;
* a missing folder, a directory in the way, an unwritable place, a name too long or a full
  disk is one :class:`OutputError` line naming the path.

Inputs are the files passed as ``inputs=`` plus, inside :func:`protect_inputs` (the CLI
enters it for each command with its command line), the files the command read: the readers
call :func:`note_input`, and an audit hook (:func:`sys.addaudithook`) notes every read of a
file named on the command line (rig, model and mapping files) and refuses any ``open`` for
writing or rename onto a noted input, whichever library does it. Files not named on the
command line (caches a library reads and rewrites, its own modules) are left alone.
An output named on the command line that is the same file as another argument is refused
before the command starts (:func:`named_twice`).
"""

from __future__ import annotations

import errno
import math
import os
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from fricq.errors import ExitCode, FricqError

__all__ = [
    "OutputError",
    "atomic_path",
    "request_stop",
    "stop_requested",
    "check_output",
    "escape_control",
    "jsonable",
    "named_twice",
    "note_input",
    "prepare_dir",
    "protect_inputs",
    "short_path",
    "write_bytes",
    "write_text",
]

PathLike = str | os.PathLike[str]


def jsonable(obj: Any) -> Any:
    """`obj` with NaN and inf floats replaced by None (strict JSON), recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    return obj

#: (st_dev, st_ino) -> path of every input noted while protection is on.
_INPUTS: dict[tuple[int, int], str] = {}
#: (st_dev, st_ino) -> the command-line arguments naming that file.
_ARGV: dict[tuple[int, int], list[str]] = {}
_STATE = {"active": 0, "hooked": False, "busy": False}
_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_TRUNC | os.O_APPEND


class OutputError(FricqError, OSError):
    """An output cannot be written where asked (exit 3: a bad path given), or the write
    failed (exit 2: full disk, I/O error)."""

    exit_code = ExitCode.USAGE

    def __init__(self, message: str, *, source: str | None = None,
                 exit_code: ExitCode = ExitCode.USAGE) -> None:
        super().__init__(message, source=None if source is None else short_path(source))
        self.exit_code = exit_code


def short_path(text: str, limit: int = 160) -> str:
    """`text` cut in the middle when longer than `limit` characters (for one-line errors)."""
    if len(text) <= limit:
        return text
    half = limit // 2
    return f"{text[:half]}...{text[-half:]} ({len(text)} characters)"


def _key(path: PathLike) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return (st.st_dev, st.st_ino) if stat.S_ISREG(st.st_mode) else None


def note_input(path: PathLike) -> None:
    """Record `path` (a regular file; folders: every file below) as an input of the
    running command. Does nothing outside :func:`protect_inputs`."""
    if not _STATE["active"]:
        return
    p = Path(path)
    if p.is_dir():
        for f in p.rglob("*"):
            if (k := _key(f)) is not None:
                _INPUTS[k] = str(f)
    elif (k := _key(p)) is not None:
        _INPUTS[k] = str(p)


def _input_at(path: PathLike, inputs: Iterable[PathLike]) -> str | None:
    """The input that `path` is (same device and inode), or None."""
    k = _key(path)
    if k is None:
        return None
    if k in _INPUTS:
        return _INPUTS[k]
    for q in inputs:
        if _key(q) == k:
            return str(q)
    return None


def _audit(event: str, args: tuple[Any, ...]) -> None:
    """Note reads and refuse writes onto noted inputs (see the module docstring)."""
    if event not in ("open", "os.rename", "os.truncate") or not _STATE["active"]:
        return
    if _STATE["busy"]:
        return  # our own os.stat below raises no "open" event, but stay re-entrancy safe
    _STATE["busy"] = True
    try:
        if event == "open":
            path, mode, flags = args
            if isinstance(path, int) or path is None:
                return
            writing = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
                mode is None and isinstance(flags, int) and flags & _WRITE_FLAGS)
            if not writing:
                if _ARGV and (k := _key(path)) is not None and k in _ARGV:
                    _INPUTS.setdefault(k, os.fsdecode(path))
                return
            target = path
        else:
            target = args[1] if event == "os.rename" else args[0]
            if isinstance(target, int):
                return
        hit = _input_at(target, ())
        if hit is not None:
            raise OutputError(_over_input_msg(hit), source=os.fsdecode(target))
    finally:
        _STATE["busy"] = False


@contextmanager
def protect_inputs(argv: Sequence[str] = ()) -> Iterator[None]:
    """Within the block, the files read that `argv` names (and those given to
    :func:`note_input`) are inputs, and no write may replace one.

    Re-entrant (an inner block adds its `argv`); everything noted is forgotten when the
    outermost block ends.
    """
    if not _STATE["hooked"]:
        sys.addaudithook(_audit)  # cannot be removed; inert outside this block
        _STATE["hooked"] = True
    _STATE["active"] += 1
    for token in argv:
        for part in _path_parts(token):
            if (k := _key(part)) is not None:
                _ARGV.setdefault(k, []).append(part)
    try:
        yield
    finally:
        _STATE["active"] -= 1
        if not _STATE["active"]:
            _INPUTS.clear()
            _ARGV.clear()


def _path_parts(token: str) -> list[str]:
    """The file names an argument may hold: itself, after ``--opt=``, comma-separated."""
    parts = [token]
    if token.startswith("--") and "=" in token:
        parts.append(token.partition("=")[2])
    parts.extend(p for t in list(parts) if "," in t for p in t.split(","))
    return [p for p in parts if p and len(p) < 4096]


def named_twice(path: PathLike) -> str | None:
    """Another command-line argument naming the same file as `path` (an input given as an
    output too, maybe through a link), or None."""
    k = _key(path)
    if k is None or k not in _ARGV:
        return None
    others = [a for a in _ARGV[k] if a != os.fsdecode(path)]
    if others:
        return others[0]
    return _ARGV[k][0] if len(_ARGV[k]) > 1 else None


def _over_input_msg(input_path: str) -> str:
    return f"refusing to write over an input of this command ({input_path})"


def _os_message(err: OSError, where: Path) -> tuple[str, ExitCode]:
    code = err.errno
    if code in (errno.ENOSPC, errno.EDQUOT):
        return "cannot write: no space left on the device", ExitCode.INPUT_FAILED
    if code == errno.ENAMETOOLONG:
        return "cannot write: the file name is too long", ExitCode.USAGE
    if code in (errno.EACCES, errno.EPERM, errno.EROFS):
        return f"cannot write in {where.parent or Path('.')}: permission denied", ExitCode.USAGE
    if code == errno.ENOENT:
        if where.parent.is_dir():
            return f"cannot create a file in {where.parent}", ExitCode.USAGE
        return f"cannot write: folder {where.parent} does not exist", ExitCode.USAGE
    if code == errno.ENOTDIR:
        return f"cannot write: a part of {where.parent} is not a folder", ExitCode.USAGE
    if code == errno.EISDIR:
        return "cannot write: a directory is in the way", ExitCode.USAGE
    return f"cannot write ({err.strerror or err})", ExitCode.INPUT_FAILED


def check_output(path: PathLike, *, inputs: Iterable[PathLike] = ()) -> Path:
    """Check that `path` can be (re)written as a file; return it as a Path.

    Raises
    ------
    OutputError
        The path is an input (same file), a directory, in a missing folder or a
        non-folder, or its name is too long.
    """
    p = Path(path)
    source = str(p)
    hit = _input_at(p, inputs)
    if hit is not None:
        raise OutputError(_over_input_msg(hit), source=source)
    if len(os.fsencode(p.name)) > 255:
        msg = "cannot write: the file name is too long"
        raise OutputError(msg, source=source)
    if p.is_dir():
        msg = "cannot write: a directory is in the way"
        raise OutputError(msg, source=source)
    parent = p.parent
    if not parent.exists():
        msg = f"cannot write: folder {parent} does not exist"
        raise OutputError(msg, source=source)
    if not parent.is_dir():
        msg = f"cannot write: {parent} is not a folder"
        raise OutputError(msg, source=source)
    return p


def _special(p: Path) -> bool:
    """True for an existing non-regular file (a device such as /dev/stdout, a pipe)."""
    try:
        mode = p.stat().st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


#: True once the process was asked to stop (SIGTERM, Ctrl-C: :func:`request_stop`).
_STOP: list[bool] = [False]


def request_stop(stop: bool = True) -> None:
    """Mark the process as stopping (`stop`), or not: from then on no output is committed.

    The command line calls this from its SIGTERM / Ctrl-C handler before it raises
    ``KeyboardInterrupt``. That exception can be swallowed where the signal happens to land
    (a C callback while numba compiles, a garbage-collector callback) and the command would
    then run on and write its outputs; :func:`atomic_path` raises ``KeyboardInterrupt``
    instead of committing, so an interrupted command leaves no new output either way.
    """
    _STOP[0] = stop


def stop_requested() -> bool:
    """True when :func:`request_stop` marked the process as stopping."""
    return _STOP[0]


@contextmanager
def atomic_path(path: PathLike, *, inputs: Iterable[PathLike] = ()) -> Iterator[Path]:
    """Yield a temporary path next to `path`; when the block ends cleanly it replaces `path`.

    For libraries that want a path to write to (pandas, pyarrow, matplotlib). Devices and
    pipes (``/dev/stdout``) are yielded as they are: they cannot be renamed over.

    Raises
    ------
    OutputError
        See :func:`check_output`; and for a failed write (full disk, permissions).
    """
    p = check_output(path, inputs=inputs)
    source = str(p)
    if _special(p):
        try:
            yield p
        except OSError as err:
            msg, code = _os_message(err, p)
            raise OutputError(msg, source=source, exit_code=code) from err
        return
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name[:200]}.", suffix=".part",
                                        dir=p.parent)
    except OSError as err:
        msg, code = _os_message(err, p)
        raise OutputError(msg, source=source, exit_code=code) from err
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if stop_requested():  # asked to stop, and the KeyboardInterrupt for it was swallowed
            raise KeyboardInterrupt
        _keep_mode(p, tmp)
        os.replace(tmp, p)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        if isinstance(err, OutputError):
            raise
        msg, code = _os_message(err, p)
        raise OutputError(msg, source=source, exit_code=code) from err
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _keep_mode(target: Path, tmp: Path) -> None:
    """Give the new file the old one's permissions (or the umask default, as open() would)."""
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.chmod(tmp, mode)


def write_bytes(path: PathLike, data: bytes, *, inputs: Iterable[PathLike] = ()) -> None:
    """Write `data` to `path` atomically, never over an input (see :func:`atomic_path`)."""
    with atomic_path(path, inputs=inputs) as tmp:
        if tmp == Path(path) and _special(tmp):
            with open(tmp, "ab") as fh:  # a device: no truncation, no rename
                fh.write(data)
        else:
            tmp.write_bytes(data)


def write_text(path: PathLike, text: str, *, inputs: Iterable[PathLike] = ()) -> None:
    """Write `text` (UTF-8) to `path` atomically, never over an input."""
    write_bytes(path, text.encode("utf-8"), inputs=inputs)


def prepare_dir(path: PathLike, *, inputs: Iterable[PathLike] = ()) -> Path:
    """Make sure folder `path` exists (its parent must); return it.

    Raises
    ------
    OutputError
        A file (maybe an input) is in the way, the parent is missing, or no permission.
    """
    p = Path(path)
    source = str(p)
    if p.exists() and not p.is_dir():
        hit = _input_at(p, inputs)
        detail = f"it is an input of this command ({hit})" if hit else "a file is in the way"
        msg = f"cannot make the folder: {detail}"
        raise OutputError(msg, source=source)
    if not p.exists():
        if not p.parent.is_dir():
            msg = f"cannot make the folder: {p.parent} does not exist"
            raise OutputError(msg,
                              source=source)
        try:
            p.mkdir()
        except FileExistsError:
            pass
        except OSError as err:
            msg, code = _os_message(err, p)
            raise OutputError(msg, source=source, exit_code=code) from err
    if not os.access(p, os.W_OK | os.X_OK):
        msg_0 = "cannot write in this folder: permission denied"
        raise OutputError(msg_0, source=source)
    return p


_CONTROL = {c: f"\\x{c:02x}" for c in (*range(0x00, 0x20), 0x7F, *range(0x80, 0xA0))}
_CONTROL.update({0x09: "\\t", 0x0A: "\\n", 0x0D: "\\r", 0x1B: "\\x1b"})


def escape_control(text: str, *, keep: str = "") -> str:
    """`text` with control characters (C0, DEL, C1: terminal escape sequences, carriage
    returns, bells) written as ``\\xNN`` escapes, so text from a file cannot drive the
    terminal. Characters in `keep` (e.g. ``"\\n"`` for multi-line output) stay."""
    table = {k: v for k, v in _CONTROL.items() if chr(k) not in keep}
    return text.translate(table)
