"""Chapter 2 exercise: the five-point stencil. Read statement.md.

Check your work with ``python -m exercises check five_point``.
"""

import numpy as np


def five_point_derivative(values, dt):
    """Derivative of ``values`` (N,) or (N, k) along axis 0; NaN at the two ends."""
    ### BEGIN SOLUTION
    values = np.asarray(values, dtype=float)
    out = np.full_like(values, np.nan)
    out[2:-2] = (values[:-4] - 8.0 * values[1:-3] + 8.0 * values[3:-1] - values[4:]) / (12.0 * dt)
    return out
    ### END SOLUTION
