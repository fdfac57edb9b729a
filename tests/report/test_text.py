"""``fricq.report.text``: the shared formatter of measures that may be missing."""

import pytest

from fricq.report.text import format_optional


@pytest.mark.parametrize(("args", "kwargs", "expected"), [
    ((None, ".1f"), {"scale": 1e3}, "-"),
    ((None, ".3f"), {"scale": 1e3, "unit": "ms"}, "-"),
    ((0.0123, ".1f"), {"scale": 1e3}, "12.3"),
    ((0.00051, ".3f"), {"scale": 1e3, "unit": "ms"}, "0.510 ms"),
    ((5.4e-6, ".1f"), {"scale": 1e6, "unit": "us"}, "5.4 us"),
    ((94.71, "7.1f"), {}, "   94.7"),
    ((2, ".2f"), {}, "2.00"),
])
def test_format_optional_writes_a_dash_for_none_and_the_scaled_number_otherwise(
        args, kwargs, expected):
    assert format_optional(*args, **kwargs) == expected
