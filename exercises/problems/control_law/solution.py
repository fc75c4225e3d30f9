"""Chapter 5 exercise: eq. 6's control force. Read statement.md.

Check your work with ``python -m exercises check control_law``.
"""

import numpy as np


def control_force(p, v, p_d, v_d, a_d, cancel, mass, K, Lambda, gravity):
    """u = m q_r'' + (0, m g) - K s - cancel, with q_r' = q_d' - Lambda (p - p_d)."""
    ### BEGIN SOLUTION
    q_tilde, v_tilde = p - p_d, v - v_d
    s = v_tilde + Lambda * q_tilde
    return mass * (a_d - Lambda * v_tilde) + np.array([0.0, mass * gravity]) - K * s - cancel
    ### END SOLUTION
