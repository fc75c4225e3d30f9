"""INDI: incremental nonlinear dynamic inversion of the translational dynamics.

Smeur, de Croon and Chu (J. Guid. Control Dyn. 2016 for the attitude; Control Eng.
Practice 2018 for the cascaded position loop) and Tal and Karaman (IEEE T-CST 2021)
command a *change* of the rotor force from the measured acceleration instead of inverting
a model of the forces:

    u = u_f + m (a_cmd - a_f),       a_cmd = a_d + k_p (p_d - p) + k_d (v_d - v),

where a_f is the measured acceleration and u_f the rotor force that produced it, both
passed through the same low-pass filter so that they stay synchronous (as Smeur et al.
2016 do; filtering the acceleration alone would read the filter's own lag as a
disturbance). Here a_f comes from the backward difference of the measured velocity (the
simulator has no accelerometer; the velocity estimate's 5 mm/s noise plays the IMU's
part) and u_f from the commanded thrust along the measured attitude, with the filter of
:class:`hmac_mini.control.adaptive_controller.ResidualMeasurement`: INDI sees exactly what the
adaptive controllers see.

Why it works, and its limit: since m a = u_rotor + m g_vec + f, the two filtered terms
combine to u_f - m a_f = -(m g_vec + y_f) with y_f the filtered residual, so

    u = m (a_cmd - g_vec) - y_f:

INDI cancels the measured disturbance directly, delayed by the filter and with all of its
noise; it needs no model of f at all. The adaptive controllers cancel Phi(x) a^ instead,
a model fitted to the same y_f. The paper's remark (Sec. IV-D) that "INDI applies a
low-pass filter to the IMU acceleration data, resulting in a notably conservative
acceleration" is this filter's delay.

Before the first acceleration sample (the first tick) there is no measurement to increment
from; INDI then commands the nominal u = m (a_cmd - g_vec).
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
