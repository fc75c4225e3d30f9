"""Chapter 3 exercise: clipped ridge least squares (Alg. 1 lines 11-13). Read statement.md.

Check your work with ``python -m exercises check ridge_lstsq``.
"""

import numpy as np


def fit_coefficients(phi, y, ridge, gamma):
    """a (d, n) with y ≈ phi @ a: ridge normal equations, then the Frobenius clip to gamma."""
    ### BEGIN SOLUTION
    n, d = phi.shape
    gram, cross = phi.T @ phi / n, phi.T @ y / n
    lam = ridge * np.trace(gram) / d
    a = np.linalg.solve(gram + lam * np.eye(d), cross)
    if gamma is not None:
        norm = np.linalg.norm(a)
        if norm > gamma:
            a = a * (gamma / norm)
    return a
    ### END SOLUTION
