"""The compiled shortest round-trip formatter (fricq.io._fastfloat, issue 16 item 2).

Truth is independent of the formatter: Python's ``float()`` (correctly rounded parsing) must
give back every value bit for bit, the digits must be those of Python's ``repr`` (shortest,
nearest: David Gay's dtoa), and the text must be byte-identical to pyarrow's CSV writer
(double-conversion), which the CSV files used before.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.io._fastfloat import FALLBACK, format_block, format_float, shortest_digits

SPECIAL = np.array([
    0.0, -0.0, np.inf, -np.inf, np.nan, 1.0, -1.0, 0.1, 1 / 3, 5e-324, -5e-324,
    2.2250738585072014e-308, 2.225073858507201e-308, 1.7976931348623157e308, 1e16, 1e17,
    9007199254740992.0, 9007199254740993.0, 2.0**60, 1e21, 1e22, 1e23, 1e-5, 1e-6, 1e-7,
    123456789.0, 1234567890.0, 12345678901.0, 0.30000000000000004, 599.9995, 0.0005,
    4.35e-39, 1e-300, 2.0**-1022, 2.0**-1074 * 3, 100.0, 1e9, 9.999999999999999e9,
])


def _float_back(text: bytes) -> np.ndarray:
    return np.array([float(s) for s in text.decode().split()], dtype=np.float64)


def _pyarrow_text(values: np.ndarray) -> bytes:
    pa = pytest.importorskip("pyarrow")
    pacsv = pytest.importorskip("pyarrow.csv")
    out = io.BytesIO()
    pacsv.write_csv(pa.table({"v": values}), out,
                    write_options=pacsv.WriteOptions(include_header=False))
    return out.getvalue()


def _assert_exact(values: np.ndarray) -> None:
    text = bytes(format_block(values[None, :]))
    back = _float_back(text)
    finite = ~np.isnan(values)
    assert back[finite].tobytes() == values[finite].tobytes()  # -0.0 included
    assert np.isnan(back[~finite]).all()
    lines = text.decode().split()
    assert lines == [format_float(float(v)) for v in values]


def _repr_digits(v: float) -> str:
    """Significant digits of ``repr(v)`` without sign, point, exponent or padding zeros."""
    mant = repr(abs(v)).partition("e")[0]
    return mant.replace(".", "").strip("0")


def test_special_values_read_back_and_match_pyarrow() -> None:
    _assert_exact(SPECIAL)
    assert bytes(format_block(SPECIAL[None, :])) == _pyarrow_text(SPECIAL)
    text = bytes(format_block(np.array([[0.0, -0.0, np.inf, -np.inf, np.nan]]))).split()
    assert text == [b"0", b"-0", b"inf", b"-inf", b"nan"]


def test_random_doubles_of_every_exponent_are_exact_and_shortest() -> None:
    rng = np.random.default_rng(16)
    bits = rng.integers(0, 2**64, 300_000, dtype=np.uint64)
    values = bits.view(np.float64)
    _assert_exact(values)
    assert bytes(format_block(values[None, :])) == _pyarrow_text(values)
    status, digits, _ = shortest_digits(values)
    ok = (status & 7) == 0
    sample = np.flatnonzero(ok)[:: 7]
    assert all(str(int(digits[j])) == _repr_digits(float(values[j])) for j in sample)


def test_neighbours_of_powers_of_two_and_ten_are_exact() -> None:
    # the asymmetric rounding interval at a power of two, and decimal boundaries
    p2 = np.ldexp(1.0, np.arange(-1074, 1024))
    p10 = np.array([float(f"1e{k}") for k in range(-323, 309)])
    base = np.concatenate([p2, p10])
    values = np.concatenate([base, np.nextafter(base, 0.0), np.nextafter(base, np.inf)])
    values = np.concatenate([values, -values])
    _assert_exact(values)
    assert bytes(format_block(values[None, :])) == _pyarrow_text(values)


def test_short_decimals_keep_their_digits() -> None:
    rng = np.random.default_rng(7)
    text = [f"{rng.integers(1, 10 ** rng.integers(1, 16))}e{rng.integers(-40, 25)}"
            for _ in range(20_000)]
    values = np.array([float(s) for s in text])
    _assert_exact(values)
    status, digits, _ = shortest_digits(values)
    assert ((status & 7) != FALLBACK).all()
    assert [str(int(d)) for d in digits] == [_repr_digits(v) for v in values.tolist()]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
                min_size=1, max_size=40))
def test_any_float_reads_back_bit_identical(values) -> None:
    _assert_exact(np.array(values, dtype=np.float64))


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(0, 30), st.data())
def test_blocks_are_rows_of_comma_separated_columns(n_cols, n_rows, data) -> None:
    block = np.array(data.draw(st.lists(st.floats(allow_nan=False), min_size=n_cols * n_rows,
                                        max_size=n_cols * n_rows)),
                     dtype=np.float64).reshape(n_cols, n_rows)
    lines = bytes(format_block(block)).decode().splitlines()
    assert len(lines) == n_rows
    back = np.array([[float(v) for v in ln.split(",")] for ln in lines]).reshape(n_rows, n_cols)
    assert back.T.tobytes() == block.tobytes()


def test_simulator_output_reads_back_bit_identical() -> None:
    from fricq.physics.simulate import simulate
    from fricq.rig import Rig

    rec = simulate(Rig(), duration=30.0).to_recording()
    block = np.stack(list(rec.signals().values()))
    text = bytes(format_block(block))
    back = np.array([[float(v) for v in ln.split(",")] for ln in text.decode().splitlines()])
    assert back.T.tobytes() == block.tobytes()
    pa = pytest.importorskip("pyarrow")
    pacsv = pytest.importorskip("pyarrow.csv")
    out = io.BytesIO()
    pacsv.write_csv(pa.table(rec.signals()), out,
                    write_options=pacsv.WriteOptions(include_header=False))
    assert text == out.getvalue()
