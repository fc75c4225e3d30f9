"""The five-point stencil: acceleration from sampled velocity (paper Sec. IV-B, chapter 2).

    a_k = (v_{k-2} - 8 v_{k-1} + 8 v_{k+1} - v_{k+2}) / (12 dt)  +  O(dt^4)

The two samples at each end have no centred stencil and are returned as NaN.
"""

from __future__ import annotations

import math

import numpy as np

NOISE_GAIN = math.sqrt(130.0) / 12.0
"""White velocity noise sigma_v comes out with standard deviation NOISE_GAIN sigma_v / dt
(the root of the sum of the squared weights over 12; chapter 2)."""


def five_point_derivative(values: np.ndarray, dt: float) -> np.ndarray:
    """Derivative of uniformly sampled ``values`` along axis 0 (NaN at the 2 ends)."""
    values = np.asarray(values, dtype=float)
    if values.shape[0] < 5:
        raise ValueError(f"the five-point stencil needs at least 5 samples, got {values.shape[0]}")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    out = np.full_like(values, np.nan)
    out[2:-2] = (values[:-4] - 8.0 * values[1:-3] + 8.0 * values[3:-1] - values[4:]) / (12.0 * dt)
    return out
