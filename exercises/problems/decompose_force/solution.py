"""Chapter 1 exercise: decompose a desired force into a total thrust and a desired pitch.

Read statement.md. Check your work with ``python -m exercises check decompose_force``.
"""

import math


def decompose_force(ux, uz, theta, max_tilt, thrust_max):
    """Desired world force (ux, uz) [N] at pitch theta [rad] -> (T [N], theta_d [rad])."""
    ### BEGIN SOLUTION
    theta_d = min(max(math.atan2(-ux, uz), -max_tilt), max_tilt)
    thrust = -math.sin(theta) * ux + math.cos(theta) * uz
    thrust = min(max(thrust, 0.0), 2.0 * thrust_max)
    return thrust, theta_d
    ### END SOLUTION
