"""The command line as a test calls it: ``fricq.cli.main`` on string arguments."""

from fricq.cli import main


def run_cli(capsys, *args) -> tuple[int, str, str]:
    """``fricq ARGS...`` in process: the exit code, stdout and stderr (`capsys` reads
    them)."""
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err
