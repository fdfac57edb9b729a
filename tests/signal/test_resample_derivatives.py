"""``resample_derivatives`` equals resampling ``derivative`` (its telescoped shortcut)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fricq.signal import derivative, resample_derivatives, resample_uniform


@settings(max_examples=60, deadline=None)
@given(n=st.integers(8, 3000), half_ratio=st.integers(1, 12), start=st.floats(-5.0, 5.0),
       seed=st.integers(0, 2**31 - 1))
def test_equals_derivative_then_box_mean(n, half_ratio, start, seed):
    fs = 100.0
    fs_in = fs * 2 * half_ratio
    t = start + np.arange(n) / fs_in
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(size=n)) * 1e-3 + 0.05 * np.sin(7.0 * t)
    got = resample_derivatives(t, {"v": (x, 1), "a": (x, 2)}, fs=fs)
    g = derivative(x, fs=fs_in)
    ref = resample_uniform(t, {"v": g, "a": derivative(g, fs=fs_in)}, fs=fs, hold=())[1]
    for key in ("v", "a"):
        scale = max(float(np.max(np.abs(ref[key]))), 1e-12)
        assert np.max(np.abs(got[key] - ref[key])) <= 1e-9 * scale


def test_irregular_stamps_or_an_odd_ratio_fall_back():
    t = np.arange(100) / 300.0  # 300 Hz to 100 Hz: odd ratio
    assert resample_derivatives(t, {"v": (np.sin(t), 1)}, fs=100.0) is None
    t = np.cumsum(np.r_[0.0, np.full(99, 1e-3)] * np.r_[1.0, 1.5, np.ones(98)])
    assert resample_derivatives(t, {"v": (np.sin(t), 1)}, fs=100.0) is None


def test_order_other_than_one_or_two_is_refused():
    from fricq.errors import InputError
    t = np.arange(100) / 1000.0
    with pytest.raises(InputError, match="order"):
        resample_derivatives(t, {"j": (np.sin(t), 3)}, fs=100.0)
