"""Flights in lockstep: a flight gives what it gave before the batch existed, and the same
whatever batch it flies in.

The reference is ``golden_flights.json`` (:mod:`golden`): sixteen flights recorded from the
one-flight-at-a-time simulator that the lockstep batch replaced, covering every controller,
every latent effect, a shaped force with noisier sensors, motor lag, a stepping wind, a crash
and a controller that returns NaN.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import golden
import numpy as np
import pytest

from hmac_mini.flight.signals import BatchController
from hmac_mini.flight.simulator import Flight, Simulator
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.world.environment import Scenario

REFERENCE = json.loads(golden.FIXTURE.read_text())["flights"]
RELATIVE = 1e-9
"""Agreement asked of every logged column and of the MSE. On the machine that recorded them the
reference flights come out bit for bit; elsewhere numpy's vectorised exp, sin and cos may round
a last bit differently from the C library the old code called, which leaves differences of
order 1e-15 that the stable closed loop does not amplify. Anything a real change of the
physics or of a control law makes is many orders larger."""


def agree(log, name: str) -> tuple[bool, float]:
    """(bitwise, the largest relative difference) of a log against its golden record."""
    want = REFERENCE[name]
    got = golden.record(log)
    assert (got["crashed"], got["reason"], got["ticks"]) == (
        want["crashed"],
        want["reason"],
        want["ticks"],
    ), name
    if want["time"] is not None:
        assert got["time"] == pytest.approx(want["time"], rel=0, abs=1e-12)
    a, b = np.array(got["data"]), np.array(want["data"])
    assert a.shape == b.shape, name
    scale = np.maximum(
        np.abs(b), np.abs(b).max(axis=0, keepdims=True) * 1e-6
    )  # columns near zero: their range
    with np.errstate(invalid="ignore", divide="ignore"):
        worst = float(np.nanmax(np.where(scale > 0, np.abs(a - b) / scale, np.abs(a - b))))
    assert np.array_equal(np.isnan(a), np.isnan(b)), name
    if want["mse_m2"] is not None:
        assert got["mse_m2"] == pytest.approx(want["mse_m2"], rel=RELATIVE), name
    return bool(np.array_equal(a, b, equal_nan=True)), worst


@pytest.mark.parametrize("flight", golden.FLIGHTS, ids=[f.name for f in golden.FLIGHTS])
def test_each_reference_flight_is_reproduced(flight):
    _, worst = agree(golden.fly_alone(flight), flight.name)
    assert worst < RELATIVE, f"{flight.name}: a logged column differs by {worst:.2e} relative"


def test_a_flight_gives_the_same_log_in_a_batch_of_a_hundred():
    """All reference flights of one vehicle, with 86 more flights of several controllers and
    scenarios, in one batch: every reference flight's log equals its flight alone, bit for bit
    (the crash and the NaN controller among them end alone, the others fly on)."""
    sim = Simulator()
    same_vehicle = [f for f in golden.FLIGHTS if "motor_tau" not in f.options]
    batch = [golden.build(f, sim)[1] for f in same_vehicle]
    fillers = [
        golden.GoldenFlight(
            f"filler-{k}",
            ("PID", "NF-C", "HMAC", "HMAC-ideal")[k % 4],
            world=("benign", "crooked-plate")[k % 2],
            trajectory=("figure8", "wave")[k % 2],
            seed=100 + k,
            duration=(8.0, 5.0)[k % 2],
        )
        for k in range(100 - len(batch))
    ]
    batch += [golden.build(f, sim)[1] for f in fillers]
    results = sim.fly_batch(batch)
    for flight, result in zip(same_vehicle, results):
        alone = golden.fly_alone(flight)
        assert np.array_equal(result.log.data, alone.data, equal_nan=True), flight.name
        assert result.status == alone.status
    assert [r.status.crashed for r in results[len(same_vehicle) :]] == [False] * len(fillers)


def test_a_flight_that_stops_early_sums_only_its_own_ticks():
    """A flight that crashes, meets a NaN from its controller or ends sooner than the flights
    beside it stops adding to its summary when it stops: in a batch with a longer flight, each
    summary is its own log reduced (ticks, counted ticks, MSE, largest error), as alone."""
    sim = Simulator()
    stopping = [f for f in golden.FLIGHTS if f.name in ("pid-crash", "nan-controller")]
    longer = golden.GoldenFlight("longer", "PID", seed=40, duration=6.0)
    shorter = golden.GoldenFlight("shorter", "PID", seed=41, duration=2.0)
    flights = [*stopping, shorter, longer]
    results = sim.fly_batch(
        [replace(golden.build(f, sim)[1], keep_log=True) for f in flights], transient=0.5
    )
    assert [r.status.crashed for r in results] == [True, True, False, False]
    for flight, result in zip(flights, results):
        log, summary = result.log, result.summary
        keep = log.t >= 0.5
        squared = ((log.p - log.p_d)[keep] ** 2).sum(axis=1)
        assert summary.ticks == len(log) and summary.counted == keep.sum(), flight.name
        assert summary.mse == pytest.approx(float(squared.mean()), rel=1e-12), flight.name
        assert summary.max_squared_error == pytest.approx(float(squared.max()), rel=1e-12)


class _SharedPID(BatchController):
    """A vectorised PID law (the library's, re-written here so that this test does not depend on
    how the library's controllers are built): one object flies every flight of its group."""

    name = "shared-PID"

    def __init__(self):
        w = 3.0
        self.kp, self.kd, self.ki = 3 * w * w, 3 * w, w**3

    def reset(self, n_flights):
        self.integral = np.zeros((n_flights, 2))

    def force(self, meas, ref):
        e, de = ref.p - meas.p, ref.v - meas.v
        self.integral = np.minimum(np.maximum(self.integral + e * meas.dt, -1.0), 1.0)
        return 0.041 * (
            ref.a + self.kp * e + self.kd * de + self.ki * self.integral + np.array([0.0, 9.81])
        )


@pytest.mark.parametrize("name", ["PID", "INDI", "NF-C", "HMAC", "oracle", "HMAC-ideal"])
def test_one_library_controller_flies_a_group_row_by_row(name):
    """One controller object for twelve flights of two paths and two worlds: each flight's log is
    its flight alone, bit for bit (the rows of a batch controller are independent)."""
    sim = Simulator()
    kinds = [
        golden.GoldenFlight(
            f"{name}-{k}",
            name,
            world=("benign", "crooked-plate")[k % 2],
            trajectory=("figure8", "wave")[k // 2 % 2],
            seed=k,
            duration=3.0,
        )
        for k in range(12)
    ]
    shared = golden.build(kinds[0], sim)[1].controller
    together = sim.fly_batch([replace(golden.build(k, sim)[1], controller=shared) for k in kinds])
    for kind, result in zip(kinds, together):
        alone_sim, alone = golden.build(kind)
        alone = replace(alone, controller=golden.build(kinds[0], alone_sim)[1].controller)
        assert np.array_equal(
            result.log.data, alone_sim.fly_batch([alone])[0].log.data, equal_nan=True
        ), kind.name


def test_one_controller_object_flies_a_group_row_by_row():
    sim = Simulator(Scenario("wind3", "type1"))
    path = make_trajectory("figure8")
    shared = _SharedPID()
    together = sim.fly_batch([Flight(shared, path, 3.0, seed, keep_log=True) for seed in range(5)])
    for seed, result in enumerate(together):
        alone = sim.fly(_SharedPID(), path, 3.0, seed)
        assert np.array_equal(result.log.data, alone.data, equal_nan=True)


def test_the_summary_is_the_log_reduced():
    sim = Simulator(Scenario("wind3", "type1"))
    result = sim.fly_batch(
        [Flight(_SharedPID(), make_trajectory("wave"), 4.0, 3, keep_log=True)], transient=1.0
    )[0]
    log, summary = result.log, result.summary
    keep = log.t >= 1.0
    error = (log.p - log.p_d)[keep]
    assert summary.counted == keep.sum() and summary.ticks == len(log)
    assert summary.mse == pytest.approx(float((error**2).sum(axis=1).mean()), rel=1e-12)
    assert summary.rms_error(1) == pytest.approx(
        float(np.sqrt(np.mean(error[:, 1] ** 2))), rel=1e-12
    )
    assert summary.max_squared_error == pytest.approx(
        float((error**2).sum(axis=1).max()), rel=1e-15
    )
    assert summary.force_squared_error is None  # this controller reports no estimate


def test_flights_of_different_lengths_end_on_time():
    sim = Simulator(Scenario("wind1", "type1"))
    shared = _SharedPID()
    results = sim.fly_batch(
        [Flight(shared, make_trajectory("hover"), d, 0, keep_log=True) for d in (0.5, 2.0, 1.0)]
    )
    assert [r.summary.ticks for r in results] == [50, 200, 100]
    assert [len(r.log) for r in results] == [50, 200, 100]
    assert not any(r.status.crashed for r in results)


@pytest.mark.parametrize(
    "bad, message",
    [
        (dict(duration=0.0), "duration must be positive"),
        (dict(duration=math.nan), "duration must be positive"),
        (dict(controller=object()), "reset\\(\\) and force"),
    ],
)
def test_bad_flights_are_refused_naming_the_problem(bad, message):
    flight = dict(controller=_SharedPID(), trajectory=make_trajectory("hover"), duration=1.0)
    flight.update(bad)
    with pytest.raises((ValueError, TypeError), match=message):
        Simulator().fly_batch([Flight(**flight)])


def test_a_batch_needs_flights_and_one_flight_controllers_fly_alone():
    with pytest.raises(ValueError, match="at least one Flight"):
        Simulator().fly_batch([])
    with pytest.raises(TypeError, match="not a Flight"):
        Simulator().fly_batch([("PID", "figure8")])

    class OneFlight:
        name = "one"

        def reset(self):
            pass

        def force(self, meas, ref):
            return np.array([0.0, 0.402])

    twice = OneFlight()
    path = make_trajectory("hover")
    with pytest.raises(ValueError, match="own instance"):
        Simulator().fly_batch([Flight(twice, path, 1.0, 0), Flight(twice, path, 1.0, 1)])
