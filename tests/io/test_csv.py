"""CSV/TSV ingest: layout detection, compression, ordering, NaN rows, real historian files."""

from __future__ import annotations

import bz2
import gzip
import lzma
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fricq.errors import DataWarning, InputError
from fricq.io import inspect_log, parse_mapping, read_log, write_csv

from .conftest import digest, synthetic

ROWS = "0.000,0.5,0.010,0.1\n0.001,0.5,0.011,0.1\n0.002,-0.5,0.012,0.2\n0.003,-0.5,0.013,0.2\n"


def _write(tmp_path: Path, name: str, text: str, opener=open) -> Path:
    p = tmp_path / name
    with opener(p, "wb") as fh:
        fh.write(text.encode("utf-8"))
    return p


def _check(rec) -> None:
    np.testing.assert_allclose(rec.t, [0, 0.001, 0.002, 0.003])
    np.testing.assert_allclose(rec.x, [0.010, 0.011, 0.012, 0.013])
    np.testing.assert_allclose(rec.i, [0.5, 0.5, -0.5, -0.5])


@pytest.mark.parametrize("sep", [",", ";", "\t", " ", "   "])
def test_csv_reader_detects_the_delimiter(tmp_path: Path, sep: str) -> None:
    text = sep.join("t i x theta".split()) + "\n" + ROWS.replace(",", sep)
    _check(read_log(_write(tmp_path, "run.csv", text)))


@pytest.mark.parametrize(
    ("suffix", "opener"), [(".gz", gzip.open), (".bz2", bz2.open), (".xz", lzma.open)]
)
def test_csv_reader_reads_compressed_files(tmp_path: Path, suffix: str, opener) -> None:
    _check(read_log(_write(tmp_path, "run.csv" + suffix, "t,i,x,theta\n" + ROWS, opener)))


def test_csv_reader_skips_bom_and_comment_lines_anywhere(tmp_path: Path) -> None:
    lines = ROWS.splitlines()
    text = (
        "\ufeff# rig 3\n\n# units SI\nt,i,x,theta\n"
        + lines[0]
        + "\n# pause\n"
        + "\n".join(lines[1:])
        + "\n"
    )
    rec = read_log(_write(tmp_path, "run.csv", text))
    _check(rec)
    assert "UTF-8 byte-order mark skipped" in rec.meta["notes"]


def test_csv_reader_without_header_names_columns_by_position(tmp_path: Path) -> None:
    p = _write(tmp_path, "run.txt", ROWS)
    with pytest.raises(InputError, match=r"column 't' missing \(found: 0, 1, 2, 3\)"):
        read_log(p)
    _check(read_log(p, parse_mapping({"signals": {"t": "0", "i": "1", "x": "2", "theta": "3"}})))


def test_csv_reader_reverses_newest_first_rows_and_says_so(tmp_path: Path) -> None:
    rows = ROWS.splitlines()[::-1]
    rec = read_log(_write(tmp_path, "run.csv", "t,i,x,theta\n" + "\n".join(rows) + "\n"))
    _check(rec)
    assert any("newest first" in n for n in rec.meta["notes"])


def test_csv_reader_raises_on_duplicate_timestamps(tmp_path: Path) -> None:
    text = "t,i,x\n0,1,1\n1,1,1\n1,1,1\n2,1,1\n"
    with pytest.raises(InputError, match=r"duplicate time stamp at data row 3 \(t = 1 s"):
        read_log(_write(tmp_path, "run.csv", text))


def test_csv_reader_raises_on_unsorted_timestamps(tmp_path: Path) -> None:
    text = "t,i,x\n0,1,1\n2,1,1\n1,1,1\n3,1,1\n"
    with pytest.raises(InputError, match=r"decreasing time stamp at data row 3"):
        read_log(_write(tmp_path, "run.csv", text))


def test_csv_reader_drops_and_counts_nonfinite_rows(tmp_path: Path) -> None:
    body = "".join(f"{k * 0.001},{1.0},{k * 0.1}\n" for k in range(100))
    body = body.replace("0.005,1.0,0.5", "0.005,nan,0.5").replace("0.007,1.0", "0.007,inf")
    with pytest.warns(DataWarning, match="dropped 2 of 100 data rows"):
        rec = read_log(_write(tmp_path, "run.csv", "t,i,x\n" + body))
    assert rec.n_samples == 98 and rec.meta["dropped_nonfinite"] == 2
    assert np.all(np.isfinite(rec.i))


def test_csv_reader_refuses_too_many_nonfinite_rows(tmp_path: Path) -> None:
    body = "".join(f"{k},{'nan' if k % 10 == 0 else 1},{k}\n" for k in range(100))
    p = _write(tmp_path, "run.csv", "t,i,x\n" + body)
    with pytest.raises(
        InputError, match=r"10 of 100 data rows \(10.0 %\) hold NaN/inf, above the 5 %"
    ):
        read_log(p)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        assert read_log(p, max_nonfinite_fraction=0.2).n_samples == 90


def test_csv_reader_names_a_missing_mapped_column(tmp_path: Path) -> None:
    p = _write(tmp_path, "run3.csv", "t,i,x\n0,1,1\n1,1,1\n")
    with pytest.raises(
        InputError, match=r"^.*run3.csv: column 'theta' \(for theta\) missing \(found: t, i, x\)$"
    ):
        read_log(p, parse_mapping({"signals": {"theta": "theta"}}))


def test_csv_reader_refuses_text_in_a_signal_column(tmp_path: Path) -> None:
    p = _write(tmp_path, "run.csv", "t,i,x\n0,on,1\n1,off,1\n")
    with pytest.raises(InputError, match="column 'i' is not numeric"):
        read_log(p)


def test_csv_reader_refuses_a_header_only_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no data rows"):
        read_log(_write(tmp_path, "run.csv", "t,i,x\n"))
    with pytest.raises(InputError, match="no data rows"):
        read_log(_write(tmp_path, "c.csv", "# nothing\n\n"))


def test_csv_units_scale_sign_and_hanging_theta_become_si(tmp_path: Path) -> None:
    text = "time_ms,i_mA,x_mm,theta_deg\n0,500,10,180\n1,500,11,90\n2,-500,12,-170\n"
    m = parse_mapping(
        {
            "signals": {"t": "time_ms", "i": "i_mA", "x": "x_mm", "theta": "theta_deg"},
            "units": {"t": "ms", "i": "mA", "x": "mm", "theta": "deg"},
            "options": {"theta_zero": "hanging", "x_sign": -1, "x_offset": 1.0},
        }
    )
    rec = read_log(_write(tmp_path, "run.csv", text), m)
    np.testing.assert_allclose(rec.t, [0, 0.001, 0.002])
    np.testing.assert_allclose(rec.i, [0.5, 0.5, -0.5])
    np.testing.assert_allclose(rec.x, [0.99, 0.989, 0.988])
    # hanging 180 deg is upright (0); hanging 90 deg is -90 deg from upright; wrapped
    np.testing.assert_allclose(rec.theta, np.deg2rad([0.0, -90.0, 10.0]), atol=1e-12)


def test_csv_counts_need_a_resolution_and_convert(tmp_path: Path) -> None:
    text = "t,i,x\n0,1,100\n1,1,200\n"
    m = parse_mapping({"units": {"x": "counts"}, "options": {"x_resolution": 1e-5}})
    np.testing.assert_allclose(read_log(_write(tmp_path, "run.csv", text), m).x, [1e-3, 2e-3])


def test_csv_gaps_are_reported_in_meta(tmp_path: Path) -> None:
    t = np.r_[np.arange(50) * 0.001, 1.0 + np.arange(50) * 0.001]
    body = "".join(f"{float(v)!r},0,0\n" for v in t)
    with pytest.warns(DataWarning, match="1 gap"):
        rec = read_log(_write(tmp_path, "run.csv", "t,i,x\n" + body))
    (gap,) = rec.meta["gaps"]
    assert gap["start"] == pytest.approx(0.049) and gap["end"] == pytest.approx(1.0)


def test_write_csv_round_trips_exactly(tmp_path: Path) -> None:
    rec = synthetic(n=2000)
    write_csv(rec, tmp_path / "out.csv")
    back = read_log(tmp_path / "out.csv")
    for name, v in rec.signals().items():
        np.testing.assert_array_equal(getattr(back, name), v)


def test_industrial_historian_csv_reads_with_a_date_time_mapping(copy_of) -> None:
    p = copy_of("industrial/FIC-211_20241121-27.csv")
    before = digest(p)
    inv = inspect_log(p)
    assert [c.name for c in inv.channels] == ["id", "date", "time", "FT_211", "FV_211"]
    assert inv.channels[0].rate == pytest.approx(1 / 60)
    text = inv.suggest_mapping()
    assert 't = "date+time"' in text and 'i = "FV_211"' in text and 'x = "FT_211"' in text
    m = parse_mapping({"signals": {"t": "date+time", "i": "FV_211", "x": "FT_211"}})
    with pytest.warns(DataWarning):  # 93 empty FT_211 cells: dropped, and the holes are gaps
        rec = read_log(p, m)
    assert rec.meta["dropped_nonfinite"] == 93 and rec.n_samples == 10080 - 93
    assert any("newest first" in n for n in rec.meta["notes"])
    assert rec.sample_time == pytest.approx(60.0)
    assert rec.t[0] == pytest.approx(1732147200.0)  # 2024-11-21 00:00 (naive, as UTC)
    assert rec.theta is None
    assert digest(p) == before


cells = st.floats(-1e6, 1e6, allow_nan=False).map(lambda v: round(v, 6))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    n=st.integers(2, 30),
    sep=st.sampled_from([",", ";", "\t"]),
    comments=st.integers(0, 3),
    bom=st.booleans(),
    data=st.data(),
)
def test_csv_reader_reads_any_generated_layout(
    tmp_path: Path, n, sep, comments, bom, data
) -> None:
    i = data.draw(st.lists(cells, min_size=n, max_size=n))
    x = data.draw(st.lists(cells, min_size=n, max_size=n))
    lines = [f"# comment {k}" for k in range(comments)] + [sep.join(["t", "i", "x"])]
    lines += [
        sep.join([repr(k * 0.01), repr(a), repr(b)])
        for k, (a, b) in enumerate(zip(i, x, strict=True))
    ]
    p = tmp_path / f"gen{n}{comments}{int(bom)}.csv"
    p.write_text(("\ufeff" if bom else "") + "\n".join(lines) + "\n", encoding="utf-8")
    rec = read_log(p)
    np.testing.assert_array_equal(rec.i, i)
    np.testing.assert_array_equal(rec.x, x)


# -- corrupt and hostile CSV (issue 18) ------------------------------------------------

def _rows(n: int = 3000) -> list[str]:
    return ["t,i,x"] + [f"{k * 0.001!r},{(k % 7) * 0.1!r},{k * 1e-4!r}" for k in range(n)]


def test_an_unbalanced_quote_is_an_error_naming_its_line(tmp_path: Path) -> None:
    lines = _rows()
    lines[50] = '"' + lines[50]
    p = _write(tmp_path, "q.csv", "\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"q\.csv: .*(row 50|line 51)"):
        read_log(p)


def test_two_unbalanced_quotes_cannot_swallow_the_rows_between(tmp_path: Path) -> None:
    lines = _rows()
    lines[50] = lines[50].replace(",", ',"', 1)
    lines[2000] = lines[2000].replace(",", '",', 1)
    p = _write(tmp_path, "q2.csv", "\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"q2\.csv: .*(line|row)"):
        read_log(p)


@pytest.mark.parametrize("k", [3, 12, 19])
def test_a_ragged_row_among_the_first_rows_is_named(tmp_path: Path, k: int) -> None:
    lines = _rows()
    lines[k] += ",9.5"
    p = _write(tmp_path, "ragged.csv", "\n".join(lines) + "\n")
    with pytest.raises(InputError, match=f"Expected 3 fields in line {k + 1}, saw 4"):
        read_log(p)


def test_a_ten_million_character_line_is_refused_quickly(tmp_path: Path) -> None:
    p = tmp_path / "long.csv"
    p.write_bytes(b"t,i,x\n0,0,0\n" + b"1" * 10_000_000 + b"\n2,0,0\n")
    with pytest.raises(InputError, match=r"line 3 \(from byte 12\) is longer than 1 MiB"):
        read_log(p)
    with pytest.raises(InputError, match="longer than 1 MiB"):
        inspect_log(p)


def test_a_long_line_in_a_gzip_csv_is_refused_too(tmp_path: Path) -> None:
    p = tmp_path / "long.csv.gz"
    p.write_bytes(gzip.compress(b"t,i,x\n0,0,0\n1,0,0\n" + b"2" * 3_000_000 + b"\n"))
    with pytest.raises(InputError, match="line 4 .* longer than 1 MiB"):
        read_log(p)


def test_a_corrupt_gzip_csv_is_a_named_error(tmp_path: Path) -> None:
    data = bytearray(gzip.compress("\n".join(_rows()).encode()))
    data[len(data) // 2] ^= 0xFF
    p = tmp_path / "bad.csv.gz"
    p.write_bytes(bytes(data))
    before = digest(p)
    with pytest.raises(InputError, match=r"bad\.csv\.gz: .*corrupt or truncated gz stream"):
        read_log(p)
    assert digest(p) == before


def test_a_named_pipe_is_refused_without_waiting(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file \\(a named pipe\\)"):
        read_log(fifo)


def test_a_400_digit_number_is_a_counted_nonfinite_row(tmp_path: Path) -> None:
    lines = _rows()
    lines[30] = "0.0295," + "9" * 400 + ",0.1"
    p = _write(tmp_path, "big.csv", "\n".join(lines) + "\n")
    with pytest.warns(DataWarning, match="dropped 1 of 3000 data rows .*first: data row 30"):
        rec = read_log(p)
    assert rec.n_samples == 2999 and np.isfinite(rec.i).all()


def test_a_stray_time_stamp_is_refused_before_any_resampling(tmp_path: Path) -> None:
    lines = _rows()
    lines[-1] = "1e12,0,0"
    p = _write(tmp_path, "stray.csv", "\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"span 1e\+12 s.*row 3000.*a stray time stamp"), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        read_log(p)


def test_time_in_the_wrong_unit_is_refused(tmp_path: Path) -> None:
    lines = ["t,i,x"] + [f"{k * 1e-303!r},0.1,{k * 1e-4!r}" for k in range(100)]
    p = _write(tmp_path, "tiny.csv", "\n".join(lines) + "\n")
    with pytest.raises(InputError, match="median sample interval 1e-303 s is outside"):
        read_log(p)
