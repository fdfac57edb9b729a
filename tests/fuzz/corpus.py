"""The fuzz corpus: seed logs from ``fixtures/`` and a deterministic mutator, plus a runner.

Shared by the CI subset (``tests/fuzz/test_fuzz_readers.py``) and the full campaign
(``benchmarks/fuzz_readers.py``). Every mutant is a pure function of (seed, kind, number):
the same ``Random(f"{seed}:{kind}:{k}")`` draws the same edits on every machine.

Mutation kinds (issue 18): truncation, byte flips, zeroed blocks, appended garbage, a
duplicated block, header edits (the text header of CSV and ``.frqlog`` files, the first
bytes of binary ones), and for CSV and ``.frqlog`` semantic edits of the text or JSON
(unbalanced quote, ragged row, a 400-digit number, a stray time stamp, nesting, wrong
types). Bag folders are mutated in their storage file or their ``metadata.yaml``.
"""

from __future__ import annotations

import contextlib
import gzip
import hashlib
import io
import json
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures"
R2 = FIXTURES / "io" / "rosbag2"

TURTLE = {"signals": {"i": "/turtle1/cmd_vel:linear.x", "x": "/turtle1/pose:x",
                      "theta": "/turtle1/pose:theta", "xdot": "/turtle1/pose:linear_velocity"}}
BASIC = {"signals": {"i": "/test_topic:float64_value", "x": "/test_topic:int32_value"}}
EMPS = {"signals": {"t": "t", "i": "vir", "x": "qm"}, "units": {"i": "V"}}
INDUSTRIAL = {"signals": {"t": "date+time", "i": "FV_211", "x": "FT_211"}}


@dataclass(frozen=True, slots=True)
class Seed:
    """One seed log: a format label, how to make it in a work folder, and its mapping."""

    name: str  # format label used in the per-format counts
    make: Callable[[Path], Path]  # writes the seed under a folder, returns its path
    mapping: dict[str, Any] | None
    target: str = ""  # file inside a bag folder that the byte mutations edit


def _copy(rel: str) -> Callable[[Path], Path]:
    def make(folder: Path) -> Path:
        src = FIXTURES / rel
        dst = folder / src.name
        if src.is_dir():
            shutil.copytree(src, dst)
        else:
            shutil.copy2(src, dst)
        return dst
    return make


def _csv_head(rel: str, rows: int, name: str, *, gz: bool) -> Callable[[Path], Path]:
    """The first `rows` lines of a fixture table: mutants stay small and quick to read."""
    def make(folder: Path) -> Path:
        src = FIXTURES / rel
        opener: Any = gzip.open if src.suffix == ".gz" else open
        with opener(src, "rb") as fh:
            head = b"".join(fh.readline() for _ in range(rows + 1))
        dst = folder / name
        dst.write_bytes(gzip.compress(head, mtime=0) if gz else head)
        return dst
    return make


SEEDS: tuple[Seed, ...] = (
    Seed("csv", _csv_head("limit_cycle/seed_rig_40s.csv.gz", 4000, "lc.csv", gz=False), None),
    Seed("csv.gz", _csv_head("limit_cycle/seed_rig_40s.csv.gz", 4000, "lc.csv.gz", gz=True),
         None),
    Seed("csv-datetime", _csv_head("io/industrial/FIC-211_20241121-27.csv", 3000, "fic.csv",
                                   gz=False), INDUSTRIAL),
    Seed("mat", _copy("io/emps/DATA_EMPS.mat"), EMPS),
    Seed("ros1", _copy("io/rosbag1/example.bag"), TURTLE),
    Seed("ros1-bz2", _copy("io/rosbag1/example-bz2.bag"), TURTLE),
    Seed("ros1-lz4", _copy("io/rosbag1/example-lz4.bag"), TURTLE),
    Seed("ros2-db3", _copy("io/rosbag2/rosbag2_tests/resources/sqlite3/cdr_test"), BASIC,
         target="cdr_test_0.db3"),
    Seed("ros2-mcap", _copy("io/rosbag2/rosbag2_tests/resources/mcap/cdr_test"), BASIC,
         target="cdr_test_0.mcap"),
    Seed("mcap", _copy("io/rosbag2/rosbag2_tests/resources/mcap/cdr_test/cdr_test_0.mcap"),
         BASIC),
    Seed("frqlog", _copy("io/frqlog/sim_run.frqlog"), None),
)

BYTE_KINDS = ("truncate", "flip", "zero", "append", "duplicate", "header")
TEXT_KINDS = {"csv": "csv_edit", "csv.gz": "csv_edit", "csv-datetime": "csv_edit",
              "frqlog": "frqlog_edit"}


# -- mutations ------------------------------------------------------------------------

def _truncate(b: bytes, r: random.Random) -> bytes:
    return b[: r.randrange(0, max(1, len(b)))]


def _flip(b: bytes, r: random.Random) -> bytes:
    out = bytearray(b)
    for _ in range(r.choice((1, 2, 4, 16, 64))):
        k = r.randrange(len(out))
        out[k] ^= r.randrange(1, 256)
    return bytes(out)


def _zero(b: bytes, r: random.Random) -> bytes:
    n = r.choice((4, 16, 64, 512, 4096))
    k = r.randrange(len(b))
    return b[:k] + bytes(min(n, len(b) - k)) + b[k + n:]


def _append(b: bytes, r: random.Random) -> bytes:
    return b + r.randbytes(r.choice((1, 7, 128, 4096)))


def _duplicate(b: bytes, r: random.Random) -> bytes:
    n = r.choice((8, 128, 1024, 8192))
    k = r.randrange(len(b))
    at = r.randrange(len(b))
    return b[:at] + b[k:k + n] + b[at:]


def _header(b: bytes, r: random.Random) -> bytes:
    out = bytearray(b)
    span = min(len(out), 256)
    for _ in range(r.choice((1, 3, 8))):
        out[r.randrange(span)] = r.randrange(256)
    return bytes(out)


BYTE_MUTATORS: dict[str, Callable[[bytes, random.Random], bytes]] = {
    "truncate": _truncate, "flip": _flip, "zero": _zero, "append": _append,
    "duplicate": _duplicate, "header": _header,
}


def _csv_edit(text: bytes, r: random.Random) -> bytes:
    """An edit of a CSV's text: the hostile rows and headers of issue 18."""
    lines = text.split(b"\n")
    n = len(lines)
    k = r.randrange(1, max(2, min(n - 1, 200)))
    kind = r.randrange(12)
    if kind == 0:  # unbalanced quote
        lines[k] = b'"' + lines[k]
    elif kind == 1:  # ragged row (an extra field) among the first rows
        lines[k] = lines[k] + b",1.5"
    elif kind == 2:  # a row missing fields
        lines[k] = lines[k].split(b",")[0]
    elif kind == 3:  # a 400-digit integer
        fields = lines[k].split(b",")
        fields[min(1, len(fields) - 1)] = b"9" * 400
        lines[k] = b",".join(fields)
    elif kind == 4:  # a stray time stamp
        fields = lines[k].split(b",")
        fields[0] = b"1e12"
        lines[k] = b",".join(fields)
    elif kind == 5:  # time scaled far down
        out = []
        for line in lines[1:]:
            fields = line.split(b",")
            try:
                fields[0] = repr(float(fields[0]) * 1e-300).encode()
            except ValueError:
                pass
            out.append(b",".join(fields))
        lines[1:] = out
    elif kind == 6:  # header edit: rename, drop or duplicate a column name
        names = lines[0].split(b",")
        j = r.randrange(len(names))
        names[j] = r.choice((b"", names[0], b"\x1b[31mred\x1b[0m", b"t,t", b"#x"))
        lines[0] = b",".join(names)
    elif kind == 7:  # a text value in a numeric column
        fields = lines[k].split(b",")
        fields[r.randrange(len(fields))] = b"abc"
        lines[k] = b",".join(fields)
    elif kind == 8:  # NaN, inf and signs
        fields = lines[k].split(b",")
        fields[r.randrange(len(fields))] = r.choice((b"nan", b"inf", b"-inf", b"1e400", b"--1"))
        lines[k] = b",".join(fields)
    elif kind == 9:  # a different delimiter on some rows
        lines[k] = lines[k].replace(b",", b";")
    elif kind == 10:  # a late comment, a blank, an embedded NUL
        lines[k] = r.choice((b"# note", b"", b"0\x000,1"))
    else:  # duplicate a row (a repeated time stamp)
        lines.insert(k, lines[k])
    return b"\n".join(lines)


def _frqlog_edit(b: bytes, r: random.Random) -> bytes:
    """An edit of a tick log's JSON header or footer, or of its record area."""
    nl = b.index(b"\n") + 1
    header = json.loads(b[:nl])
    kind = r.randrange(10)
    body = b[nl:]
    if kind == 0:
        header["record_size"] = r.choice((0, -128, 1, 127, 10**30, "128", 1.5))
    elif kind == 1:
        header["rig"] = r.choice((5, [1, 2], "rig", None, {"rig": {"m": "x"}}))
    elif kind == 2:  # a column missing from the list (the record size no longer matches)
        del header["columns"][r.randrange(len(header["columns"]))]
    elif kind == 3:  # a column renamed, with the size kept
        header["columns"][r.randrange(len(header["columns"]))]["name"] = r.choice(
            ("flags", "zz", "", "t_sample"))
    elif kind == 4:  # deep nesting
        depth = r.choice((100, 100_000))
        header["config"] = "@@DEEP@@"
        text = json.dumps(header).encode().replace(b'"@@DEEP@@"', b"[" * depth + b"]" * depth)
        return text + b"\n" + body
    elif kind == 5:  # the footer replaced
        at = body.rfind(b"FRQLEND\x00")
        if at >= 0:
            tail = r.choice((b"[1, 2, 3]\n", b"5\n", b"{\"stop_reason\": \n", b"\xff\xfe\n"))
            body = body[:at + 128] + tail
    elif kind == 6:  # a column type changed
        c = header["columns"][r.randrange(len(header["columns"]))]
        c["type"] = r.choice(("O", "S8", "x", "d", "Q", "?", "10d"))
    elif kind == 7:  # the version or the columns' container
        header[r.choice(("frqlog", "columns"))] = r.choice((2, None, "1", {}))
    elif kind == 8:  # a huge command value in one record
        import struct

        rec = 128
        k = r.randrange(max(1, len(body) // rec - 2))
        off = k * rec + 96  # i_cmd: 4+2+2+8*4+4*2+4*4+8*6 = 96 bytes in
        body = body[:off] + struct.pack("<d", r.choice((1e308, -1e308, 5e-324))) + \
            body[off + 8:]
    else:  # header JSON broken
        return b[: nl // 2] + b"\n" + body
    return json.dumps(header).encode() + b"\n" + body


def mutate(data: bytes, kind: str, rnd: random.Random) -> bytes:
    """Apply one mutation `kind` to `data` (deterministic for a given `rnd`)."""
    if kind == "csv_edit":
        if data[:2] == b"\x1f\x8b":
            return gzip.compress(_csv_edit(gzip.decompress(data), rnd), mtime=0)
        return _csv_edit(data, rnd)
    if kind == "frqlog_edit":
        return _frqlog_edit(data, rnd)
    if not data:
        return data
    return BYTE_MUTATORS[kind](data, rnd)


@dataclass(frozen=True, slots=True)
class Mutant:
    """One mutated input: its seed, kind, number, path and mapping file (or None)."""

    seed: str
    kind: str
    number: int
    path: Path
    mapping: Path | None


def kinds_for(seed: Seed) -> tuple[str, ...]:
    """The mutation kinds of a seed: the byte kinds, the text kind, metadata for bags."""
    extra = (TEXT_KINDS[seed.name],) if seed.name in TEXT_KINDS else ()
    meta = ("metadata",) if seed.target else ()
    return (*BYTE_KINDS, *extra, *meta)


def make_mutants(seed: Seed, work: Path, per_kind: int) -> Iterator[Mutant]:
    """Write `per_kind` mutants of every kind of `seed` under `work` (one folder each)."""
    base = work / f"_seed_{seed.name}"
    if not base.exists():
        base.mkdir(parents=True)
        seed.make(base)
    original = next(base.iterdir())
    mapping_file: Path | None = None
    if seed.mapping is not None:
        mapping_file = work / f"_map_{seed.name}.toml"
        mapping_file.write_text(_toml(seed.mapping), encoding="utf-8")
    for kind in kinds_for(seed):
        for k in range(per_kind):
            rnd = random.Random(f"{seed.name}:{kind}:{k}")
            folder = work / f"{seed.name}-{kind}-{k:04d}"
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir()
            if original.is_dir():
                dst = folder / original.name
                shutil.copytree(original, dst)
                victim = dst / ("metadata.yaml" if kind == "metadata" else seed.target)
                mk = "flip" if kind == "metadata" and k % 2 else kind
                if kind == "metadata" and k % 4 == 0:
                    victim.unlink()
                    victim.mkdir()  # metadata.yaml as a directory
                elif kind == "metadata" and k % 4 == 2:
                    victim.write_bytes(_truncate(victim.read_bytes(), rnd))
                else:
                    victim.write_bytes(mutate(victim.read_bytes(), mk if kind != "metadata"
                                              else "flip", rnd))
            else:
                dst = folder / original.name
                dst.write_bytes(mutate(original.read_bytes(), kind, rnd))
            yield Mutant(seed.name, kind, k, dst, mapping_file)


def _toml(mapping: dict[str, Any]) -> str:
    out = []
    for table, values in mapping.items():
        out.append(f"[{table}]")
        out.extend(f"{k} = {json.dumps(v)}" for k, v in values.items())
    return "\n".join(out) + "\n"


def special_inputs(work: Path) -> Iterator[Mutant]:
    """The hand-made hostile inputs of issue 18 that random edits do not reach."""
    folder = work / "special"
    folder.mkdir(exist_ok=True)
    fifo = folder / "pipe.csv"
    if not fifo.exists():
        os.mkfifo(fifo)
    yield Mutant("special", "named-pipe", 0, fifo, None)
    long_line = folder / "long_line.csv"
    long_line.write_bytes(b"t,i,x\n0,0,0\n" + b"1" * 10_000_000 + b"\n2,0,0\n")
    yield Mutant("special", "long-line", 0, long_line, None)
    folder_log = folder / "dir.csv"
    folder_log.mkdir(exist_ok=True)
    yield Mutant("special", "directory", 0, folder_log, None)
    esc = folder / "esc\x1b[2J.csv"
    esc.write_bytes(b"t,i,\x1b[31mx\x07\n0,0,0\n0.001,0,1\n")
    yield Mutant("special", "escape-name", 0, esc, None)


# -- running --------------------------------------------------------------------------

@dataclass(slots=True)
class Outcome:
    """What one command did with one mutant."""

    seed: str
    kind: str
    command: str
    code: int
    stderr: str
    seconds: float
    verdict: str  # ok | named | unnamed | internal | traceback | hang | modified | multiline


@dataclass(slots=True)
class Tally:
    """Counts per verdict, in all and per seed format."""

    runs: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    per_seed: dict[str, dict[str, int]] = field(default_factory=dict)
    examples: dict[str, list[str]] = field(default_factory=dict)
    #: named errors per seed that came from the io dispatch backstop (a third-party
    #: parser's own exception, wrapped), not from the reader naming the problem itself
    backstop: dict[str, int] = field(default_factory=dict)

    def add(self, o: Outcome) -> None:
        self.runs += 1
        if o.verdict == "named" and BACKSTOP_TEXT in o.stderr:
            self.backstop[o.seed] = self.backstop.get(o.seed, 0) + 1
        self.counts[o.verdict] = self.counts.get(o.verdict, 0) + 1
        seed = self.per_seed.setdefault(o.seed, {})
        seed[o.verdict] = seed.get(o.verdict, 0) + 1
        if o.verdict not in ("ok", "named"):
            ex = self.examples.setdefault(o.verdict, [])
            if len(ex) < 40:
                ex.append(f"{o.seed}/{o.kind} {o.command}: {o.stderr.strip()[:300]}")


#: What :func:`fricq.io._guarded` writes when it wraps a parser's own exception.
BACKSTOP_TEXT = "(corrupt or truncated: "
_PY_WARNING = re.compile(r"\.py:\d+: \w*Warning|^\s+warnings\.warn")


class _Hang(Exception):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Hang


def digest(path: Path) -> str:
    """SHA-256 over a file or every file below a folder (names and bytes)."""
    h = hashlib.sha256()
    files = sorted(path.rglob("*")) if path.is_dir() else [path]
    for f in files:
        if f.is_file() and not f.is_fifo():
            h.update(str(f.relative_to(path.parent)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def argv_for(command: str, m: Mutant, out: Path, rig: Path) -> list[str]:
    """The command line of one run (inspect, convert or identify) on mutant `m`."""
    mp = ["--map", str(m.mapping)] if m.mapping is not None else []
    if command == "inspect":
        return ["inspect", str(m.path)]
    if command == "convert":
        return ["convert", str(m.path), *mp, "-o", str(out)]
    return ["identify", str(m.path), *mp, "--rig", str(rig), "--method", "karnopp_ls",
            "--json", str(out.with_suffix(".json"))]


def run_in_process(argv: list[str], timeout: float) -> tuple[int | None, str, str]:
    """Run ``fricq.cli.main(argv)``; (exit code or None on a timeout, stderr, traceback)."""
    from fricq.cli import main

    err, out = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    tb = ""
    code: int | None
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(argv)
    except _Hang:
        code = None
    except BaseException as exc:  # noqa: BLE001 - an escaped exception is a traceback
        import traceback

        code, tb = -1, "".join(traceback.format_exception(exc))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return code, err.getvalue(), tb


def run_subprocess(argv: list[str], timeout: float) -> tuple[int | None, str]:
    """Run the command in a fresh interpreter; None when it had to be killed."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    try:
        p = subprocess.run([sys.executable, "-c", "import sys; from fricq.cli import main;"
                            " sys.exit(main(sys.argv[1:]))", *argv],
                           capture_output=True, timeout=timeout, env=env, text=True,
                           errors="replace", stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return None, ""
    return p.returncode, p.stderr


def judge(m: Mutant, command: str, code: int | None, stderr: str, tb: str,
          modified: bool, seconds: float) -> Outcome:
    """Classify a run: the verdicts of the issue's target row."""
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    if modified:
        verdict = "modified"
    elif code is None:
        verdict = "hang"
    elif tb or "Traceback (most recent call last)" in stderr:
        verdict = "traceback"
    elif any("internal error" in ln for ln in lines):
        verdict = "internal"
    elif any(_PY_WARNING.search(ln) for ln in lines) or (code != 0 and any(
            not ln.startswith(("error: ", "warning: ")) for ln in lines)):
        verdict = "multiline"  # a Python-format warning, or an error not on one line
    elif code == 0:
        verdict = "ok"
    else:
        errors = [ln for ln in lines if ln.startswith("error: ")]
        names = {m.path.name, str(m.path), m.path.parent.name}
        if m.mapping is not None:
            names |= {m.mapping.name}
        named = len(errors) == 1 and any(n in errors[0] for n in names if n)
        verdict = "named" if named else "unnamed"
    return Outcome(m.seed, m.kind, command, -99 if code is None else code,
                   (tb or stderr)[-600:], seconds, verdict)


def run_one(m: Mutant, command: str, out: Path, rig: Path, timeout: float) -> Outcome:
    """Run `command` on `m` in process (a subprocess confirms a timeout); judge it."""
    before = digest(m.path) if m.path.exists() else ""
    argv = argv_for(command, m, out, rig)
    t0 = time.perf_counter()
    code, stderr, tb = run_in_process(argv, timeout)
    if code is None:  # confirm in a fresh process, which can be killed
        code, stderr = run_subprocess(argv, timeout)
    seconds = time.perf_counter() - t0
    modified = before != (digest(m.path) if m.path.exists() else "")
    for p in (out, out.with_suffix(".json")):
        if p.is_file():
            p.unlink()
    return judge(m, command, code, stderr, tb, modified, seconds)


def peak_rss_mb() -> float:
    """High-water resident set of this process [MB] (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
