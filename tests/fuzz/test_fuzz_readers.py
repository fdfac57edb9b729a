"""The CI subset of the fuzz campaign (the full run: ``benchmarks/fuzz_readers.py``).

One mutant of every kind of every seed format, plus the hand-made hostile inputs, through
``fricq inspect`` and ``fricq convert`` in process: every run ends in success or in one
``error: <file>: ...`` line with exit code 2 or 3 -- no internal error, no traceback, no
hang, no Python-format warning, and the input unchanged.
"""

from __future__ import annotations

import warnings

import pytest

from .corpus import SEEDS, Tally, make_mutants, run_one, special_inputs


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _check(tally: Tally) -> None:
    bad = {v: n for v, n in tally.counts.items() if v not in ("ok", "named")}
    assert not bad, f"{bad}: " + "; ".join(e for v in bad for e in tally.examples[v][:5])


@pytest.mark.parametrize("seed", SEEDS, ids=lambda s: s.name)
def test_every_mutant_of_a_seed_ends_in_success_or_one_named_error(seed, work, tmp_path):
    tally = Tally()
    rig = work / "unused-rig.toml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for m in make_mutants(seed, work, per_kind=1):
            for command in ("inspect", "convert"):
                tally.add(run_one(m, command, tmp_path / "out.csv", rig, timeout=30.0))
    assert tally.runs >= 12
    _check(tally)


def test_hostile_special_inputs_end_in_one_named_error(work, tmp_path):
    tally = Tally()
    for m in special_inputs(work):
        for command in ("inspect", "convert"):
            tally.add(run_one(m, command, tmp_path / "out.csv", work / "rig.toml",
                              timeout=20.0))
    _check(tally)
    assert tally.per_seed["special"].get("named", 0) >= 6  # pipe, long line, folder
