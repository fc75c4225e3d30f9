"""Chapter 3 exercise: the spectral-norm projection of a layer. Read statement.md.

Check your work with ``python -m exercises check spectral_projection``.
"""

import numpy as np


def spectral_norm(weight):
    """The largest singular value of the 2-D array ``weight``."""
    ### BEGIN SOLUTION
    return float(np.linalg.svd(weight, compute_uv=False)[0])
    ### END SOLUTION


def project_layer(weight, bound):
    """``weight`` rescaled onto spectral norm ``bound`` if it exceeds it, else unchanged."""
    ### BEGIN SOLUTION
    s = spectral_norm(weight)
    return weight * (bound / s) if s > bound else weight
    ### END SOLUTION
