"""Chapter 6 exercise: the Lyapunov function along a flight, and the bound. Read statement.md.

Check your work with ``python -m exercises check lyapunov``.
"""

import numpy as np


def lyapunov_value(s, a_tilde, P, mass):
    """V = m |s|^2 + a~^T P^-1 a~ per tick, shape (N,)."""
    ### BEGIN SOLUTION
    v_s = mass * np.einsum("ki,ki->k", s, s)
    v_a = np.einsum("ki,ki->k", a_tilde, np.linalg.solve(P, a_tilde[..., None])[..., 0])
    return v_s + v_a
    ### END SOLUTION


def ultimate_envelope(t, v0, alpha, sqrt_v_ball):
    """exp(-alpha t) sqrt(v0) + sqrt_v_ball (1 - exp(-alpha t)): the bound on sqrt V."""
    ### BEGIN SOLUTION
    decay = np.exp(-alpha * np.asarray(t))
    return decay * np.sqrt(v0) + sqrt_v_ball * (1.0 - decay)
    ### END SOLUTION


def first_violation(t, V, alpha, sqrt_v_ball):
    """First index where sqrt V exceeds the envelope from V[0] (rel. tol. 1e-9), or -1."""
    ### BEGIN SOLUTION
    bound = ultimate_envelope(t - t[0], V[0], alpha, sqrt_v_ball)
    above = np.flatnonzero(np.sqrt(V) > bound * (1 + 1e-9))
    return int(above[0]) if above.size else -1
    ### END SOLUTION
