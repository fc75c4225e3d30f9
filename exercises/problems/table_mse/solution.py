"""Chapter 7 exercise: Table I's mean-square tracking error. Read statement.md.

Check your work with ``python -m exercises check table_mse``.
"""

import numpy as np


def mean_square_error(t, p, p_d, transient):
    """Mean over t >= transient of |p - p_d|^2 [m^2]."""
    ### BEGIN SOLUTION
    keep = t >= transient
    return float(np.mean(np.sum((p[keep] - p_d[keep]) ** 2, axis=1)))
    ### END SOLUTION
