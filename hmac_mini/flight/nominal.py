"""From a desired force to an attitude and a thrust (paper Sec. IV-A).

"Our method is implemented within the position control loop, where we utilize it to
compute a desired force u_d. Subsequently, this desired force is decomposed into the
desired attitude R_d and desired thrust T_d using kinematics."

In the plane the thrust axis is b = (-sin theta, cos theta). To point b along u_d the
desired pitch is theta_d = atan2(-u_x, u_z). The total thrust is the projection of u_d
on the *current* thrust axis, T = u_d . b(theta): while the attitude is still turning,
this avoids pushing hard in a wrong direction (the usual choice in geometric control,
Lee et al. 2010). Both are clipped: the tilt to the attitude loop's limit, the thrust
to what the two rotors can give.
"""

from __future__ import annotations

import math

from hmac_mini.world.params import AttitudeGains, VehicleParams


def decompose_force(ux: float, uz: float, theta: float, vehicle: VehicleParams,
                    gains: AttitudeGains) -> tuple[float, float]:
    """Desired world force (ux, uz) [N] -> (total thrust T [N], desired pitch theta_d [rad])."""
    theta_d = math.atan2(-ux, uz)
    theta_d = min(max(theta_d, -gains.max_tilt), gains.max_tilt)
    thrust = -math.sin(theta) * ux + math.cos(theta) * uz
    thrust = min(max(thrust, 0.0), 2.0 * vehicle.thrust_max)
    return thrust, theta_d
