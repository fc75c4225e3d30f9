"""The planar quadrotor as a pymunk rigid body, with its rotors and attitude loop.

Paper eq. (10), in the plane: p' = v, m v' = m g + R f_u + f, J omega' = tau.
pymunk integrates the rigid body (semi-implicit Euler at 1 kHz); this module adds
what pymunk does not know about: two rotors whose thrusts are clipped to [0, T_max]
(with an optional first-order motor lag), the attitude loop that turns a desired
pitch and a total thrust into the two rotor commands (paper Sec. IV-A: "the desired
attitude and thrust are transmitted to our attitude and angular rate controller"),
and the external force the environment holds for a control interval.

pymunk's y axis is our z axis, and its body angle (counter-clockwise) is our pitch.
The body has no collision shape: nothing collides, and leaving the flight volume is
checked by the flight loop.
"""

from __future__ import annotations

import math

import pymunk
from pymunk._chipmunk import lib as _chipmunk

from hmac_mini.world.params import GRAVITY, AttitudeGains, RateParams, VehicleParams


class PlanarQuadrotor:
    """pymunk body + rotors + attitude loop. State is read through properties."""

    def __init__(self, vehicle: VehicleParams, rates: RateParams, gains: AttitudeGains,
                 position: tuple[float, float]):
        self.params = vehicle
        self.rates = rates
        self.gains = gains
        self.space = pymunk.Space()
        self.space.gravity = (0.0, -GRAVITY)
        self.body = pymunk.Body(vehicle.mass, vehicle.inertia)
        self.body.position = position
        self.space.add(self.body)
        hover = vehicle.hover_thrust_per_rotor
        self.command = [hover, hover]  # the rotor thrust commands now (left, right) [N]
        self._actual = [hover, hover]  # what the motors produce (differs with motor lag)

    # --- state -----------------------------------------------------------------
    @property
    def state(self) -> tuple[float, float, float, float, float, float]:
        """(x, z, vx, vz, theta, omega), the true state."""
        ptr = self.body._body  # the C getters directly: see the note in run_interval
        position, velocity = _chipmunk.cpBodyGetPosition(ptr), _chipmunk.cpBodyGetVelocity(ptr)
        return (position.x, position.y, velocity.x, velocity.y,
                _chipmunk.cpBodyGetAngle(ptr), _chipmunk.cpBodyGetAngularVelocity(ptr))

    # --- one control interval ------------------------------------------------------
    def run_interval(self, thrust: float, theta_d: float, hold_fx: float, hold_fz: float,
                     along: float, side: float) -> None:
        """Advance one control period with the given total thrust and pitch command.

        The attitude loop runs every ``attitude_every`` physics steps; in between, the
        rotor commands are held (zero-order hold), as on the real vehicle.
        ``control_every`` must be a multiple of ``attitude_every``.
        """
        # The loop below runs 1,000 times per simulated second, so it calls the Chipmunk C
        # functions that pymunk's Body/Space properties wrap: the property wrappers' per-access
        # cost would dominate the simulation (python -m hmac_mini.bench measures it).
        # Semantics are unchanged (pymunk.Space.step only adds bookkeeping for shapes
        # added or removed during a step, which this body-only space never does).
        body_ptr, space_ptr = self.body._body, self.space._space
        get_angle, get_rate = _chipmunk.cpBodyGetAngle, _chipmunk.cpBodyGetAngularVelocity
        set_force, set_torque, step_space = _chipmunk.cpBodySetForce, _chipmunk.cpBodySetTorque, _chipmunk.cpSpaceStep
        p, g, r = self.params, self.gains, self.rates
        dt = r.physics_dt
        arm, inertia, t_max, kp, kd = p.arm, p.inertia, p.thrust_max, g.kp, g.kd
        cos, sin = math.cos, math.sin
        lag = dt / p.motor_tau if p.motor_tau > 0 else 0.0
        cmd, act = self.command, self._actual
        for _ in range(r.control_every // r.attitude_every):
            # PD attitude law, then mixing: T_l + T_r = T, arm (T_r - T_l) = tau.
            theta = get_angle(body_ptr)
            torque = inertia * (kp * (theta_d - theta) - kd * get_rate(body_ptr))
            half_diff = 0.5 * torque / arm
            cmd[0] = min(max(0.5 * thrust - half_diff, 0.0), t_max)
            cmd[1] = min(max(0.5 * thrust + half_diff, 0.0), t_max)
            for sub in range(r.attitude_every):
                if lag:  # first-order motors: the thrust follows the command with a lag
                    act[0] += lag * (cmd[0] - act[0])
                    act[1] += lag * (cmd[1] - act[1])
                else:
                    act[0], act[1] = cmd[0], cmd[1]
                if sub:
                    theta = get_angle(body_ptr)
                total = act[0] + act[1]
                c, s = cos(theta), sin(theta)
                fa, fs = along * total, side * total
                # Real rotor force along b = (-s, c) and e = (c, s), plus the held
                # aerodynamics. Chipmunk clears force and torque after every step.
                set_force(body_ptr, (hold_fx - s * fa + c * fs, hold_fz + c * fa + s * fs))
                set_torque(body_ptr, arm * along * (act[1] - act[0]))
                step_space(space_ptr, dt)
