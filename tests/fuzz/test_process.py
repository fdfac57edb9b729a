"""Process-level behaviour of every command: SIGTERM exits 130 without a half-written
output, warnings are one line, and text from files cannot drive the terminal."""

from __future__ import annotations

import io
import os
import signal
import threading
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

from fricq.cli import main


def cli_run(*argv: object) -> tuple[int, str, str]:
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out):
        code = main([str(a) for a in argv])
    return code, err.getvalue(), out.getvalue()


def test_sigterm_exits_130_and_leaves_no_half_output(tmp_path: Path) -> None:
    out = tmp_path / "sim.csv"
    timer = threading.Timer(2.0, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    try:
        code, err, _ = cli_run("simulate", "--duration", "3000", "-o", out)
    finally:
        timer.cancel()
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted"
    assert not out.exists() and list(tmp_path.iterdir()) == []  # no half file, no temp
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # restored after the command


def test_an_interrupt_swallowed_by_a_c_callback_still_exits_130(tmp_path: Path,
                                                                 monkeypatch) -> None:
    # numba compiling a kernel on a first run calls back from C: a KeyboardInterrupt
    # raised there is ignored and the compile then fails with a RuntimeError (seen in a
    # fresh-clone CI run of the SIGTERM test above)
    import time

    import fricq.cli.simulate_cmds as cmd

    def interrupted_compile(*_a: object, **_k: object) -> None:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
        except KeyboardInterrupt:
            pass  # what the C callback does with it
        msg = "no compiled object yet for <Library 'simulate_kernel'>"
        raise RuntimeError(msg)

    monkeypatch.setattr(cmd, "simulate_to_file", interrupted_compile)
    code, err, _ = cli_run("simulate", "--duration", "5", "-o", tmp_path / "sim.csv")
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted"
    assert list(tmp_path.iterdir()) == []
    # swallowed where the command then runs on (a garbage-collector callback): it still
    # ends interrupted, and the outputs it would write after the signal are not committed
    real = cmd.simulate_to_file

    def runs_on(*a: object, **k: object) -> object:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
        except KeyboardInterrupt:
            pass
        return real(*a, **k)

    monkeypatch.setattr(cmd, "simulate_to_file", runs_on)
    code, err, _ = cli_run("simulate", "--duration", "5", "-o", tmp_path / "sim.csv")
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted"
    assert list(tmp_path.iterdir()) == []
    # the next command starts without the flag: a real error is reported as such
    def broken(*_a: object, **_k: object) -> None:
        msg = "a bug"
        raise RuntimeError(msg)

    monkeypatch.setattr(cmd, "simulate_to_file", broken)
    code, err, _ = cli_run("simulate", "--duration", "5", "-o", tmp_path / "sim.csv")
    assert code == 2 and "internal error: RuntimeError: a bug" in err


def test_warnings_are_one_line(tmp_path: Path) -> None:
    p = tmp_path / "nan.csv"
    rows = [f"{k * 0.001!r},0.1,{k * 1e-4!r}" for k in range(1000)]
    rows[10] = "0.01,nan,0.001"
    p.write_text("t,i,x\n" + "\n".join(rows) + "\n")
    code, err, _ = cli_run("convert", p, "-o", tmp_path / "out.csv")
    assert code == 0
    warn = [ln for ln in err.splitlines() if "dropped" in ln]
    assert warn == [f"warning: {p}: dropped 1 of 1000 data rows holding NaN/inf"
                    " (the first: data row 11)"]
    assert ".py:" not in err


def test_escape_sequences_from_a_file_do_not_reach_the_terminal(tmp_path: Path) -> None:
    p = tmp_path / "esc\x1b[2J.csv"
    p.write_bytes(b"t,i,\x1b]0;owned\x07x\n0,0,0\n0.001,0,1\n0.002,0,2\n")
    code, err, out = cli_run("inspect", p)
    assert code == 0
    assert "\x1b" not in out and "\x07" not in out
    assert "\\x1b]0;owned\\x07x" in out
    code, err, out = cli_run("convert", p, "--map", tmp_path / "missing\x1b[31m.toml",
                             "-o", tmp_path / "o.csv")
    assert code != 0 and "\x1b" not in err and "\\x1b[31m" in err
