"""One flight: a vehicle, an environment, a trajectory and a controller, at their rates.

Loop structure (rates from :class:`hmac_mini.world.params.RateParams`):

    every control tick (100 Hz):
        read the true state; stop with a status if it crashed
        environment: forces for the next interval, and the truth split f_m, f_r
        motion capture: the Measurement the controller sees
        controller: desired force u_d  ->  nominal decomposition: T, theta_d
        log one row
        vehicle: 10 physics steps (1 kHz) with the attitude loop every 2 (500 Hz)

Random streams: the wind's turbulence, the latent processes and the sensor noise each
have their own generator spawned from the flight's seed, and each consumes the same
number of draws per tick whatever the vehicle does. So two controllers flown with the
same seed meet exactly the same wind, latent realisation and sensor noise (common
random numbers): their difference is the controllers' alone.

Only code that holds a :class:`Simulator` can see the true disturbance, through
:meth:`Simulator.truth_probe`; a controller receives Measurements and References only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from hmac_mini.world.environment import Environment, Scenario
from hmac_mini.flight.nominal import decompose_force
from hmac_mini.world.params import AttitudeGains, FlightVolume, RateParams, SensorParams, VehicleParams
from hmac_mini.flight.sensors import MotionCapture
from hmac_mini.flight.signals import BatchController, Measurement, PositionController, Reference
from hmac_mini.flight.trajectories import Trajectory
from hmac_mini.flight.vehicle import PlanarQuadrotor


@dataclass
class FlightStatus:
    """How a flight ended: ``crashed`` with a reason and the time, or completed."""

    crashed: bool = False
    reason: str = ""
    time: float = float("nan")

    def __str__(self) -> str:
        return f"crash ({self.reason} at t = {self.time:.2f} s)" if self.crashed else "completed"


# Columns of the log, in order; FlightLog exposes them as named arrays.
_COLUMNS = (
    "t", "x", "z", "vx", "vz", "theta", "omega",  # true state
    "mx", "mz", "mvx", "mvz", "mtheta", "momega",  # measured state
    "thrust_l", "thrust_r",  # rotor commands in force at the tick (the previous ones)
    "ux", "uz", "thrust", "theta_d",  # this tick's controller output and its decomposition
    "pdx", "pdz", "vdx", "vdz", "adx", "adz",  # reference
    "fmx", "fmz", "frx", "frz",  # true manageable and latent disturbance force
    "wx", "wz", "draftx", "draftz", "kappa",  # the environment's hidden state
)


@dataclass
class FlightLog:
    """Everything logged at the control rate, as (N,) or (N, 2) arrays.

    Attributes (2-vectors are (x, z)): t, p, v, theta, omega (true state); p_meas,
    v_meas, theta_meas, omega_meas; thrust_prev (N, 2): the rotor commands in force at
    each tick; u_d (N, 2): the controller's desired force; thrust, theta_d; p_d, v_d,
    a_d; f_m, f_r (N, 2): the true manageable and latent disturbance; wind, draft (N, 2),
    kappa (N,); status; meta (scenario, seed, controller and trajectory names).
    """

    data: np.ndarray
    status: FlightStatus
    meta: dict = field(default_factory=dict)

    def _col(self, name: str) -> np.ndarray:
        return self.data[:, _COLUMNS.index(name)]

    def _pair(self, a: str, b: str) -> np.ndarray:
        i, j = _COLUMNS.index(a), _COLUMNS.index(b)
        return self.data[:, [i, j]]

    t = property(lambda s: s._col("t"))
    p = property(lambda s: s._pair("x", "z"))
    v = property(lambda s: s._pair("vx", "vz"))
    theta = property(lambda s: s._col("theta"))
    omega = property(lambda s: s._col("omega"))
    p_meas = property(lambda s: s._pair("mx", "mz"))
    v_meas = property(lambda s: s._pair("mvx", "mvz"))
    theta_meas = property(lambda s: s._col("mtheta"))
    omega_meas = property(lambda s: s._col("momega"))
    thrust_prev = property(lambda s: s._pair("thrust_l", "thrust_r"))
    u_d = property(lambda s: s._pair("ux", "uz"))
    thrust = property(lambda s: s._col("thrust"))
    theta_d = property(lambda s: s._col("theta_d"))
    p_d = property(lambda s: s._pair("pdx", "pdz"))
    v_d = property(lambda s: s._pair("vdx", "vdz"))
    a_d = property(lambda s: s._pair("adx", "adz"))
    f_m = property(lambda s: s._pair("fmx", "fmz"))
    f_r = property(lambda s: s._pair("frx", "frz"))
    wind = property(lambda s: s._pair("wx", "wz"))
    draft = property(lambda s: s._pair("draftx", "draftz"))
    kappa = property(lambda s: s._col("kappa"))

    @property
    def f_true(self) -> np.ndarray:
        """The total true disturbance f = f_m + f_r (N, 2) [N]."""
        return self.f_m + self.f_r

    def __len__(self) -> int:
        return len(self.data)

    def position_error(self) -> np.ndarray:
        """||p - p_d|| at every tick [m]."""
        return np.linalg.norm(self.p - self.p_d, axis=1)


class TruthProbe:
    """Read access to the simulator's true disturbance at the current tick.

    Only the simulator makes these (:meth:`Simulator.truth_probe`); hand one to a
    diagnostic such as the oracle controller, never to a learned controller.
    """

    def __init__(self, env_getter):
        self._get = env_getter

    def force(self) -> np.ndarray:
        """The true total disturbance force (fx, fz) [N] for the coming interval."""
        env = self._get()
        return np.array(env.truth_m) + np.array(env.truth_r)

    def split(self) -> tuple[np.ndarray, np.ndarray]:
        """(f_m, f_r), the manageable and latent parts."""
        env = self._get()
        return np.array(env.truth_m), np.array(env.truth_r)


class Simulator:
    """Flies controllers through one scenario; every flight is seeded and repeatable."""

    def __init__(self, scenario: Scenario = Scenario(), vehicle: VehicleParams = VehicleParams(),
                 rates: RateParams = RateParams(), sensors: SensorParams = SensorParams(),
                 attitude: AttitudeGains = AttitudeGains(), volume: FlightVolume = FlightVolume()):
        self.scenario = scenario
        self.vehicle = vehicle
        self.rates = rates
        self.sensors = sensors
        self.attitude = attitude
        self.volume = volume
        self._env: Environment | None = None

    def truth_probe(self) -> TruthProbe:
        """A read-only view of the true disturbance during the flights of this simulator."""
        def current() -> Environment:
            if self._env is None:
                raise RuntimeError("the truth probe is only readable during a flight")
            return self._env
        return TruthProbe(current)

    def fly(self, controller: PositionController, trajectory: Trajectory, duration: float,
            seed: int = 0) -> FlightLog:
        """Fly ``controller`` along ``trajectory`` for ``duration`` seconds."""
        if duration <= 0:
            raise ValueError(f"duration must be positive, got {duration}")
        streams = np.random.SeedSequence(seed).spawn(3)
        wind_rng, latent_rng, sensor_rng = (np.random.default_rng(s) for s in streams)
        rates, vehicle, volume = self.rates, self.vehicle, self.volume
        dt = rates.control_dt
        env = Environment(self.scenario, vehicle.mass, wind_rng, latent_rng)
        self._env = env
        x0, z0, *_ = trajectory.state(0.0)
        quad = PlanarQuadrotor(vehicle, rates, self.attitude, (x0, z0))
        mocap = MotionCapture(self.sensors, sensor_rng, dt)
        batch = isinstance(controller, BatchController)  # flown as a batch of one flight
        if batch:
            controller.reset(1)
        else:
            controller.reset()
        n_ticks = int(round(duration / dt))
        rows: list[tuple] = []
        status = FlightStatus()
        try:
            for k in range(n_ticks):
                t = k * dt
                state = quad.state
                x, z, vx, vz, theta, omega = state
                reason = _crash_reason(state, volume)
                if reason:
                    status = FlightStatus(True, reason, t)
                    break
                cmd = quad.command
                thrust_prev = (cmd[0], cmd[1])
                hold_fx, hold_fz, along, side = env.evaluate(x, z, vx, vz, theta, thrust_prev[0] + thrust_prev[1])
                meas = mocap.measure(t, state, thrust_prev)
                pdx, pdz, vdx, vdz, adx, adz = trajectory.state(t)
                ref = Reference(np.array((pdx, pdz)), np.array((vdx, vdz)), np.array((adx, adz)))
                if batch:
                    one = Measurement(meas.t, meas.p[None], meas.v[None], np.array([meas.theta]),
                                      np.array([meas.omega]), meas.thrust_prev[None], meas.dt)
                    ux, uz = controller.force(one, Reference(ref.p[None], ref.v[None], ref.a[None]))[0]
                else:
                    ux, uz = controller.force(meas, ref)
                ux, uz = float(ux), float(uz)
                thrust, theta_d = decompose_force(ux, uz, meas.theta, vehicle, self.attitude)
                (fmx, fmz), (frx, frz) = env.truth_m, env.truth_r
                (wx, wz), (dx, dz) = env.wind_now, env.latent.draft()
                rows.append((t, x, z, vx, vz, theta, omega,
                           meas.p[0], meas.p[1], meas.v[0], meas.v[1], meas.theta, meas.omega,
                           thrust_prev[0], thrust_prev[1], ux, uz, thrust, theta_d,
                           pdx, pdz, vdx, vdz, adx, adz, fmx, fmz, frx, frz,
                           wx, wz, dx, dz, env.latent.kappa))
                if not (math.isfinite(ux) and math.isfinite(uz)):
                    status = FlightStatus(True, "controller returned NaN", t)
                    break
                quad.run_interval(thrust, theta_d, hold_fx, hold_fz, along, side)
                env.advance(dt)
        finally:
            self._env = None
        meta = {
            "controller": getattr(controller, "name", type(controller).__name__),
            "trajectory": trajectory.name,
            "condition": _name(self.scenario.condition),
            "plate": _name(self.scenario.plate),
            "seed": int(seed),
            "duration": float(duration),
            "control_dt": dt,
        }
        data = np.array(rows, dtype=float).reshape(len(rows), len(_COLUMNS))
        return FlightLog(data, status, meta)


def _name(obj) -> str:
    return obj if isinstance(obj, str) else obj.name


def _crash_reason(state: tuple, volume: FlightVolume) -> str:
    """Why the flight must stop now, or '' if it may go on."""
    x, z, vx, vz, theta, omega = state
    if not all(math.isfinite(v) for v in state):
        return "state is NaN"
    if z < volume.z_min:
        return "hit the floor"
    if not (volume.x_min <= x <= volume.x_max and z <= volume.z_max):
        return "left the flight volume"
    if abs(theta) > volume.max_tilt:
        return f"tilt beyond {math.degrees(volume.max_tilt):.0f} deg"
    return ""


def fly(controller: PositionController, trajectory: Trajectory, scenario: Scenario = Scenario(),
        duration: float = 10.0, seed: int = 0, **simulator_options) -> FlightLog:
    """Convenience: one flight of ``controller`` in ``scenario``."""
    return Simulator(scenario, **simulator_options).fly(controller, trajectory, duration, seed)
