"""Options, parsers and helpers shared by the command modules: the one vocabulary.

Every command spells a shared idea the same way (the README's table):

=========================  ===============================================================
``-o/--output PATH``       the command's main artefact (a log, a table, a folder, a tick log)
``--json PATH|-``          the result as JSON (``-``: stdout, and no text summary)
``--plots DIR``            figures, into this folder
``--report PATH.md``       a Markdown report;  ``--html PATH``: a self-contained HTML one
``--jobs N``               worker processes (default: the CPUs this process may use)
``--option NAME.KEY=VALUE``  a named component's setting (:func:`parse_options`)
``--rig FILE``, ``--map FILE``  the rig and the log mapping
=========================  ===============================================================

Renamed options keep their old spelling for one release through :class:`Command`
(``renamed={"--workers": "--jobs"}``), which rewrites it and prints one line,
``warning: --workers is deprecated; use --jobs``. This module imports only click and the
light :mod:`fricq.rig`; commands import their heavy libraries inside the command body.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import click

from fricq.errors import UsageError, check_choice
from fricq.outputs import (
    OutputError,
    check_output,
    jsonable,
    named_twice,
    prepare_dir,
    write_text,
)
from fricq.rig import Rig, load_rig

__all__ = [
    "Command",
    "check_output_option",
    "deprecated_option",
    "drive_option",
    "html_option",
    "jobs_option",
    "json_option",
    "map_option",
    "output_option",
    "parse_options",
    "parse_value",
    "plots_option",
    "progress_bar",
    "report_option",
    "rig_option",
    "warn_deprecated",
    "write_json",
    "write_text",
]


# --- deprecated spellings -------------------------------------------------------------

def warn_deprecated(old: str, new: str | None, note: str = "") -> None:
    """Print the one-line deprecation warning for `old` on stderr.

    ``warning: --workers is deprecated; use --jobs``; with ``new=None``:
    ``warning: --compare is deprecated and does nothing`` (plus ``note`` in parentheses).
    """
    text = f"use {new}" if new else "it does nothing"
    click.echo(f"warning: {old} is deprecated; {text}" + (f" ({note})" if note else ""),
               err=True)


class Command(click.Command):
    """A click command that still accepts renamed options for one release.

    Parameters
    ----------
    renamed : mapping of str to str or None, optional
        Old spelling -> new spelling, e.g. ``{"--workers": "--jobs", "--fs": "--rate"}``.
        On the command line ``--workers 3`` and ``--workers=3`` become ``--jobs 3`` with
        one warning line on stderr. ``None`` drops a flag that no longer does anything
        (``{"--compare": None}``). Old spellings appear neither in ``--help`` nor in
        ``params``, so they cannot collide with the new option. Arguments after ``--``
        are left alone.
    renamed_notes : mapping of str to str, optional
        An extra hint printed with an old spelling's warning.

    Use it as ``@click.command("compensate", cls=Command, renamed={...})``.
    """

    def __init__(self, *args: Any, renamed: Mapping[str, str | None] | None = None,
                 renamed_notes: Mapping[str, str] | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.renamed: dict[str, str | None] = dict(renamed or {})
        self.renamed_notes: dict[str, str] = dict(renamed_notes or {})

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        """Rewrite old spellings, then parse as click does."""
        return super().parse_args(ctx, self.rewrite(args))

    def rewrite(self, args: Sequence[str]) -> list[str]:
        """`args` with every renamed option replaced (and its warning printed once)."""
        out: list[str] = []
        warned: set[str] = set()
        rest = False
        for arg in args:
            if rest or arg == "--":
                rest = True
                out.append(arg)
                continue
            name, eq, value = arg.partition("=")
            if name not in self.renamed:
                out.append(arg)
                continue
            new = self.renamed[name]
            if name not in warned:
                warn_deprecated(name, new, self.renamed_notes.get(name, ""))
                warned.add(name)
            if new is not None:
                out.append(f"{new}{eq}{value}")
        return out


def deprecated_option(old: str, dest: str, *, use: str, **attrs: Any
                      ) -> Callable[[Any], Any]:
    """A hidden option for an old spelling whose meaning changed (not just its name).

    The command receives its value as `dest` (None when not given) and handles it;
    giving it prints the warning. Example: ``trend --plot FILE`` beside ``--plots DIR``.
    """
    def warn(_ctx: click.Context, _param: click.Parameter, value: Any) -> Any:
        if value is not None and value is not False:
            warn_deprecated(old, use)
        return value

    return click.option(old, dest, hidden=True, default=None, callback=warn, **attrs)


# --- one parser for NAME.KEY=VALUE ------------------------------------------------------

def parse_value(text: str) -> bool | int | float | str:
    """The one value rule of ``--option`` and ``--sweep``.

    ``true``/``false`` (any case) are booleans; a whole number is an int; any other finite
    number Python's ``float`` reads (``0.1``, ``1e-3``) is a float; everything else (``inf``
    and ``nan`` included) stays the string as typed (``delta``).
    """
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    return value if math.isfinite(value) else text


def parse_options(items: Sequence[str], *, names: Collection[str], kind: str = "name",
                  flag: str = "--option", default_name: str | None = None,
                  lists: bool = False) -> dict[str, dict[str, Any]]:
    """Parse ``NAME.KEY=VALUE`` items into ``{NAME: {KEY: value}}``.

    Parameters
    ----------
    items : sequence of str
        The repeated option's values.
    names : collection of str
        The known NAMEs (compensators, methods, ...), checked by
        :func:`~fricq.errors.check_choice`.
    kind : str
        What a NAME is, for the error message (``"compensator"``).
    flag : str
        The option, named in errors (``--option``, ``--sweep``).
    default_name : str, optional
        NAME for a bare ``KEY=VALUE`` (the one component the command runs); it prints a
        deprecation warning, since the full form is the documented one.
    lists : bool
        VALUE is a comma-separated list (``--sweep lugre.k=0.1,0.2``): each entry is parsed
        and the value is a list.

    Raises
    ------
    UsageError
        On a malformed item, an unknown NAME or an empty value.
    """
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, eq, value = item.partition("=")
        name, dot, option = key.partition(".")
        if not dot and eq and default_name is not None and key:
            name, option = default_name, key
            warn_deprecated(f"{flag} {item}", f"{flag} {default_name}.{item}")
        if not (eq and name and option and value.strip()):
            msg = f"expected {kind.upper()}.KEY=VALUE, got {item!r}"
            raise UsageError(msg, key=flag)
        check_choice(kind, name, names, key=flag)
        if lists:
            parts = [v.strip() for v in value.split(",")]
            if not all(parts):
                msg = f"empty value in {item!r}"
                raise UsageError(msg, key=flag)
            out.setdefault(name, {})[option] = [parse_value(v) for v in parts]
        else:
            out.setdefault(name, {})[option] = parse_value(value.strip())
    return out


# --- shared options ---------------------------------------------------------------------

rig_option = click.option(
    # a folder is a file that cannot be processed (exit 2, from the loader), not a bad value
    "--rig", "rig_path", type=click.Path(path_type=Path), default=None,
    help="Rig TOML file (default: the seed's rig).",
)

map_option = click.option(
    "--map", "map_path", type=click.Path(path_type=Path), default=None,
    help="Mapping TOML file (signals, units, options; see docs/ingest.md).",
)

drive_option = click.option(
    "--drive", type=click.Path(path_type=Path), default=None,
    help="Plain axis / rotary joint: the log whose reference x_ref (pid) or command (none) "
    "drives the run, from its initial state.",
)


def load_rig_option(path: Path | None) -> Rig:
    """Load the rig named by ``--rig`` (or the seed rig)."""
    return load_rig(path)


def check_output_option(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    """Check an output path when the command line is parsed, before any work is done
    (missing folder, a directory in the way, a name too long); inputs are checked again
    when the file is written."""
    if value is not None and str(value) != "-":
        twin = named_twice(value)
        if twin is not None:
            msg = f"{value}: refusing to write over an input of this command ({twin})"
            raise OutputError(msg)
        try:
            check_output(value)
        except OutputError as err:
            raise click.BadParameter(err.message, param=param) from None
    return value


def _output_dir(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    if value is not None and named_twice(value) is not None:
        msg = f"{value}: refusing to make a folder over an input of this command"
        raise OutputError(msg)
    if value is not None:
        try:
            prepare_dir(value)  # made now: a bad place is one line before any work
        except OutputError as err:
            raise click.BadParameter(err.message, param=param) from None
    return value


def json_option(what: str = "the result") -> Callable[[Any], Any]:
    """``--json PATH`` (``-``: stdout) into ``json_path``."""
    return click.option(
        "--json", "json_path", type=click.Path(dir_okay=False, allow_dash=True),
        default=None, metavar="PATH|-", callback=check_output_option,
        help=f"Write {what} as JSON ('-': stdout).")


def plots_option(what: str = "the figures") -> Callable[[Any], Any]:
    """``--plots DIR`` into ``plots_dir``."""
    return click.option(
        "--plots", "plots_dir", type=click.Path(file_okay=False, path_type=Path),
        default=None, metavar="DIR", callback=_output_dir,
        help=f"Write {what} into this folder.")


def report_option(what: str = "a Markdown report") -> Callable[[Any], Any]:
    """``--report PATH.md`` into ``report_path``."""
    return click.option(
        "--report", "report_path", type=click.Path(dir_okay=False, path_type=Path),
        default=None, metavar="PATH.md", callback=check_output_option,
        help=f"Write {what}.")


def html_option(what: str = "a self-contained HTML report") -> Callable[[Any], Any]:
    """``--html PATH`` into ``html_path``."""
    return click.option(
        "--html", "html_path", type=click.Path(dir_okay=False, path_type=Path),
        default=None, metavar="PATH", callback=check_output_option,
        help=f"Write {what}.")


def output_option(help_text: str, *, required: bool = False, default: Path | None = None,
                  dir_okay: bool = False, file_okay: bool = True,
                  dest: str = "output") -> Callable[[Any], Any]:
    """``-o/--output PATH``: the command's main artefact, into `dest`."""
    return click.option(
        "-o", "--output", dest,
        type=click.Path(dir_okay=dir_okay, file_okay=file_okay, path_type=Path),
        required=required, default=default, show_default=default is not None,
        callback=_output_dir if dir_okay and not file_okay else check_output_option,
        help=help_text)


def _check_jobs(_ctx: click.Context, _param: click.Parameter, value: int | None) -> int:
    from fricq.parallel import check_jobs, default_jobs

    return default_jobs() if value is None else check_jobs(value)


def jobs_option(what: str = "Worker processes") -> Callable[[Any], Any]:
    """``--jobs N`` into ``jobs`` (default: the CPUs this process may use; >= 1)."""
    return click.option(
        "--jobs", "jobs", type=int, default=None, callback=_check_jobs, metavar="N",
        help=f"{what} (default: one per available CPU; see fricq.parallel).")


# --- output -----------------------------------------------------------------------------

def write_json(data: Any, path: str | Path, *,
               default: Callable[[Any], Any] | None = None,
               inputs: tuple[str | Path, ...] = ()) -> None:
    """Write `data` as indented JSON to `path`, or to stdout when `path` is ``-``.

    `default` converts what JSON cannot hold (``str`` for paths and times); NaN and
    infinities become null (strict JSON). Files go through :func:`fricq.outputs.write_text`:
    atomic, and never over an input of the command (the files it read, plus `inputs`).
    """
    def convert(obj: Any) -> Any:
        # a numpy scalar or array that slipped into a result is written as its value,
        # not refused as an internal error
        import numpy as np

        if isinstance(obj, np.generic | np.ndarray):
            return jsonable(obj.tolist())  # NaN and inf in it: null
        if default is None:
            msg = f"Object of type {type(obj).__name__} is not JSON serializable"
            raise TypeError(msg)
        return default(obj)

    try:
        text = json.dumps(data, indent=2, sort_keys=False, allow_nan=False, default=convert)
    except ValueError:  # NaN or inf somewhere: null in strict JSON
        text = json.dumps(jsonable(data), indent=2, sort_keys=False, allow_nan=False,
                          default=convert)
    if str(path) == "-":
        click.echo(text)
    else:
        write_text(path, text + "\n", inputs=inputs)


@contextmanager
def progress_bar(label: str, *, enabled: bool = True) -> Iterator[Callable[[float], None]]:
    """Yield a ``progress(fraction)`` callback drawing a click progress bar on stderr.

    The bar is drawn at the first progress reported, so that the checks a library call
    makes before its work (files read, rig refused) fail with their one line alone."""
    if not enabled:
        yield lambda _f: None
        return
    with ExitStack() as stack:
        bars: list[Any] = []
        done = [0]

        def update(fraction: float) -> None:
            if not bars:
                bars.append(stack.enter_context(click.progressbar(
                    length=1000, label=label, file=sys.stderr, show_eta=True)))
            step = int(fraction * 1000) - done[0]
            if step > 0:
                bars[0].update(step)
                done[0] += step

        yield update
