"""The lockstep engine: N flights advance together, one row per flight.

Loop structure (rates from :class:`hmac_mini.world.params.RateParams`), for all flights of a
batch at once:

    every control tick (100 Hz):
        read the true states; a flight that crashed stops (with its status)
        environment: forces for the next interval, and the truth split f_m, f_r
        motion capture: the Measurements the controllers see
        controllers: desired forces u_d  ->  nominal decomposition: T, theta_d
        log one row (the flights that keep a log) and add to each flight's summary
        vehicles: 10 physics steps (1 kHz) with the attitude loop every 2 (500 Hz)

What flies is a :class:`Flight`, what comes back a :class:`FlightResult`, and
:class:`LockstepRun` is the loop; the way in is
:meth:`hmac_mini.flight.simulator.Simulator.fly_batch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hmac_mini.flight.nominal import decompose_force
from hmac_mini.flight.records import COLUMNS, ErrorFilter, FlightLog, FlightStatus, FlightSummary
from hmac_mini.flight.sensors import MotionCapture
from hmac_mini.flight.signals import BatchController, Measurement, PositionController, Reference
from hmac_mini.flight.trajectories import Trajectory
from hmac_mini.flight.vehicle import PlanarQuadrotors
from hmac_mini.world.environment import Environment, Scenario
from hmac_mini.world.params import FlightVolume, SensorParams


@dataclass(frozen=True)
class Flight:
    """One flight of a batch: what flies, along which path, for how long, from which seed.

    ``controller`` is a :class:`BatchController` (flights given the same object fly as one
    group, one row each) or a plain :class:`PositionController` (one flight only). ``scenario``
    and ``sensors`` default to the simulator's. ``keep_log``: keep the full
    :class:`FlightLog` (a summary is always kept).
    """

    controller: BatchController | PositionController
    trajectory: Trajectory
    duration: float
    seed: int = 0
    scenario: Scenario | None = None
    sensors: SensorParams | None = None
    keep_log: bool = False


@dataclass
class FlightResult:
    """What a batch returns per flight (:meth:`hmac_mini.flight.simulator.Simulator.fly_batch`):
    its status, its summary, its log (``None`` unless the flight kept one) and its metadata."""

    status: FlightStatus
    summary: FlightSummary
    log: FlightLog | None
    meta: dict


class OneFlightAsBatch(BatchController):
    """A plain one-flight :class:`PositionController` flown as a batch of one."""

    def __init__(self, controller: PositionController):
        self.controller, self.name = (
            controller,
            getattr(controller, "name", type(controller).__name__),
        )

    def reset(self, n_flights: int) -> None:
        self.controller.reset()

    def force(self, meas: Measurement, ref: Reference) -> np.ndarray:
        one = Measurement(
            t=meas.t,
            p=meas.p[0].copy(),
            v=meas.v[0].copy(),
            theta=float(meas.theta[0]),
            omega=float(meas.omega[0]),
            thrust_prev=meas.thrust_prev[0].copy(),
            dt=meas.dt,
        )
        u = self.controller.force(one, Reference(ref.p[0].copy(), ref.v[0].copy(), ref.a[0].copy()))
        u = np.asarray(u, dtype=float)
        if u.shape != (2,):
            return np.full((1, 2), math.nan)  # not a force: the flight ends as a crash
        return u[None, :]


def _name(obj) -> str:
    return obj if isinstance(obj, str) else obj.name


def _crash_reasons(state: np.ndarray, volume: FlightVolume, flying: np.ndarray) -> dict[int, str]:
    """Why each flying flight that must stop now has to: {row: reason}."""
    x, z, theta = state[:, 0], state[:, 1], state[:, 4]
    finite = np.isfinite(state).all(axis=1)
    with np.errstate(invalid="ignore"):
        floor = z < volume.z_min
        outside = ~((volume.x_min <= x) & (x <= volume.x_max) & (z <= volume.z_max))
        tilted = np.abs(theta) > volume.max_tilt
    reasons = {}
    for i in np.flatnonzero(flying & (~finite | floor | outside | tilted)):
        reasons[int(i)] = (
            "state is NaN"
            if not finite[i]
            else "hit the floor"
            if floor[i]
            else "left the flight volume"
            if outside[i]
            else f"tilt beyond {math.degrees(volume.max_tilt):.0f} deg"
        )
    return reasons


class LockstepRun:
    """One run of :meth:`hmac_mini.flight.simulator.Simulator.fly_batch`: the flights' arrays
    and the lockstep loop (module docstring).

    ``sim`` is the Simulator whose vehicle, rates, attitude loop, flight volume and default
    scenario and sensors every flight uses. While a controller is asked for its forces,
    :attr:`truth_now` holds the true disturbance rows of its flights (what the simulator's
    :class:`~hmac_mini.flight.simulator.TruthProbe` reads), and None otherwise.
    """

    def __init__(self, sim, flights: list[Flight], transient: float, error_filter):
        self.sim, self.flights, self.transient = sim, flights, transient
        self.truth_now: tuple[np.ndarray, np.ndarray] | None = None
        if not flights:
            raise ValueError("fly_batch needs at least one Flight")
        for i, f in enumerate(flights):
            if not isinstance(f, Flight):
                raise TypeError(
                    f"flight {i} is a {type(f).__name__}, not a Flight(controller, trajectory, "
                    "duration, seed)"
                )
            if not (math.isfinite(f.duration) and f.duration > 0):
                raise ValueError(f"flight {i}: duration must be positive, got {f.duration}")
            if not isinstance(f.controller, BatchController) and not callable(
                getattr(f.controller, "force", None)
            ):
                raise TypeError(
                    f"flight {i}: the controller needs reset() and force(meas, ref); "
                    f"got {type(f.controller).__name__}"
                )
        n = len(flights)
        self.dt = sim.rates.control_dt
        self.ticks = np.array([int(round(f.duration / self.dt)) for f in flights])
        self.scenarios = [f.scenario if f.scenario is not None else sim.scenario for f in flights]
        sensors = [f.sensors if f.sensors is not None else sim.sensors for f in flights]
        streams = [np.random.SeedSequence(f.seed).spawn(3) for f in flights]
        wind_rngs, latent_rngs, sensor_rngs = (
            [np.random.default_rng(s[j]) for s in streams] for j in range(3)
        )
        self.env = Environment(self.scenarios, sim.vehicle.mass, wind_rngs, latent_rngs)
        self.mocap = MotionCapture(sensors, sensor_rngs, self.dt)
        start = np.array([f.trajectory.state(0.0)[:2] for f in flights], dtype=float).reshape(n, 2)
        self.quads = PlanarQuadrotors(sim.vehicle, sim.rates, sim.attitude, start)
        self.groups = self._groups()
        self.paths = self._paths()
        self.flying = np.ones(n, dtype=bool)
        self.status = [FlightStatus() for _ in flights]
        self.logged = np.zeros(n, dtype=int)
        keep = [i for i, f in enumerate(flights) if f.keep_log]
        self.keep = np.array(keep, dtype=int)
        self.logs = np.full(
            (int(self.ticks[keep].max()) if keep else 0, len(keep), len(COLUMNS)), math.nan
        )
        self.row = np.empty((n, len(COLUMNS)))
        self.counted = np.zeros(n, dtype=int)
        self.squared = np.zeros((n, 2))
        self.max_squared = np.zeros(n)
        self.force_squared = np.zeros((n, 2))
        self.has_estimate = np.zeros(n, dtype=bool)
        self.filter = None if error_filter is None else ErrorFilter(*error_filter, n)
        self.response_squared = np.zeros(n)

    def _groups(self) -> list[tuple[BatchController, np.ndarray]]:
        """(controller, rows): flights that share one controller object fly as one group."""
        order: dict[int, list[int]] = {}
        objects: dict[int, object] = {}
        for i, f in enumerate(self.flights):
            order.setdefault(id(f.controller), []).append(i)
            objects[id(f.controller)] = f.controller
        groups = []
        for key, rows in order.items():
            controller = objects[key]
            if not isinstance(controller, BatchController):
                if len(rows) > 1:
                    raise ValueError(
                        f"the one-flight controller {getattr(controller, 'name', controller)!r} "
                        f"is given to {len(rows)} flights; give each flight its own instance, or "
                        "use a BatchController"
                    )
                controller = OneFlightAsBatch(controller)
            controller.reset(len(rows))
            groups.append((controller, np.array(rows)))
        return groups

    def _paths(self) -> list[tuple[Trajectory, np.ndarray]]:
        """(trajectory, rows): each distinct path is evaluated once per tick."""
        paths: list[tuple[Trajectory, list[int]]] = []
        for i, f in enumerate(self.flights):
            for trajectory, rows in paths:
                if trajectory is f.trajectory or trajectory == f.trajectory:
                    rows.append(i)
                    break
            else:
                paths.append((f.trajectory, [i]))
        return [(t, np.array(rows)) for t, rows in paths]

    # --- the loop ------------------------------------------------------------------------------
    def fly(self) -> list[FlightResult]:
        n, dt, sim = len(self.flights), self.dt, self.sim
        reference = np.empty((n, 6))
        u = np.empty((n, 2))
        estimate = np.full((n, 2), math.nan)
        hover = sim.vehicle.weight  # what holds a stopped vehicle still against gravity
        for k in range(int(self.ticks.max())):
            t = k * dt
            finished = self.flying & (self.ticks <= k)
            if finished.any():  # flights that completed their duration stop here
                self.flying &= ~finished
                self.quads.hold_still(finished)
            state = self.quads.state()
            self._stop_crashed(state, t)
            if not self.flying.any():
                break
            x, z, vx, vz, theta = state[:, 0], state[:, 1], state[:, 2], state[:, 3], state[:, 4]
            thrust_prev = self.quads.command.copy()
            env = self.env
            hold_fx, hold_fz, along, side = env.evaluate(
                x, z, vx, vz, theta, thrust_prev[:, 0] + thrust_prev[:, 1]
            )
            meas = self.mocap.measure(t, state, thrust_prev)
            for trajectory, rows in self.paths:
                reference[rows] = trajectory.state(t)
            self._controls(meas, reference, u, estimate)
            thrust, theta_d = decompose_force(
                u[:, 0], u[:, 1], meas.theta, sim.vehicle, sim.attitude
            )
            self._log(k, t, state, meas, thrust_prev, u, thrust, theta_d, reference, estimate)
            self._summarise(t, state, reference, estimate)
            with np.errstate(invalid="ignore"):
                bad = self.flying & ~np.isfinite(u).all(axis=1)
            self.logged[self.flying] += 1
            if bad.any():
                for i in np.flatnonzero(bad):
                    self.status[i] = FlightStatus(True, "controller returned NaN", t)
                self.flying &= ~bad
                self.quads.hold_still(bad)
            # Flights that have ended are held still: no thrust, gravity cancelled.
            still = ~self.flying
            if still.any():
                thrust, theta_d = np.where(still, 0.0, thrust), np.where(still, 0.0, theta_d)
                hold_fx, hold_fz = np.where(still, 0.0, hold_fx), np.where(still, hover, hold_fz)
                along, side = np.where(still, 0.0, along), np.where(still, 0.0, side)
            self.quads.run_interval(thrust, theta_d, hold_fx, hold_fz, along, side)
            env.advance(dt)
        return self._results()

    def _stop_crashed(self, state: np.ndarray, t: float) -> None:
        reasons = _crash_reasons(state, self.sim.volume, self.flying)
        for i, reason in reasons.items():
            self.status[i] = FlightStatus(True, reason, t)
            self.flying[i] = False
        if reasons:
            self.quads.hold_still(np.isin(np.arange(len(self.flights)), list(reasons)))

    def _controls(
        self, meas: Measurement, reference: np.ndarray, u: np.ndarray, estimate: np.ndarray
    ) -> None:
        """Ask each controller for the forces of its flights (only while one of them flies)."""
        env = self.env
        for controller, rows in self.groups:
            if not self.flying[rows].any():
                continue
            whole = len(rows) == len(self.flights)
            pick = (lambda a: a) if whole else (lambda a: a[rows])
            group_meas = (
                meas
                if whole
                else Measurement(
                    meas.t,
                    meas.p[rows],
                    meas.v[rows],
                    meas.theta[rows],
                    meas.omega[rows],
                    meas.thrust_prev[rows],
                    meas.dt,
                )
            )
            ref = Reference(
                pick(reference[:, 0:2]), pick(reference[:, 2:4]), pick(reference[:, 4:6])
            )
            # a one-flight controller reads 2-vectors
            one = isinstance(controller, OneFlightAsBatch)
            self.truth_now = (
                (env.truth_m[rows[0]], env.truth_r[rows[0]])
                if one
                else (pick(env.truth_m), pick(env.truth_r))
            )
            try:
                with np.errstate(all="ignore"):
                    u[rows] = controller.force(group_meas, ref)
            finally:
                self.truth_now = None
            cancelled = getattr(controller, "estimate", None)
            if cancelled is not None:
                estimate[rows] = cancelled
                self.has_estimate[rows] = True

    def _log(self, k, t, state, meas, thrust_prev, u, thrust, theta_d, reference, estimate) -> None:
        if not len(self.keep):
            return
        row, env = self.row, self.env
        row[:, 0] = t
        row[:, 1:7] = state
        row[:, 7:9], row[:, 9:11], row[:, 11], row[:, 12] = meas.p, meas.v, meas.theta, meas.omega
        row[:, 13:15], row[:, 15:17], row[:, 17], row[:, 18] = thrust_prev, u, thrust, theta_d
        row[:, 19:25] = reference
        row[:, 25:27], row[:, 27:29], row[:, 29:31] = env.truth_m, env.truth_r, env.wind_now
        row[:, 31], row[:, 32] = env.latent.draft()
        row[:, 33] = env.latent.kappa
        row[:, 34:36] = estimate
        flying = self.flying[self.keep]
        self.logs[k, flying] = row[self.keep[flying]]

    def _summarise(self, t, state, reference, estimate) -> None:
        error = state[:, 0:2] - reference[:, 0:2]
        force_error = estimate - (self.env.truth_m + self.env.truth_r)
        response = None  # the filtered force error: only flights with an estimate report it
        if self.filter is not None and self.has_estimate.any():
            finite = np.isfinite(force_error).all()  # else NaN (no estimate) filters as 0
            response = self.filter.step(force_error if finite else np.nan_to_num(force_error))
        if t < self.transient:
            return
        on = self.flying
        squared = error * error
        self.counted += on
        self.squared += np.where(on[:, None], squared, 0.0)
        self.max_squared = np.where(
            on, np.maximum(self.max_squared, squared[:, 0] + squared[:, 1]), self.max_squared
        )
        with np.errstate(invalid="ignore"):
            self.force_squared += np.where(
                on[:, None] & self.has_estimate[:, None], force_error * force_error, 0.0
            )
            if response is not None:
                self.response_squared += np.where(on, (response * response).sum(axis=1), 0.0)

    def _results(self) -> list[FlightResult]:
        results = []
        position = {int(i): j for j, i in enumerate(self.keep)}
        for i, f in enumerate(self.flights):
            scenario = self.scenarios[i]
            meta = {
                "controller": getattr(f.controller, "name", type(f.controller).__name__),
                "trajectory": f.trajectory.name,
                "condition": _name(scenario.condition),
                "plate": _name(scenario.plate),
                "seed": int(f.seed),
                "duration": float(f.duration),
                "control_dt": self.dt,
            }
            summary = FlightSummary(
                int(self.logged[i]),
                self.transient,
                int(self.counted[i]),
                (float(self.squared[i, 0]), float(self.squared[i, 1])),
                float(self.max_squared[i]),
                (float(self.force_squared[i, 0]), float(self.force_squared[i, 1]))
                if self.has_estimate[i]
                else None,
                float(self.response_squared[i])
                if self.filter is not None and self.has_estimate[i]
                else None,
            )
            log = None
            if i in position:
                log = FlightLog(
                    self.logs[: self.logged[i], position[i]].copy(), self.status[i], dict(meta)
                )
            results.append(FlightResult(self.status[i], summary, log, meta))
        return results
