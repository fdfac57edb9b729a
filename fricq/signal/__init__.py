"""Signal processing on plain arrays: filters, resampling, regularity, ellipse fits.

Everything here takes and returns NumPy arrays or small frozen dataclasses, and depends on no
other part of fricq but ``fricq._typing`` and ``fricq.errors``.
"""

from fricq.signal.ellipse import Ellipse, expand_to_contain, fit_ellipse, sipo_mask
from fricq.signal.fir import (
    ELLIPSE_FIR_CUTOFF,
    ELLIPSE_FIR_ORDER,
    REGRESSION_FIR_CUTOFF,
    REGRESSION_FIR_ORDER,
    SEED_FS,
    fir_lowpass,
    fir_response_cutoff,
)
from fricq.signal.regularity import (
    Regularity,
    Segment,
    most_regular_segment,
    oscillation_regularity,
)
from fricq.signal.resample import derivative, resample_derivatives, resample_uniform

__all__ = [
    "ELLIPSE_FIR_CUTOFF",
    "ELLIPSE_FIR_ORDER",
    "REGRESSION_FIR_CUTOFF",
    "REGRESSION_FIR_ORDER",
    "SEED_FS",
    "Ellipse",
    "Regularity",
    "Segment",
    "derivative",
    "resample_derivatives",
    "expand_to_contain",
    "fir_lowpass",
    "fir_response_cutoff",
    "fit_ellipse",
    "most_regular_segment",
    "oscillation_regularity",
    "resample_uniform",
    "sipo_mask",
]
