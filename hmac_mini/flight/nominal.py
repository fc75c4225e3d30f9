"""From a desired force to an attitude and a thrust (paper Sec. IV-A, chapter 1).

    theta_d = atan2(-u_x, u_z),      T = u_d . b(theta),   b(theta) = (-sin theta, cos theta)

The thrust is the projection on the *current* thrust axis (as in geometric control, Lee et
al. 2010); the tilt is clipped to the attitude loop's limit, the thrust to what the two
rotors can give.
"""

from __future__ import annotations

import numpy as np

from hmac_mini.world.params import AttitudeGains, VehicleParams


def decompose_force(ux, uz, theta, vehicle: VehicleParams, gains: AttitudeGains):
    """Desired world force (ux, uz) [N] -> (total thrust T [N], desired pitch theta_d [rad]), for
    floats or elementwise for arrays (one entry per flight)."""
    theta_d = np.arctan2(-ux, uz)
    theta_d = np.minimum(np.maximum(theta_d, -gains.max_tilt), gains.max_tilt)
    thrust = -np.sin(theta) * ux + np.cos(theta) * uz
    thrust = np.minimum(np.maximum(thrust, 0.0), 2.0 * vehicle.thrust_max)
    return thrust, theta_d
