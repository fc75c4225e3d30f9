"""INDI: incremental nonlinear dynamic inversion of the translational dynamics (paper Table I, chapter 5).

    u = u_f + m (a_cmd - a_f),       a_cmd = a_d + k_p (p_d - p) + k_d (v_d - v)

(Smeur, de Croon and Chu 2016, 2018; Tal and Karaman 2021), with the filtered acceleration
a_f and the filtered rotor force u_f that produced it both from
:class:`hmac_mini.control.adaptive_controller.ResidualMeasurement`: INDI sees exactly what
the adaptive controllers see. The two combine to u = m (a_cmd - g_vec) - y_f: INDI cancels
the filtered label directly (chapter 5). On the first tick, before any acceleration sample,
it commands the nominal u = m (a_cmd - g_vec).
"""

from __future__ import annotations

import numpy as np

from hmac_mini.control.adaptive_controller import ResidualMeasurement
from hmac_mini.control.gains import INDI_GAINS, IndiGains
from hmac_mini.world.params import GRAVITY, RateParams, VehicleParams
from hmac_mini.flight.signals import Measurement, Reference


class INDI:
    """Incremental nonlinear dynamic inversion position controller."""

    name = "INDI"

    def __init__(self, vehicle: VehicleParams = VehicleParams(), gains: IndiGains = INDI_GAINS,
                 rates: RateParams = RateParams()):
        self.mass = vehicle.mass
        self.kp, self.kd = gains.feedback.kp, gains.feedback.kd
        self.measurement = ResidualMeasurement(vehicle, rates.control_dt, gains.filter_cutoff_hz)

    def reset(self) -> None:
        self.measurement.reset()

    def force(self, meas: Measurement, ref: Reference) -> np.ndarray:
        a_cmd = ref.a + self.kp * (ref.p - meas.p) + self.kd * (ref.v - meas.v)
        m = self.mass
        thrust = float(meas.thrust_prev[0] + meas.thrust_prev[1])
        if not self.measurement.update(float(meas.v[0]), float(meas.v[1]), float(meas.theta), thrust):
            return m * (a_cmd + np.array([0.0, GRAVITY]))
        a_f, u_f = self.measurement.acceleration, self.measurement.rotor_force
        return np.array((u_f[0] + m * (a_cmd[0] - a_f[0]), u_f[1] + m * (a_cmd[1] - a_f[1])))
