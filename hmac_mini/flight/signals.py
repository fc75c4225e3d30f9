"""What a position controller is allowed to see, and what it must return.

A controller in this book is handed two small records at every control tick:

* a :class:`Measurement`: what the motion-capture system and the vehicle's own
  bookkeeping report (noisy position, velocity and attitude, the rotor thrusts the
  controller itself commanded at the previous tick);
* a :class:`Reference`: the desired position, velocity and acceleration (p_d, v_d, a_d)
  of the trajectory at that time.

It returns the desired force ``u_d`` in the world frame (paper Sec. IV-A: "our method
is implemented within the position control loop ... to compute a desired force u_d").
The shared inner loop (:mod:`hmac_mini.flight.nominal`) turns ``u_d`` into an attitude and a
total thrust, and the vehicle's attitude loop turns those into two rotor thrusts.

The simulator's true disturbance force is *not* in either record: a controller has no
way to read it. The one controller that may (the oracle) is handed a
:class:`hmac_mini.flight.simulator.TruthProbe` explicitly by whoever owns the simulator.

Coordinates: the planar world is the x-z plane, x to the right and z up; gravity is
(0, -g). Attitude ``theta`` is the pitch angle, counter-clockwise positive, so the
thrust axis of the body is b = (-sin theta, cos theta).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass
class Measurement:
    """One control tick's measurements (all in SI units, world frame).

    Attributes:
        t: time since the start of the flight [s].
        p: measured position (x, z) [m], motion capture with noise.
        v: measured velocity (vx, vz) [m/s], see :mod:`hmac_mini.flight.sensors`.
        theta: measured pitch angle [rad].
        omega: measured pitch rate [rad/s].
        thrust_prev: the two rotor thrust commands (left, right) [N] that were sent at
            the previous control tick. It is what the network input uses, so that the
            features never depend on the command they help compute (no algebraic loop).
        dt: the control period [s].
    """

    t: float
    p: np.ndarray
    v: np.ndarray
    theta: float
    omega: float
    thrust_prev: np.ndarray
    dt: float


@dataclass
class Reference:
    """The trajectory at one instant: desired position, velocity and acceleration."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray


class PositionController(Protocol):
    """Anything with ``reset()`` and ``force(meas, ref) -> u_d`` is a position controller.

    ``force`` returns the desired world-frame force (ux, uz) in newtons that the rotors
    should produce; it includes the gravity compensation (u_z is about m g in hover).
    Controllers keep their own state (integrators, filters, adapted coefficients);
    ``reset`` returns them to the state before the first flight.
    """

    name: str

    def reset(self) -> None: ...

    def force(self, meas: Measurement, ref: Reference) -> np.ndarray: ...
