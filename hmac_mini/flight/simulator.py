"""The simulator: flies controllers through scenarios, one flight or a batch in lockstep
(:mod:`hmac_mini.flight.lockstep` holds the loop), and is the only way to the true disturbance
(:class:`TruthProbe`). :func:`fly` is one flight in one call.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hmac_mini.flight.lockstep import Flight, FlightResult, LockstepRun
from hmac_mini.flight.records import FlightLog
from hmac_mini.flight.signals import BatchController, PositionController
from hmac_mini.flight.trajectories import Trajectory
from hmac_mini.world.environment import Scenario
from hmac_mini.world.params import (
    AttitudeGains,
    FlightVolume,
    RateParams,
    SensorParams,
    VehicleParams,
)

__all__ = ["Flight", "FlightResult", "Simulator", "TruthProbe", "fly"]


class TruthProbe:
    """Read access to the simulator's true disturbance at the current tick.

    Only the simulator makes these (:meth:`Simulator.truth_probe`); hand one to a
    diagnostic such as the oracle controller, never to a learned controller. While the
    simulator flies, each read gives the rows of the flights of the controller being asked.
    """

    def __init__(self, truth_getter):
        self._get = truth_getter

    def force(self) -> np.ndarray:
        """The true total disturbance force (fx, fz) [N] for the coming interval, one row
        per flight."""
        f_m, f_r = self._get()
        return f_m + f_r

    def split(self) -> tuple[np.ndarray, np.ndarray]:
        """(f_m, f_r), the manageable and latent parts, one row per flight."""
        return self._get()


class Simulator:
    """Flies controllers through scenarios, one flight (:meth:`fly`) or a batch in lockstep
    (:meth:`fly_batch`); every flight is seeded and repeatable.

    ``scenario`` and ``sensors`` are the defaults of flights that do not name their own; the
    vehicle, the rates, the attitude loop and the flight volume are the same for every flight.

    The vehicles are bodies of one pymunk Space, read and written through ``pymunk.batch``
    (:mod:`hmac_mini.flight.vehicle`); everything else is arrays over the flights, and each
    controller is called once per tick with the rows of the flights it flies
    (:class:`hmac_mini.flight.signals.BatchController`). A crashed flight stops contributing
    (its vehicle is held still) while the others go on.

    Random streams: the wind's turbulence, the latent processes and the sensor noise each have
    their own generator spawned from the flight's seed, and each consumes the same number of
    draws per tick whatever the vehicle does. So two controllers flown with the same seed meet
    exactly the same wind, latent realisation and sensor noise (common random numbers), and a
    flight gives the same result whatever batch it flies in.

    Only code that holds a Simulator can see the true disturbance, through
    :meth:`truth_probe`; a controller receives Measurements and References only.
    """

    def __init__(
        self,
        scenario: Scenario = Scenario(),
        vehicle: VehicleParams = VehicleParams(),
        rates: RateParams = RateParams(),
        sensors: SensorParams = SensorParams(),
        attitude: AttitudeGains = AttitudeGains(),
        volume: FlightVolume = FlightVolume(),
    ):
        self.scenario = scenario
        self.vehicle = vehicle
        self.rates = rates
        self.sensors = sensors
        self.attitude = attitude
        self.volume = volume
        self._run: LockstepRun | None = None  # the batch flying now, if any

    def truth_probe(self) -> TruthProbe:
        """A read-only view of the true disturbance during the flights of this simulator."""

        def current():
            truth = None if self._run is None else self._run.truth_now
            if truth is None:
                raise RuntimeError(
                    "the truth probe is only readable during a flight, by the controller flying"
                )
            return truth

        return TruthProbe(current)

    def fly(
        self,
        controller: BatchController | PositionController,
        trajectory: Trajectory,
        duration: float,
        seed: int = 0,
    ) -> FlightLog:
        """Fly ``controller`` along ``trajectory`` for ``duration`` seconds: a batch of one."""
        return self.fly_batch([Flight(controller, trajectory, duration, seed, keep_log=True)])[
            0
        ].log

    def fly_batch(
        self,
        flights: Sequence[Flight],
        transient: float = 0.0,
        error_filter: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> list[FlightResult]:
        """Fly every flight of ``flights`` in lockstep; one :class:`FlightResult` each, in order.

        Args:
            flights: the :class:`Flight` s (any mix of controllers, paths, scenarios, seeds and
                durations).
            transient: [s] the start-up time the summaries leave out.
            error_filter: (b, a), a discrete filter the summaries run along each force error
                estimate - f_true (e.g. the position error it alone causes); None: none.
        """
        run = LockstepRun(self, list(flights), float(transient), error_filter)
        self._run = run
        try:
            return run.fly()
        finally:
            self._run = None


def fly(
    controller: BatchController | PositionController,
    trajectory: Trajectory,
    scenario: Scenario = Scenario(),
    duration: float = 10.0,
    seed: int = 0,
    **simulator_options,
) -> FlightLog:
    """Convenience: one flight of ``controller`` in ``scenario``."""
    return Simulator(scenario, **simulator_options).fly(controller, trajectory, duration, seed)
