"""Run ``identify`` over many logs: parallel, cached by content, one bad log never stops it."""

from __future__ import annotations

import functools
import hashlib
import json
import re
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from fricq import __version__
from fricq.batch.gates import Gate, GateError
from fricq.errors import ExitCode, FricqError, UsageError
from fricq.parallel import imap_jobs, limit_threads

__all__ = ["BatchReport", "Job", "flatten", "flatten_units", "job_key", "run_batch"]

_NAME_TIME = re.compile(
    r"(\d{4})[-_]?(\d{2})[-_]?(\d{2})(?:[T_-]?(\d{2})[:\-]?(\d{2})[:\-]?(\d{2}))?")


@dataclass(frozen=True, slots=True)
class Job:
    """One log to process and everything that decides its result (picklable)."""

    log: str
    rig_text: str
    map_path: str | None
    methods: tuple[str, ...]
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    figures_dir: str | None = None  # not part of the cache key: only where figures go
    diagnose: bool = False


def _digest_path(h: Any, path: Path) -> None:
    if path.is_dir():
        for sub in sorted(p for p in path.rglob("*") if p.is_file()):
            h.update(str(sub.relative_to(path)).encode())
            _digest_path(h, sub)
        return
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)


@functools.cache
def _code_digest() -> str:
    """Hash of fricq's own source: a cached row is only as good as the code that made it
    (the version string alone stays the same across changes of a development install)."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def job_key(job: Job) -> str:
    """Content hash of log + rig + map + methods/options + fricq version and source."""
    h = hashlib.sha256()
    _digest_path(h, Path(job.log))
    h.update(job.rig_text.encode())
    if job.map_path is not None:
        h.update(Path(job.map_path).read_bytes())
    h.update(json.dumps([job.methods, job.options, job.diagnose], sort_keys=True,
                        default=str).encode())
    h.update(__version__.encode())
    h.update(_code_digest().encode())
    return h.hexdigest()


def flatten(report: dict[str, Any]) -> dict[str, Any]:
    """One flat row from an identify report: ``method.param``, ``method.param.lo/.hi``,
    ``method.status``, ``model.param``, and ``model.warnings`` (the model's warnings joined
    by ``; ``) where it has any."""
    row: dict[str, Any] = {}
    for name, res in report["methods"].items():
        row[f"{name}.status"] = res["status"]
        row[f"{name}.reason"] = res["reason"]
        for key, value in res.items():
            if isinstance(value, int | float) and not isinstance(value, bool):
                row[f"{name}.{key}"] = float(value)
        for key, (lo, hi) in res.get("ci", {}).items():
            row[f"{name}.{key}.lo"], row[f"{name}.{key}.hi"] = float(lo), float(hi)
    for key, value in report.get("model", {}).items():
        if isinstance(value, float):
            row[f"model.{key}"] = value
    # what identify says about its answer as a whole (a negative magnitude, ...): a CI job
    # reading only the numbers would take the answer as good
    warnings = report.get("model", {}).get("warnings", [])
    if warnings:
        row["model.warnings"] = "; ".join(warnings)
    return row


def flatten_units(report: dict[str, Any]) -> dict[str, str]:
    """Unit of each column :func:`flatten` makes from `report`, as the report names it:
    a method's ``units``, a model parameter's ``unit``; ``.lo``/``.hi`` share their
    parameter's. Every ``model.PARAM`` is named, determined on this log or not (another
    log's may be); columns without a unit (statuses, reasons, counts) are left out."""
    model = {f"model.{key}": par["unit"]
             for key, par in report.get("model", {}).get("parameters", {}).items()
             if par.get("unit")}
    named = dict(model)
    for name, res in report["methods"].items():
        named |= {f"{name}.{key}": u for key, u in res.get("units", {}).items() if u}
    out = {}
    for col in flatten(report):
        base = col[:-3] if col.endswith((".lo", ".hi")) else col
        if base in named:
            out[col] = named[base]
    return model | out


def _log_time(path: Path, t0: float | None) -> tuple[str, str]:
    """When the log was recorded: from its content (absolute stamps), its name, or mtime."""
    if t0 is not None and t0 > 1e8:  # an epoch stamp, not a run-relative time
        return datetime.fromtimestamp(t0, UTC).isoformat(), "content"
    m = _NAME_TIME.search(path.name)
    if m:
        y, mo, d, hh, mm, ss = (int(g) if g else 0 for g in m.groups())
        try:
            return datetime(y, mo, d, hh, mm, ss, tzinfo=UTC).isoformat(), "name"
        except ValueError:
            pass
    return datetime.fromtimestamp(path.stat().st_mtime, UTC).isoformat(), "mtime"


def process(job: Job) -> dict[str, Any]:
    """Identify one log into a flat row; a bad log gives ``status = failed`` and its reason.

    A processed row also holds ``units`` (:func:`flatten_units`), which :func:`run_batch`
    takes out into :attr:`BatchReport.units`."""
    import tomllib

    from fricq.identify import identify
    from fricq.io import read_log
    from fricq.rig import rig_from_dict

    t_start = time.perf_counter()
    row: dict[str, Any] = {"log": job.log}
    try:
        rig = rig_from_dict(tomllib.loads(job.rig_text), source="rig")
        rec = read_log(job.log, job.map_path)
        report = identify(rec, rig, methods=job.methods, options=job.options)
        when, source = _log_time(Path(job.log), float(rec.t[0]))
        row |= {"status": "ok", "error": "", "time": when, "time_source": source}
        data = report.to_dict()
        row |= flatten(data)
        row["units"] = flatten_units(data)
        if job.diagnose:
            row |= _diagnose_row(rec, rig, report.model)
        if job.figures_dir is not None:
            from fricq.outputs import prepare_dir
            from fricq.report.identify_plots import plot_identify

            # OUTPUT/figures is the library's own folder: made here, one level at a time
            folder = prepare_dir(job.figures_dir) / hashlib.sha1(job.log.encode()).hexdigest()[:8]
            row["figures"] = [str(p) for p in plot_identify(report, rig.mechanics.beta, folder)]
    except FricqError as err:
        row |= {"status": "failed", "error": str(err)}
    except Exception as err:  # a bug on one log must not stop the batch
        row |= {"status": "failed", "error": f"internal error: {type(err).__name__}: {err}"}
    row["seconds"] = time.perf_counter() - t_start
    return row


def _diagnose_row(rec: Any, rig: Any, model: Any) -> dict[str, Any]:
    """``diagnose.verdict`` and ``diagnose.findings`` (effect names, by importance), or
    the reason diagnosis could not run on this log (the identify row stays valid)."""
    from fricq.diagnose import diagnose

    try:
        res = diagnose(rec, rig, model=model).to_dict()
    except FricqError as err:
        return {"diagnose.verdict": "failed", "diagnose.reason": str(err)}
    return {"diagnose.verdict": res["verdict"],
            "diagnose.findings": ",".join(f["effect"] for f in res["findings"])}


@dataclass(frozen=True, slots=True)
class GateResult:
    """One gate on one log: failed, passed, or could not be evaluated (``error``)."""

    log: str
    gate: str
    failed: bool
    error: str = ""


@dataclass(frozen=True, slots=True)
class BatchReport:
    """All rows, the gate verdicts and the counts behind the exit code.

    `units` names the unit of every numeric column that has one (``karnopp_ls.Fc_pos``:
    ``N`` on a cart, ``N m`` on a rotary joint; ``seconds``: ``s``), one map per batch
    (:func:`run_batch`)."""

    rows: list[dict[str, Any]]
    gates: list[GateResult]
    cached: int
    seconds: float
    units: dict[str, str] = field(default_factory=dict)

    @property
    def n_failed_logs(self) -> int:
        """Logs that could not be processed."""
        return sum(r["status"] != "ok" for r in self.rows)

    @property
    def n_failed_gates(self) -> int:
        """Gate checks that failed or could not be evaluated."""
        return sum(g.failed or bool(g.error) for g in self.gates)

    @property
    def exit_code(self) -> ExitCode:
        """2 if a log could not be processed, else 1 if a gate failed, else 0."""
        if self.n_failed_logs:
            return ExitCode.INPUT_FAILED
        if self.n_failed_gates:
            return ExitCode.GATE_FAILED
        return ExitCode.OK

    def to_dict(self) -> dict[str, Any]:
        """JSON form: rows, the column units, gates, counts."""
        return {"fricq_version": __version__, "rows": self.rows,
                "units": dict(sorted(self.units.items())),
                "gates": [{"log": g.log, "gate": g.gate, "failed": g.failed, "error": g.error}
                          for g in self.gates],
                "n_logs": len(self.rows), "n_failed_logs": self.n_failed_logs,
                "n_failed_gates": self.n_failed_gates, "cached": self.cached,
                "seconds": self.seconds, "exit_code": int(self.exit_code)}


def _evaluate(rows: Iterable[dict[str, Any]], gates: Sequence[Gate]) -> list[GateResult]:
    out = []
    for row in rows:
        if row["status"] != "ok":
            continue
        for gate in gates:
            try:
                out.append(GateResult(row["log"], gate.text, gate.fails(row)))
            except GateError as err:
                out.append(GateResult(row["log"], gate.text, True, str(err)))
    return out


def run_batch(
    jobs: Sequence[Job],
    *,
    gates: Sequence[Gate] = (),
    n_jobs: int = 1,
    cache_dir: Path | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BatchReport:
    """Process every job, from the cache where its key is known, in parallel.

    Parameters
    ----------
    jobs : sequence of Job
        One per log.
    gates : sequence of Gate
        ``--fail-if`` expressions, evaluated on every processed log.
    n_jobs : int
        Local worker processes (1: in this process; ``--jobs``, see :mod:`fricq.parallel`).
    cache_dir : Path, optional
        Where results are kept by content hash; a re-run skips unchanged logs.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a Dask distributed scheduler (extra ``dask``).
    progress : callable, optional
        Called with ``(done, total)`` as logs finish.
    """
    t0 = time.perf_counter()
    rows: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, Job, str]] = []
    cached = 0
    for k, job in enumerate(jobs):
        try:
            key = job_key(job)
        except OSError as err:
            rows[k] = {"log": job.log, "status": "failed",
                       "error": f"{job.log}: cannot read ({err.strerror})", "seconds": 0.0}
            continue
        hit = cache_dir / f"{key}.json" if cache_dir is not None else None
        entry = json.loads(hit.read_text()) if hit is not None and hit.exists() else None
        if entry is not None and "units" in entry:  # an entry from before units: recompute
            rows[k] = entry
            cached += 1
        else:
            todo.append((k, job, key))
    done = len(rows)
    if progress:
        progress(done, len(jobs))
    keys = {k: key for k, _, key in todo}
    for k, row in _execute(todo, n_jobs, scheduler):
        rows[k] = row
        key = keys[k]
        if cache_dir is not None and row["status"] == "ok":
            cache_dir.mkdir(parents=True, exist_ok=True)
            (cache_dir / f"{key}.json").write_text(json.dumps(row))
        done += 1
        if progress:
            progress(done, len(jobs))
    ordered, units = _one_unit_per_column([rows[k] for k in range(len(jobs))])
    return BatchReport(rows=ordered, gates=_evaluate(ordered, gates), cached=cached,
                       seconds=time.perf_counter() - t0, units=units)


def _one_unit_per_column(rows: list[dict[str, Any]]
                         ) -> tuple[list[dict[str, Any]], dict[str, str]]:
    """The rows without their ``units``, and the batch's column -> unit map.

    A column has one unit per batch: gates and trends compare its numbers across logs,
    and N against N m means nothing. The first log (in job order) fixes a column's unit;
    a later log that states it in another (rigs of different kinds in one batch) is not
    processed, with the reason, so the rest of the batch still stands."""
    units = {"seconds": "s"}
    out = []
    for row in rows:
        own = row.pop("units", {})
        clash = sorted(c for c, u in own.items() if units.get(c, u) != u)
        if clash:
            c = clash[0]
            out.append({"log": row["log"], "status": "failed", "seconds": row["seconds"],
                        "error": f"{row['log']}: {c} is in {own[c]}, the batch's earlier "
                        f"logs' in {units[c]} ({len(clash)} columns differ): logs of rigs "
                        "of different kinds need separate batches"})
            continue
        units |= own
        out.append(row)
    return out, units


def _process_one_thread(job: Job) -> dict[str, Any]:
    """:func:`process` with one BLAS and one numba thread (a Dask worker's share)."""
    with limit_threads(blas=1, numba_threads=1):
        return process(job)


def _execute(todo: list[tuple[int, Job, str]], n_jobs: int, scheduler: str | None
             ) -> Iterable[tuple[int, dict[str, Any]]]:
    if not todo:
        return
    if scheduler is not None:
        yield from _execute_dask(todo, scheduler)
        return
    if n_jobs <= 1 or len(todo) == 1:
        # one log's arrays are small: OpenBLAS's own threads cost more than they give
        # (see fricq.parallel for the measurement); numba keeps every core
        with limit_threads(blas=1):
            for k, job, _ in todo:
                yield k, process(job)
        return
    for pos, row in imap_jobs(process, [job for _, job, _ in todo], jobs=n_jobs):
        yield todo[pos][0], row


def _execute_dask(todo: list[tuple[int, Job, str]], scheduler: str
                  ) -> Iterable[tuple[int, dict[str, Any]]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError as err:
        msg = "needs Dask, which is not installed: pip install 'fricq[dask]'"
        raise UsageError(msg, key="--scheduler") from err
    try:
        client = Client(scheduler, timeout=10)
    except OSError as err:
        msg_0 = f"cannot reach the Dask scheduler at {scheduler} ({err})"
        raise FricqError(msg_0) from err
    with client:
        futures = {client.submit(_process_one_thread, job, pure=False): k
                   for k, job, _ in todo}
        for fut in dask_completed(list(futures)):
            yield futures[fut], fut.result()
