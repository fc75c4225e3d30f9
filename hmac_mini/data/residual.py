"""The residual-force label y and the network input x (paper eqs. 1, 10, 11; chapter 2).

Each equation is written once, as the plain-float function the control loop calls every
tick (``*_row``); the array functions apply it sample by sample to logged flights.
"""

from __future__ import annotations

import math

import numpy as np

from hmac_mini.world.params import GRAVITY, VehicleParams
from hmac_mini.data.stencil import five_point_derivative

INPUT_NAMES = ("v_x", "v_z", "cos_theta", "sin_theta", "thrust_left", "thrust_right")
D_IN = len(INPUT_NAMES)


# --- one sample, plain floats (the control loop's form) ------------------------------------------
def network_input_row(vx: float, vz: float, theta: float, thrust_left: float, thrust_right: float,
                      hover_thrust: float) -> tuple[float, ...]:
    """x = (v_x, v_z, cos theta, sin theta, T_left / T_hover, T_right / T_hover), with the
    rotor commands of the previous tick (paper Sec. IV-C's x = [v, q, u], chapter 2)."""
    return (vx, vz, math.cos(theta), math.sin(theta), thrust_left / hover_thrust, thrust_right / hover_thrust)


def rotor_force_row(theta: float, thrust_total: float) -> tuple[float, float]:
    """R f_u = T b(theta) = (-T sin theta, T cos theta) [N] (paper eq. 10, chapter 2)."""
    return -math.sin(theta) * thrust_total, math.cos(theta) * thrust_total


def residual_force_row(mass: float, ax: float, az: float, fx: float, fz: float) -> tuple[float, float]:
    """y = m a - m g - R f_u with g = (0, -9.81) and R f_u = (fx, fz) [N] (paper eqs. 1 and 10,
    chapter 2)."""
    return mass * ax - fx, mass * (az + GRAVITY) - fz


# --- arrays of samples (logged flights) ----------------------------------------------------------
def network_input(v: np.ndarray, theta: np.ndarray, thrust_prev: np.ndarray,
                  vehicle: VehicleParams = VehicleParams()) -> np.ndarray:
    """x (:func:`network_input_row`) for one sample (v (2,), theta scalar, thrust (2,)) or
    many ((N, 2), (N,), (N, 2)) -> (..., 6)."""
    v = np.asarray(v, dtype=float)
    theta = np.asarray(theta, dtype=float)
    thrust = np.asarray(thrust_prev, dtype=float)
    hover = vehicle.hover_thrust_per_rotor
    rows = [network_input_row(vx, vz, th, tl, tr, hover) for (vx, vz), th, (tl, tr)
            in zip(v.reshape(-1, 2).tolist(), theta.reshape(-1).tolist(), thrust.reshape(-1, 2).tolist())]
    return np.array(rows, dtype=float).reshape(theta.shape + (D_IN,))


def rotor_force(theta: np.ndarray, thrust_total: np.ndarray) -> np.ndarray:
    """R f_u (:func:`rotor_force_row`) per sample, (..., 2) [N]."""
    theta = np.asarray(theta, dtype=float)
    thrust_total = np.broadcast_to(np.asarray(thrust_total, dtype=float), theta.shape)
    rows = [rotor_force_row(th, t) for th, t in zip(theta.reshape(-1).tolist(), thrust_total.reshape(-1).tolist())]
    return np.array(rows, dtype=float).reshape(theta.shape + (2,))


def residual_force(acceleration: np.ndarray, theta: np.ndarray, thrust_total: np.ndarray,
                   vehicle: VehicleParams = VehicleParams()) -> np.ndarray:
    """y (:func:`residual_force_row`) per sample, (..., 2) [N]."""
    acceleration = np.asarray(acceleration, dtype=float)
    force = rotor_force(theta, thrust_total)
    m = vehicle.mass
    rows = [residual_force_row(m, ax, az, fx, fz) for (ax, az), (fx, fz)
            in zip(acceleration.reshape(-1, 2).tolist(), force.reshape(-1, 2).tolist())]
    return np.array(rows, dtype=float).reshape(acceleration.shape)


def stencil_labels(t: np.ndarray, v_meas: np.ndarray, theta_meas: np.ndarray,
                   thrust_prev: np.ndarray, vehicle: VehicleParams = VehicleParams()):
    """Offline labels for a logged flight: (valid mask, acceleration, y) (paper Sec. IV-B, chapter 2).

    The acceleration is the five-point stencil of the measured velocity; the two samples
    at each end have no stencil and are marked invalid.
    """
    dt = float(np.median(np.diff(t)))
    acc = five_point_derivative(v_meas, dt)
    valid = np.all(np.isfinite(acc), axis=1)
    y = residual_force(acc, theta_meas, np.asarray(thrust_prev).sum(axis=1), vehicle)
    return valid, acc, y
