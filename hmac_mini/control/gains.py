"""Every gain of the adaptive controllers, INDI and the oracle, each with its reason.

All numbers here were fixed from the physics of the vehicle and of the simulated
disturbances, and from the paper's statements, *before* any tracking result was
computed. They are not tuned to make one controller beat another; a chapter that
changes them says so.

1. Feedback (eq. 6: K and Lambda), shared by NF-C, NF, HMAC, INDI and the oracle.
   With perfect cancellation the error dynamics of eq. 6 are m s' + K s = 0 and
   s = q~' + Lambda q~, so the poles are -Lambda and -K/m. We put both at
   ``BANDWIDTH`` = 4.5 rad/s (critically damped, K = m Lambda), because then
   * the velocity-error gain of the force, K + m Lambda = 2 m Lambda = 9 m, equals the
     PID baseline's K_d m = 3 w m = 9 m (w = 3 rad/s, :mod:`hmac_mini.control.pid`): the 5 mm/s
     velocity noise enters every controller's force through the same gain, so the
     comparison isolates what each does about the disturbance;
   * 4.5 rad/s is 5.6 times below the 25 rad/s attitude loop, the usual cascade
     separation (>= 5); the attitude loop then costs about 17 deg of phase at 4.5 rad/s.
   As a PD law on e = p_d - p this is k_p = Lambda^2 = 20.25 1/s^2, k_d = 2 Lambda = 9 1/s
   (PID: 27, 9 and k_i = 27).

2. The acceleration estimate (what the measured residual y and INDI see): the backward
   difference of the measured velocity, then a first-order low-pass filter with cut-off
   ``FILTER_CUTOFF_HZ`` = 5 Hz (time constant 32 ms). Reasons: its lag is an order of
   magnitude below the fastest disturbance we want to follow (the fans' 0.3 s
   turbulence) and below the position loop's 1/4.5 = 0.22 s; and it brings the label
   noise from 29 mN (raw backward difference) to 6 mN, three times below the offline
   five-point stencil's 19.5 mN. The rotor-force term is filtered by the same filter, so
   both parts of y are delayed equally (filtering the acceleration alone would leave the
   thrust term 32 ms ahead of it, and the mismatch would look like a disturbance).

3. The label noise R (eqs. 7-8), computed from the sensors, not chosen: see
   :func:`label_noise_std`. R is the per-sample (discrete) variance sigma_y^2 of the
   filtered label; the continuous-time R of eqs. 7-8 is sigma_y^2 * dt (white noise of
   variance sigma^2 sampled every dt has intensity sigma^2 dt).

4. The adaptation blocks (eqs. 7-8: lambda and Q), one per feature block, from three
   physical numbers each: the size ``level`` of the coefficient (prior standard deviation,
   the initial P), and how much it ``change``-s over a ``time_scale``. Then
   Q = change^2 / time_scale (the random-walk intensity) and lambda = Q / (2 level^2), so
   that the stationary variance of the model a' = -lambda a + w, Q / (2 lambda), equals
   level^2: the filter never believes the coefficient larger than its physical size.
   The paper: "w_m exerts a more substantial influence and more frequent changes", so
   the manageable block changes faster and more strongly; the numbers below give
   Q_m / Q_r = 360 and lambda_m / lambda_r = 58.
   Coefficients are in newtons per unit feature: the features are assumed of order one
   (true for the constant feature, and for spectrally normalised networks on inputs of
   order one).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from hmac_mini.world.params import GRAVITY, RateParams, SensorParams, VehicleParams

BANDWIDTH = 4.5
"""[rad/s] Lambda, and K / m: the double pole of the error dynamics of eq. 6 (reason 1)."""

FILTER_CUTOFF_HZ = 5.0
"""[Hz] cut-off of the first-order low-pass on the acceleration and rotor force (reason 2)."""


@dataclass(frozen=True)
class FeedbackGains:
    """K and Lambda of eq. 6 on the nominal structure M = m I (paper Sec. IV-A)."""

    bandwidth: float = BANDWIDTH

    def __post_init__(self):
        if not self.bandwidth > 0:
            raise ValueError(f"the feedback bandwidth must be positive, got {self.bandwidth}")

    @property
    def Lambda(self) -> float:  # noqa: N802 (the paper's symbol)
        """Lambda [1/s] in s = q~' + Lambda q~."""
        return self.bandwidth

    def K(self, mass: float) -> float:  # noqa: N802
        """K [N s/m] = m Lambda: the second pole at the same place (critical damping)."""
        return mass * self.bandwidth

    @property
    def kp(self) -> float:
        """The equivalent PD position gain Lambda^2 [1/s^2] (used by INDI)."""
        return self.bandwidth**2

    @property
    def kd(self) -> float:
        """The equivalent PD velocity gain 2 Lambda [1/s] (used by INDI)."""
        return 2.0 * self.bandwidth


@dataclass(frozen=True)
class BlockGains:
    """lambda, Q and the initial P of one feature block of eqs. 7-8 (reason 4).

    Attributes:
        level: size of the coefficient [N per unit feature]: the prior standard deviation.
        change: how much the coefficient moves over ``time_scale`` [N per unit feature].
        time_scale: the time over which it moves by ``change`` [s].
    """

    level: float
    change: float
    time_scale: float

    def __post_init__(self):
        for field_name in ("level", "change", "time_scale"):
            value = getattr(self, field_name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"BlockGains.{field_name} must be positive and finite, got {value}")

    @property
    def process_noise(self) -> float:
        """Q [N^2/s per unit feature^2]: random-walk intensity change^2 / time_scale."""
        return self.change**2 / self.time_scale

    @property
    def forgetting(self) -> float:
        """lambda [1/s] = Q / (2 level^2): stationary variance Q / (2 lambda) = level^2."""
        return self.process_noise / (2.0 * self.level**2)

    @property
    def prior_variance(self) -> float:
        """The initial P of the block's diagonal [N^2 per unit feature^2]."""
        return self.level**2


MANAGEABLE = BlockGains(level=0.05, change=0.03, time_scale=1.0)
"""The wind block (phi_m; the only block of NF-C and NF).

level 0.05 N: the drag at the test condition's typical wind over the flight area, about
3 m/s (the mean field there ranges from 2.4 to 4.6 m/s): rotor drag 0.3 1/s * 0.041 kg *
3 m/s = 37 mN plus body drag 1.8e-3 kg/m * (3 m/s)^2 = 16 mN.
change 0.03 N over 1 s: the features see velocity, attitude and thrust but not position,
so the coefficient must follow the non-uniform wind as the vehicle moves through it. The
drag changes by about 23 mN per m/s of wind (12 mN from the rotor drag, 2 * 1.8e-3 * 3 =
11 mN from the body drag), the wind by about 1.2 m/s across the area, which the paths cross
in 1.5-3 s; the fans' turbulence (10 % of 3 m/s, 0.3 s) adds faster changes of about 7 mN.
Implied: Q_m = 9.0e-4 N^2/s, lambda_m = 0.18 1/s (forgetting time 1/lambda_m = 5.6 s).
"""

LATENT = BlockGains(level=0.02, change=0.005, time_scale=10.0)
"""The latent block (phi_r; HMAC only).

level 0.02 N: the air plate's download (4 % of 0.40 N = 16 mN), the battery's per-flight
offset (+-3 % of 0.40 N, up to 12 mN) and the draft's drag (0.3 m/s of draft, about 7 mN)
added in squares. change 5 mN over 10 s: the plate flutter (25 % of 16 mN, time constant
10 s), the draft (20 s) and the battery sag (0.2-0.8 mN/s).
Implied: Q_r = 2.5e-6 N^2/s, lambda_r = 3.1e-3 1/s (forgetting time 320 s, longer
than a flight: the latent block remembers the whole flight).
"""


def filtered_noise_gain(taps: tuple[float, ...], cutoff_hz: float, dt: float) -> float:
    """Standard deviation of unit white noise after FIR ``taps`` and the first-order low-pass.

    The low-pass is y_k = alpha y_{k-1} + (1 - alpha) x_k with alpha = exp(-2 pi f_c dt).
    Its impulse response is g_k = (1 - alpha) alpha^k, so the variance is

        sum_{i,j} t_i t_j sum_k g_{k-i} g_{k-j} = (1-alpha)/(1+alpha) sum_{i,j} t_i t_j alpha^|i-j|.
    """
    alpha = math.exp(-2.0 * math.pi * cutoff_hz * dt)
    total = sum(ti * tj * alpha ** abs(i - j) for i, ti in enumerate(taps) for j, tj in enumerate(taps))
    return math.sqrt((1.0 - alpha) / (1.0 + alpha) * total)


def label_noise_std(vehicle: VehicleParams = VehicleParams(), sensors: SensorParams = SensorParams(),
                    rates: RateParams = RateParams(), cutoff_hz: float = FILTER_CUTOFF_HZ) -> np.ndarray:
    """sigma_y per axis (x, z) [N] of the online label y = m a_f - m g - (T b(theta))_f.

    Two sources, independent:
    * the acceleration: backward difference (v_k - v_{k-1}) / dt of white velocity noise,
      taps (1, -1) / dt, times m;
    * the rotor force T b(theta) with theta the mean of two measured attitudes, taps
      (1/2, 1/2): d(T b)/d theta = -T (cos theta, sin theta), so at hover (T = m g) the
      attitude noise moves the x component by m g sigma_theta and the z component only at
      second order.
    At the defaults: 5.95 mN from the acceleration, 0.74 mN from the attitude (x only), so
    sigma_y = (6.0, 5.95) mN. Compare 19.5 mN for the offline five-point stencil.

    The filtered acceleration noise is correlated in time, but as the derivative of white
    velocity noise it has no power at low frequency, so treating it as white of this
    variance over-states the noise the slow coefficients see: a conservative R.
    """
    dt = rates.control_dt
    acc = vehicle.mass * sensors.velocity_noise / dt * filtered_noise_gain((1.0, -1.0), cutoff_hz, dt)
    att = vehicle.mass * GRAVITY * sensors.attitude_noise * filtered_noise_gain((0.5, 0.5), cutoff_hz, dt)
    return np.array([math.hypot(acc, att), acc])


@dataclass(frozen=True)
class AdaptiveGains:
    """Everything NF-C, NF and HMAC need besides their features.

    ``manageable`` is the block of phi_m (the constant feature for NF-C); ``latent`` the
    block of phi_r (HMAC). NF-C and NF use only the first, so HMAC differs from NF by its
    second block alone. ``label_std`` None means "compute it from the sensors"
    (:func:`label_noise_std`).
    """

    feedback: FeedbackGains = FeedbackGains()
    manageable: BlockGains = MANAGEABLE
    latent: BlockGains = LATENT
    filter_cutoff_hz: float = FILTER_CUTOFF_HZ
    label_std: tuple[float, float] | None = None

    def label_variance(self, vehicle: VehicleParams = VehicleParams(), sensors: SensorParams = SensorParams(),
                       rates: RateParams = RateParams()) -> np.ndarray:
        """The per-sample label variance R = sigma_y^2 per axis [N^2]."""
        if self.label_std is not None:
            return np.asarray(self.label_std, dtype=float) ** 2
        return label_noise_std(vehicle, sensors, rates, self.filter_cutoff_hz) ** 2


@dataclass(frozen=True)
class IndiGains:
    """INDI: the same PD outer loop as eq. 6 (k_p = Lambda^2, k_d = 2 Lambda) and the same
    5 Hz filter as the adaptive controllers' acceleration estimate, so that INDI and NF-C
    see exactly the same information and differ only in what they do with it."""

    feedback: FeedbackGains = FeedbackGains()
    filter_cutoff_hz: float = FILTER_CUTOFF_HZ


ADAPTIVE_GAINS = AdaptiveGains()
INDI_GAINS = IndiGains()
ORACLE_FEEDBACK = FeedbackGains()
"""The oracle uses eq. 6's feedback with the same K and Lambda, and the true force."""


TYPE2_REFITTED_LATENT = BlockGains(level=0.035, change=0.007, time_scale=10.0)
"""The latent block where plate type 2 is re-fitted at up to +-20 deg (world "crooked-plate").

level 0.035 N: its download (6 % of 0.40 N = 24 mN), the side push of its wash and tilted
mount ((0.02 + 0.06 sin 20 deg) 0.40 N = 16 mN), the battery's offset (12 mN), the draft
(7 mN) and the plate's normal drag coefficient (rho C_n A / 2 = 7 mN per (m/s)^2) in squares.
change 7 mN over 10 s: the flutter (25 % of 24 mN, 10 s) and the sag (0.2-0.8 mN/s) in squares.
"""

AGED_CELL_LATENT = BlockGains(level=0.05, change=0.005, time_scale=10.0)
"""The latent block where the battery bends the thrust curve (worlds "aged-cell", "refitted-aged").

level 0.05 N: besides the benign world's 20 mN, the thrust curve's coefficients on
tau (tau - 1) b and tau (tau - 1)^2 b are W kappa g'(1) = -3 epsilon W / (1 - epsilon) and
W kappa g''(1) / 2 (:meth:`hmac_mini.world.latent.LatentDisturbance.thrust_curve`); with
epsilon uniform in 0-0.06 (RMS 0.035) they are 42 mN and 9 mN RMS; all in squares 47 mN.
change 5 mN over 10 s as in the benign world: epsilon's growth (1e-4 1/s) moves the first
coefficient by only 1.2 mN in 10 s.
"""

WORLD_LATENT_GAINS: dict[str, BlockGains] = {
    "benign": LATENT,
    # The plate of "refitted-plate" is type 1: its tilted wash adds at most
    # 0.04 * 0.40 N * sin 10 deg = 2.8 mN and its drag 4.6 mN per (m/s)^2 to the benign
    # world's 20 mN, in squares 22 mN: the benign world's block.
    "refitted-plate": LATENT,
    "crooked-plate": TYPE2_REFITTED_LATENT,
    "aged-cell": AGED_CELL_LATENT,
    "refitted-aged": AGED_CELL_LATENT,
}
"""The latent block's gains per named world (:mod:`hmac_mini.world.worlds`), each from that
world's latent physics; the manageable block, the feedback and the filter are the same in
every world (the fans, the vehicle and the sensors are)."""


def adaptive_gains(world: str = "benign") -> AdaptiveGains:
    """The adaptive controllers' gains for a named world (the benign world's are :data:`ADAPTIVE_GAINS`)."""
    try:
        latent = WORLD_LATENT_GAINS[world]
    except KeyError:
        raise ValueError(f"no gains for world {world!r}; valid: {', '.join(WORLD_LATENT_GAINS)}") from None
    return ADAPTIVE_GAINS if latent is LATENT else AdaptiveGains(latent=latent)
