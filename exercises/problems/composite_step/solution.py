"""Chapter 5 exercise: one discrete step of the composite adaptation. Read statement.md.

Check your work with ``python -m exercises check composite_step``.
"""

import numpy as np


def composite_step(a, P, phi, y, phi_s, s, forgetting, process_noise, label_variance, dt):
    """Predict, correct with (phi, y), track with (phi_s, s): returns (a_new, P_new)."""
    ### BEGIN SOLUTION
    decay = np.exp(-forgetting * dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        qd = process_noise * -np.expm1(-2.0 * forgetting * dt) / (2.0 * forgetting)
    qd = np.where(forgetting > 0, qd, process_noise * dt)
    a = decay * a
    P = np.outer(decay, decay) * P + np.diag(qd)
    PHt = P @ phi.T
    S = phi @ PHt + np.diag(label_variance)
    G = PHt @ np.linalg.inv(S)
    a = a + G @ (y - phi @ a)
    T = G @ PHt.T
    P = P - 0.5 * (T + T.T)
    a = a + dt * P @ (phi_s.T @ s)
    return a, P
    ### END SOLUTION
