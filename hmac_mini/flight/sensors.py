"""Motion capture and onboard bookkeeping: what the controller measures.

Position and attitude come from motion capture at the control rate (paper: Vicon at
100 Hz) with white noise of the sizes in :class:`hmac_mini.world.params.SensorParams`. The
velocity is the onboard estimator's output, modelled as the true velocity plus white
noise (its noise floor, not its lag): a simplification that keeps the label noise of
chapter 2 predictable. The rotor commands are known exactly: the controller sent them.
"""

from __future__ import annotations

import numpy as np

from hmac_mini.world.params import SensorParams
from hmac_mini.world.randomness import GaussianRows
from hmac_mini.flight.signals import Measurement


class MotionCapture:
    """Turns the true state into a :class:`Measurement`, with its own random stream."""

    def __init__(self, params: SensorParams, rng: np.random.Generator, dt: float):
        self.params = params
        self._noise = GaussianRows(rng, 6)
        self._dt = dt
        p = params
        self._sigma = (p.position_noise, p.position_noise, p.velocity_noise,
                       p.velocity_noise, p.attitude_noise, p.rate_noise)

    def measure(self, t: float, state: tuple, thrust_prev: tuple[float, float]) -> Measurement:
        """Noisy measurement of ``state`` = (x, z, vx, vz, theta, omega) at time t."""
        n = self._noise.next_row()
        sp, _, sv, _, sa, sr = self._sigma
        x, z, vx, vz, theta, omega = state
        return Measurement(t=t, p=np.array((x + sp * n[0], z + sp * n[1])),
                           v=np.array((vx + sv * n[2], vz + sv * n[3])),
                           theta=theta + sa * n[4], omega=omega + sr * n[5],
                           thrust_prev=np.array(thrust_prev), dt=self._dt)
