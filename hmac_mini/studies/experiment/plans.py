"""The Table I experiment's flights as :class:`hmac_mini.studies.fleet.Plan` s: how a worker builds
each controller, one plan per flight, and the runner with the experiment's transient and
force-error filter. Light on purpose: a spawned flight worker imports this module (the recipes'
``build``), not the protocol with its statistics, pictures and reports."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from hmac_mini.control.factory import make_controller
from hmac_mini.control.gains import adaptive_gains
from hmac_mini.flight.simulator import Simulator
from hmac_mini.studies.experiment.force_error_response import estimate_error_filter
from hmac_mini.studies.experiment.scenarios import (ADAPTIVE, DIAGNOSTIC_CONTROLLERS, LEARNED, ExperimentConfig,
                                                   ExperimentScenario)
from hmac_mini.studies.fleet import ControllerRecipe, Plan, fly_plans
from hmac_mini.world.params import RateParams, SensorParams
from hmac_mini.world.worlds import DEFAULT_WORLD


def build_controller(simulator: Simulator, *, controller: str, world: str = DEFAULT_WORLD,
                     sensors: SensorParams = SensorParams(), features: Mapping | None = None):
    """The experiment's ``controller`` (a name of :data:`ALL_CONTROLLERS`), built where it flies
    (a :class:`hmac_mini.studies.fleet.ControllerRecipe`'s ``build``): the adaptive ones with the
    world's gains (:func:`hmac_mini.control.gains.adaptive_gains`) and the label noise of
    ``sensors``, the learned ones on ``features``, the oracle on ``simulator``'s truth probe."""
    law = DIAGNOSTIC_CONTROLLERS[controller][0] if controller in DIAGNOSTIC_CONTROLLERS else controller
    options = {"sensors": sensors, "gains": adaptive_gains(world)} if controller in ADAPTIVE else {}
    c = make_controller(law, features=features if controller in LEARNED else None,
                        truth=simulator.truth_probe() if controller == "oracle" else None, **options)
    c.name = controller
    return c


def controller_recipe(controller: str, features: Mapping[str, Mapping], world: str = DEFAULT_WORLD,
                      sensors: SensorParams = SensorParams(), tag=None) -> ControllerRecipe:
    """How a worker builds ``controller`` (:func:`build_controller`); a learned controller's
    features (``features[controller]``) travel in the recipe. Flights with equal recipes fly on
    one controller object: the group is the controller, the world, the sensors an adaptive
    controller is told and ``tag``, which a caller flying several feature sets of one controller
    must tell apart (the training-seed study tags each set)."""
    options: dict = {"controller": controller, "world": world}
    adaptive = controller in ADAPTIVE
    if adaptive:
        options["sensors"] = sensors
    if controller in LEARNED:
        options["features"] = features[controller]
    return ControllerRecipe((tag, controller, world, sensors if adaptive else None), build_controller, options)


def flight_plan(controller: str, spec: ExperimentScenario, seed: int, config: ExperimentConfig,
                features: Mapping[str, Mapping], world: str = DEFAULT_WORLD, keep_log: bool = False,
                tag=None) -> Plan:
    """One flight of the experiment: ``controller`` through ``spec`` in ``world`` with ``seed``."""
    return Plan(controller_recipe(controller, features, world, spec.sensors, tag), spec.trajectory,
                spec.scenario(world), int(seed), config.duration, spec.sensors, keep_log)


def fly_experiment_plans(plans: Sequence[Plan], config: ExperimentConfig, jobs: int = 1) -> list:
    """:func:`hmac_mini.studies.fleet.fly_plans` with the experiment's transient and the
    force-error filter (:func:`estimate_error_filter`): one FlightResult per plan, in order."""
    return fly_plans(plans, jobs, transient=config.transient,
                     error_filter=estimate_error_filter(RateParams().control_dt))
