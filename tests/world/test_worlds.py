"""The named worlds (issue 10): the benign world is the book's original world, bit for bit."""

import hashlib

import numpy as np
import pytest

from hmac_mini.control.factory import make_controller
from hmac_mini.flight.simulator import Simulator
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.world.environment import Environment, Scenario
from hmac_mini.world.worlds import DEFAULT_WORLD, WORLDS, world

# Digests of the environment's forces and truth split on 300 seeded random states, computed
# with the simulator as it was before the named worlds existed (commit dac05a2).
BEFORE_WORLDS = {
    ("type1", "wind3"): "c36021a18c379526", ("type1", "nowind"): "2632d56aa052a914",
    ("type2", "wind3"): "27f5140ae752444a", ("type2", "nowind"): "589eda1acf50354c",
    ("none", "wind3"): "b2647d15cabbc3d8", ("none", "nowind"): "22a31a62b8b6501f",
}
FLIGHT_BEFORE_WORLDS = "376969738cf5cf9e"  # NF-C, figure-8 in wind3, plate type 1, 10 s, seed 3


def environment_digest(scenario: Scenario) -> str:
    rng = np.random.default_rng(2024)
    env = Environment(scenario, 0.041, np.random.default_rng(1), np.random.default_rng(2))
    digest = hashlib.sha256()
    for _ in range(300):
        x, z = rng.uniform(-1.5, 1.5), rng.uniform(0.3, 2.0)
        vx, vz = rng.uniform(-1.5, 1.5, 2)
        theta, thrust = rng.uniform(-0.5, 0.5), rng.uniform(0.2, 0.7)
        out = env.evaluate(x, z, vx, vz, theta, thrust)
        digest.update(np.round(np.array(out + env.truth_m + env.truth_r, dtype=float), 12).tobytes())
        env.advance(0.01)
    return digest.hexdigest()[:16]


@pytest.mark.parametrize("plate, condition", sorted(BEFORE_WORLDS))
def test_default_scenario_forces_unchanged(plate, condition):
    assert environment_digest(Scenario(condition, plate)) == BEFORE_WORLDS[(plate, condition)]


@pytest.mark.parametrize("plate, condition", sorted(BEFORE_WORLDS))
def test_benign_world_is_the_original_world(plate, condition):
    assert DEFAULT_WORLD == "benign"
    scenario = world("benign").scenario(condition, plate)
    assert environment_digest(scenario) == BEFORE_WORLDS[(plate, condition)]


def test_benign_flight_unchanged():
    sim = Simulator(world("benign").scenario("wind3"))
    log = sim.fly(make_controller("NF-C"), make_trajectory("figure8"), 10.0, 3)
    assert log.data.shape == (1000, 34)
    assert hashlib.sha256(np.round(log.data, 9).tobytes()).hexdigest()[:16] == FLIGHT_BEFORE_WORLDS


def test_unknown_world_lists_the_valid_names():
    with pytest.raises(ValueError) as error:
        world("windy")
    for name in WORLDS:
        assert name in str(error.value)


def test_every_world_has_gains_and_the_benign_world_keeps_the_books():
    from hmac_mini.control.gains import ADAPTIVE_GAINS, adaptive_gains

    assert adaptive_gains("benign") is ADAPTIVE_GAINS
    for name in WORLDS:
        gains = adaptive_gains(name)
        assert gains.manageable == ADAPTIVE_GAINS.manageable and gains.feedback == ADAPTIVE_GAINS.feedback
    with pytest.raises(ValueError, match="benign"):
        adaptive_gains("windy")
