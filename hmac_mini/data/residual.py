"""The residual-force label y and the network input x (paper eqs. 1, 10 and 11).

From m v' = m g + R f_u + f (eq. 10) the unmodelled force is

    y = m a - m g - R f_u,      R f_u = T b(theta),  T = commanded total thrust,

with the acceleration a from the five-point stencil of the measured velocity and
g = (0, -9.81). What the nominal model predicts for a command is the commanded thrust
itself; so battery sag, the plate's download and all aerodynamics end up in y.

The network input is the planar analogue of the paper's x = [v, q, u] (Sec. IV-C):

    x = [v_x, v_z, cos theta, sin theta, T_left / T_hover, T_right / T_hover]

with the rotor commands of the *previous* tick (the ones in force when the state was
measured): the features then never depend on the command they help compute, so there
is no algebraic loop online. Thrusts are divided by the hover thrust per rotor, so the
inputs are all of order one (the paper divides PWM by 1000 for the same reason).
"""

from __future__ import annotations

import numpy as np

from hmac_mini.world.params import GRAVITY, VehicleParams
from hmac_mini.data.stencil import five_point_derivative

INPUT_NAMES = ("v_x", "v_z", "cos_theta", "sin_theta", "thrust_left", "thrust_right")
D_IN = len(INPUT_NAMES)
AXES = ("x", "z")


def network_input(v: np.ndarray, theta: np.ndarray, thrust_prev: np.ndarray,
                  vehicle: VehicleParams = VehicleParams()) -> np.ndarray:
    """x for one sample (v (2,), theta scalar, thrust (2,)) or many ((N,2), (N,), (N,2))."""
    v = np.asarray(v, dtype=float)
    theta = np.asarray(theta, dtype=float)
    thrust = np.asarray(thrust_prev, dtype=float) / vehicle.hover_thrust_per_rotor
    return np.concatenate([v, np.cos(theta)[..., None], np.sin(theta)[..., None], thrust], axis=-1)


def rotor_force(theta: np.ndarray, thrust_total: np.ndarray) -> np.ndarray:
    """R f_u: the nominal rotor force T b(theta) in the world frame, (..., 2) [N]."""
    theta = np.asarray(theta, dtype=float)
    thrust_total = np.asarray(thrust_total, dtype=float)
    return np.stack([-np.sin(theta) * thrust_total, np.cos(theta) * thrust_total], axis=-1)


def residual_force(acceleration: np.ndarray, theta: np.ndarray, thrust_total: np.ndarray,
                   vehicle: VehicleParams = VehicleParams()) -> np.ndarray:
    """y = m a - m g - R f_u (eq. 1 with M = m I, C = 0, and eq. 10), (..., 2) [N]."""
    gravity = np.array([0.0, -GRAVITY])
    return vehicle.mass * (np.asarray(acceleration) - gravity) - rotor_force(theta, thrust_total)


def stencil_labels(t: np.ndarray, v_meas: np.ndarray, theta_meas: np.ndarray,
                   thrust_prev: np.ndarray, vehicle: VehicleParams = VehicleParams()):
    """Offline labels for a logged flight: (valid mask, acceleration, y).

    The acceleration is the five-point stencil of the measured velocity; the two samples
    at each end have no stencil and are marked invalid.
    """
    dt = float(np.median(np.diff(t)))
    acc = five_point_derivative(v_meas, dt)
    valid = np.all(np.isfinite(acc), axis=1)
    y = residual_force(acc, theta_meas, np.asarray(thrust_prev).sum(axis=1), vehicle)
    return valid, acc, y
