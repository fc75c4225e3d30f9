"""The adaptive controller: eq. 6's control law with the composite adaptation of eqs. 7-8.

    u = m q_r'' + g - K s - Phi(x) a^,   q_r' = q_d' - Lambda q~,  q~ = q - q_d   (paper eq. 6, chapter 5)

on the nominal structure M = m I, C = 0, g(q) = (0, m g) of Sec. IV-A (the paper's printed
sign of q_r' is corrected; chapter 5 derives it). The label y is the controller's own,
causal, low-pass-filtered measurement (:class:`ResidualMeasurement`), paired with the
equally filtered regressor of the same interval; the control law uses the current Phi(x_k).
One class serves NF-C, NF and HMAC by the features it is given (:mod:`hmac_mini.control.factory`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import math

import numpy as np

from hmac_mini.control.composite import CompositeAdaptation
from hmac_mini.control.gains import ADAPTIVE_GAINS, AdaptiveGains, BlockGains, FeedbackGains
from hmac_mini.world.params import GRAVITY, RateParams, SensorParams, VehicleParams
from hmac_mini.data.residual import D_IN, network_input_row, residual_force_row, rotor_force_row
from hmac_mini.flight.signals import Measurement, Reference

FeatureFunction = Callable[[np.ndarray], np.ndarray]
"""phi(x) -> (dim,): x is the network input (6,) of :func:`hmac_mini.data.residual.network_input`."""

_ONE = np.ones(1)
_ONE.setflags(write=False)


def composite_error(q_err, q_err_dot, Lambda: float):
    """s = q~' + Lambda q~ of paper eq. 6 (sign slip corrected, chapter 5), for one axis's floats
    or elementwise for arrays (the oracle's 2-vectors, whole logs in :mod:`hmac_mini.studies.stability.lyapunov`)."""
    return q_err_dot + Lambda * q_err


def reference_acceleration(a_d, q_err_dot, Lambda: float):
    """q_r'' = q_d'' - Lambda q~' of paper eq. 6 (chapter 5), for floats or elementwise for arrays."""
    return a_d - Lambda * q_err_dot


def constant_feature(x: np.ndarray) -> np.ndarray:
    """phi(x) = 1: NF-C's feature ("adaptation without learning"); a^ is then the force itself."""
    return _ONE


class ResidualMeasurement:
    """The controller's own, causal, low-pass-filtered measurement of the disturbance force
    (paper eqs. 1 and 10 online, chapter 5).

    Call :meth:`update` once per control tick. From the second tick on it holds, for the
    interval that just ended, the filtered acceleration ``acceleration`` (the backward
    difference of the measured velocity), the filtered rotor force ``rotor_force`` (the
    commanded thrust along the mean of the interval's two measured attitudes) and the
    label ``label`` = y(a_f, (R f_u)_f), all (x, z) tuples of floats. The filter is
    y_k = alpha y_{k-1} + (1 - alpha) x_k with alpha = exp(-2 pi f_c dt), started at its
    first input.
    """

    def __init__(self, vehicle: VehicleParams, dt: float, cutoff_hz: float):
        if not (math.isfinite(cutoff_hz) and cutoff_hz > 0):
            raise ValueError(f"the filter cut-off must be positive [Hz], got {cutoff_hz}")
        self.mass, self.dt = vehicle.mass, dt
        self.alpha = math.exp(-2.0 * math.pi * cutoff_hz * dt)
        self.reset()

    def reset(self) -> None:
        self._previous: tuple[float, float, float] | None = None  # (vx, vz, theta) of the last tick
        self.ready = False
        self.acceleration = (0.0, 0.0)
        self.rotor_force = (0.0, 0.0)
        self.label = (0.0, 0.0)

    def update(self, vx: float, vz: float, theta: float, thrust: float) -> bool:
        """Take this tick's measured velocity, attitude and total thrust command in force
        (``meas.thrust_prev`` summed); True when a label for the last interval exists."""
        previous, self._previous = self._previous, (vx, vz, theta)
        if previous is None:
            return False
        pvx, pvz, ptheta = previous
        ax, az = (vx - pvx) / self.dt, (vz - pvz) / self.dt
        fx, fz = rotor_force_row(0.5 * (theta + ptheta), thrust)
        if self.ready:
            k, a_old, f_old = self.alpha, self.acceleration, self.rotor_force
            ax, az = k * a_old[0] + (1 - k) * ax, k * a_old[1] + (1 - k) * az
            fx, fz = k * f_old[0] + (1 - k) * fx, k * f_old[1] + (1 - k) * fz
        self.ready = True
        self.acceleration, self.rotor_force = (ax, az), (fx, fz)
        self.label = residual_force_row(self.mass, ax, az, fx, fz)
        return True


class CompositeAdaptiveController:
    """u = m q_r'' + g - K s - Phi(x) a^ (eq. 6) with a^ adapted by eqs. 7-8.

    Args:
        features: one feature function per block, phi_b(x) -> (dim_b,), plain numpy.
        block_gains: one :class:`hmac_mini.control.gains.BlockGains` per block (lambda, Q, P0).
        name: the controller's name in logs and tables.
        gains: feedback, filter and label noise (:data:`hmac_mini.control.gains.ADAPTIVE_GAINS`).
        vehicle, sensors, rates: the vehicle's mass, the sensor noise behind R, the control period.
        tracking: keep eq. 7's tracking term.
        record: keep a^, Phi a^ and y of every tick (see :meth:`history`), for the chapters.
    """

    def __init__(self, features: Sequence[FeatureFunction], block_gains: Sequence[BlockGains], *,
                 name: str = "adaptive", gains: AdaptiveGains = ADAPTIVE_GAINS,
                 vehicle: VehicleParams = VehicleParams(), sensors: SensorParams = SensorParams(),
                 rates: RateParams = RateParams(), tracking: bool = True, record: bool = False):
        features = list(features)
        if not features or len(features) != len(block_gains):
            raise ValueError(f"give one feature function per gain block; got {len(features)} "
                             f"functions and {len(block_gains)} blocks")
        self.name = name
        self.vehicle, self.dt = vehicle, rates.control_dt
        self.mass = vehicle.mass
        self._hover = vehicle.hover_thrust_per_rotor
        self.features = features
        dims = [_probe_feature(phi, i, vehicle) for i, phi in enumerate(features)]
        feedback: FeedbackGains = gains.feedback
        self.Lambda, self.K = feedback.Lambda, feedback.K(vehicle.mass)
        self.adaptation = CompositeAdaptation(
            dims, [b.forgetting for b in block_gains], [b.process_noise for b in block_gains],
            [b.prior_variance for b in block_gains], gains.label_variance(vehicle, sensors, rates),
            self.dt, n_axes=2, tracking=tracking)
        self.residual = ResidualMeasurement(vehicle, self.dt, gains.filter_cutoff_hz)
        self._alpha = self.residual.alpha
        # Work arrays: two regressors (this tick's and the last tick's, which swap roles
        # every tick), each with the views its feature rows are copied into, and the
        # filtered regressor that belongs to the filtered label.
        regressors = [self.adaptation.new_regressor() for _ in range(2)]
        self._buffers = [(r, self.adaptation.regressor_slots(r)) for r in regressors]
        self._phi_filtered = self.adaptation.new_regressor()
        self._x = np.empty(D_IN)
        self._y = np.empty(2)
        self._s = np.empty(2)
        self._cancel = np.empty(2)
        self.record = record
        self.reset()

    def reset(self) -> None:
        self.adaptation.reset()
        self.residual.reset()
        self._filter_started = False
        self._now = 0  # which of the two regressor buffers holds this tick's
        self._history: list[tuple] = []
        self._cancel[:] = 0.0

    @property
    def coefficients(self) -> np.ndarray:
        """a^ now (a copy), laid out as in :class:`hmac_mini.control.composite.CompositeAdaptation`."""
        return self.adaptation.a.copy()

    def history(self) -> dict[str, np.ndarray]:
        """With ``record=True``: t (N,), a (N, n), force = Phi a^ (N, 2), label y (N, 2; NaN
        before the first label), one row per control tick of the last flight."""
        if not self.record:
            raise RuntimeError("this controller keeps no history; build it with record=True")
        n = self.adaptation.n
        if not self._history:
            return {"t": np.zeros(0), "a": np.zeros((0, n)), "force": np.zeros((0, 2)), "label": np.zeros((0, 2))}
        t, a, f, y = zip(*self._history)
        return {"t": np.array(t), "a": np.array(a), "force": np.array(f), "label": np.array(y)}

    def force(self, meas: Measurement, ref: Reference) -> np.ndarray:
        if abs(meas.dt - self.dt) > 1e-9:
            raise ValueError(f"{self.name} was built for a control period of {self.dt} s but the "
                             f"measurement has dt = {meas.dt} s; build it with rates=RateParams(...) "
                             "matching the simulator")
        # Plain floats for the 2-vectors: numpy's per-element cost would dominate this step.
        (px, pz), (vx, vz), (tl, tr) = meas.p.tolist(), meas.v.tolist(), meas.thrust_prev.tolist()
        (dpx, dpz), (dvx, dvz), (dax, daz) = ref.p.tolist(), ref.v.tolist(), ref.a.tolist()
        theta = float(meas.theta)

        # The network input x_k (with the previous rotor commands: no algebraic loop) and
        # this tick's regressor blockdiag(phi_m(x_k)) | blockdiag(phi_r(x_k)) (eq. 14).
        self._x[:] = network_input_row(vx, vz, theta, tl, tr, self._hover)
        rows = [phi(self._x) for phi in self.features]
        phi_now, slots = self._buffers[self._now]
        for block, view in slots:
            view[:] = rows[block]

        # Eq. 6's errors: q~ = q - q_d and s = q~' + Lambda q~ (the sign slip corrected).
        lam = self.Lambda
        ex, ez, dex, dez = px - dpx, pz - dpz, vx - dvx, vz - dvz
        sx, sz = composite_error(ex, dex, lam), composite_error(ez, dez, lam)

        # Eqs. 7-8 with the label of the interval that just ended and its filtered regressor.
        if self.residual.update(vx, vz, theta, tl + tr):
            phi_last, pf = self._buffers[1 - self._now][0], self._phi_filtered
            if self._filter_started:  # pf <- alpha pf + (1 - alpha) phi_last
                pf -= phi_last
                pf *= self._alpha
                pf += phi_last
            else:
                pf[:] = phi_last
                self._filter_started = True
            self._y[:] = self.residual.label
            self._s[:] = (sx, sz)
            self.adaptation.step(pf, self._y, phi_now, self._s)
        self._now = 1 - self._now  # this tick's regressor is the next tick's "last" one

        np.dot(phi_now, self.adaptation.a, out=self._cancel)
        cx, cz = self._cancel.tolist()
        m, k = self.mass, self.K
        # u = m q_r'' + (0, m g) - K s - Phi a^
        ux = m * reference_acceleration(dax, dex, lam) - k * sx - cx
        uz = m * (reference_acceleration(daz, dez, lam) + GRAVITY) - k * sz - cz
        if self.record:
            label = self.residual.label if self.residual.ready else (math.nan, math.nan)
            self._history.append((meas.t, self.adaptation.a.copy(), (cx, cz), label))
        return np.array((ux, uz))

def _probe_feature(phi: FeatureFunction, index: int, vehicle: VehicleParams) -> int:
    """Evaluate a feature function once at hover; return its dimension or say what is wrong."""
    if not callable(phi):
        raise TypeError(f"feature block {index} must be a function phi(x) -> (dim,), got {type(phi).__name__}")
    hover = vehicle.hover_thrust_per_rotor
    x = np.array(network_input_row(0.0, 0.0, 0.0, hover, hover, hover))
    try:
        out = np.asarray(phi(x), dtype=float)
    except Exception as error:  # noqa: BLE001 (re-raised with the context a reader needs)
        raise ValueError(f"feature block {index} failed on the hover input x = {x}: {error!r}; "
                         f"it must accept a numpy array of shape ({D_IN},)") from error
    if out.ndim != 1 or out.size < 1:
        raise ValueError(f"feature block {index} must return a 1-D array (dim,), got shape {out.shape}; "
                         "for a torch network pass a plain-numpy copy (hmac_mini.learning.features.NumpyFeatures)")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"feature block {index} returned non-finite values at hover: {out}")
    return out.size


class RecordCovariance:
    """An adaptive controller that also keeps a copy of its P after every control step
    (``.P``, one (n, n) array per tick of the last flight; chapter 5)."""

    def __init__(self, controller: CompositeAdaptiveController):
        self.controller, self.name = controller, controller.name
        self.P: list[np.ndarray] = []

    def reset(self) -> None:
        self.controller.reset()
        self.P = []

    def force(self, meas: Measurement, ref: Reference) -> np.ndarray:
        u = self.controller.force(meas, ref)
        self.P.append(self.controller.adaptation.P.copy())
        return u


class StartedAt:
    """An adaptive controller whose adaptation starts every flight at (a^, P) = (a0, P0)
    instead of (0, the prior) (chapter 6)."""

    def __init__(self, controller: CompositeAdaptiveController, a0: np.ndarray, P0: np.ndarray):
        self.controller, self.name = controller, controller.name
        self.a0, self.P0 = np.asarray(a0, dtype=float), np.asarray(P0, dtype=float)

    def reset(self) -> None:
        self.controller.reset()
        self.controller.adaptation.a[:] = self.a0
        self.controller.adaptation.P[:] = self.P0

    def force(self, meas: Measurement, ref: Reference) -> np.ndarray:
        return self.controller.force(meas, ref)
