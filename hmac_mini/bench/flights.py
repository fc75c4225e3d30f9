"""The closed loop's speed per controller, as a multiple of real time, all in one run.

The book's studies are flights (Table I, the training-seed study, the headroom and the
regime map), so the simulator's speed with each controller is the book's speed. Every
controller flies the same flight: the crooked-plate world's figure-8 in wind3 (the world's
test plate, Table I's "figure8" scenario in the world of chapter 7's main table), the same
duration and seed, through the very functions the studies call:
:func:`hmac_mini.studies.experiment.protocol.fly` for PID, INDI, NF-C, NF, HMAC, NF5 and the oracle,
:func:`hmac_mini.studies.headroom.headroom.fly_ideal` for NF-ideal, NF5-ideal and HMAC-ideal (the
ideal features of :func:`hmac_mini.studies.headroom.ideal_features.ideal_features`, which the
headroom and the regime map fly). So a figure includes building the simulator and the
controller and the flight's record, as a study's flight does.

The learned controllers fly networks of the book's sizes (paper Sec. IV-C; NF5's phi_m has
:attr:`hmac_mini.studies.book.models.BookModelsConfig.wide_dim` outputs, as DAIML builds it)
with their initial weights from a fixed seed, untrained: the cost of a forward pass does not
depend on the weights' values, and nothing is trained or loaded. A flight that crashes ends
early and would look fast, so every record says whether its flight completed.

Each controller's figure is the best (smallest) wall time of ``repeats`` flights, the
controllers taking turns round by round so that all meet the same machine conditions. The
ratio to PID is a ratio within one run, the only kind of figure worth comparing on a shared
machine.
"""

from __future__ import annotations

import time

from hmac_mini.data.residual import D_IN
from hmac_mini.learning.features import (PHI_M_CONSTANT, PHI_M_HIDDEN, FeatureNet, NumpyFeatures,
                                         make_phi_m, make_phi_r)
from hmac_mini.studies.book.models import FULL as BOOK_MODELS
from hmac_mini.studies.experiment.protocol import SCENARIOS, ExperimentConfig, fly
from hmac_mini.studies.headroom.headroom import STRUCTURES, HeadroomConfig, fly_ideal
from hmac_mini.world.worlds import world

WORLD = "crooked-plate"
SCENARIO = "figure8"
EXPERIMENT_CONTROLLERS = ("PID", "INDI", "NF-C", "NF", "HMAC", "NF5", "oracle")
"""Flown by the experiment's :func:`~hmac_mini.studies.experiment.protocol.fly`."""
IDEAL_CONTROLLERS = STRUCTURES
"""Flown by the headroom's :func:`~hmac_mini.studies.headroom.headroom.fly_ideal`."""
CONTROLLERS = EXPERIMENT_CONTROLLERS + IDEAL_CONTROLLERS


def untrained_features(seed: int = 0) -> dict[str, dict[str, NumpyFeatures]]:
    """Networks of the book's sizes with fixed initial weights, in the experiment's layout."""
    wide = FeatureNet(D_IN, PHI_M_HIDDEN, BOOK_MODELS.wide_dim, seed + 3, constant_feature=PHI_M_CONSTANT)
    hmac = {"phi_m": NumpyFeatures(make_phi_m(D_IN, seed + 1)), "phi_r": NumpyFeatures(make_phi_r(D_IN, seed + 2))}
    return {"NF": {"phi_m": NumpyFeatures(make_phi_m(D_IN, seed))}, "HMAC": hmac,
            "NF5": {"phi_m": NumpyFeatures(wide)}, "HMAC-phi_m": {"phi_m": hmac["phi_m"]}}


def _flight(controller: str, duration: float, seed: int, features: dict):
    """A zero-argument function flying ``controller`` once; it returns whether it completed."""
    if controller in IDEAL_CONTROLLERS:
        config = HeadroomConfig(seeds=(seed,), duration=duration, transient=0.0)
        the_world = world(WORLD)
        return lambda: not fly_ideal(controller, the_world, SCENARIO, seed, config)["crashed"]
    config = ExperimentConfig(quick=True, seeds=(seed,), duration=duration, transient=0.0, showcase_seed=seed)
    return lambda: not fly(controller, SCENARIOS[SCENARIO], seed, config, features, world=WORLD).record["crashed"]


def controller_speeds(duration: float = 20.0, repeats: int = 3, seed: int = 0,
                      controllers=CONTROLLERS) -> dict[str, dict]:
    """Per controller: best-of-``repeats`` wall time of one ``duration`` s flight, its multiple
    of real time, its wall time over PID's, and whether every flight completed."""
    if repeats < 1 or duration <= 0:
        raise ValueError(f"need repeats >= 1 and duration > 0, got {repeats} and {duration}")
    if "PID" not in controllers:
        raise ValueError("the figures are ratios to PID: include it")
    features = untrained_features(seed)
    flights = {c: _flight(c, duration, seed, features) for c in controllers}
    best = {c: float("inf") for c in controllers}
    completed = {c: True for c in controllers}
    for _ in range(repeats):
        for c, flight in flights.items():
            start = time.perf_counter()
            done = flight()
            best[c] = min(best[c], time.perf_counter() - start)
            completed[c] &= done
    return {c: {"wall_s": best[c], "x_realtime": duration / best[c], "time_over_pid": best[c] / best["PID"],
                "completed": completed[c]} for c in controllers}


def run(quick: bool = False) -> dict:
    """The flat figures ``python -m hmac_mini.bench`` prints in its "flights" section."""
    duration, repeats = (4.0, 2) if quick else (20.0, 3)
    speeds = controller_speeds(duration, repeats)
    figures = {"world": WORLD, "scenario": f"{SCENARIO} (wind3)", "flight_s": duration, "best_of": repeats}
    for c, s in speeds.items():
        figures[f"{c}_x_realtime"] = s["x_realtime"]
        figures[f"{c}_time_over_pid"] = s["time_over_pid"]
    figures["all_completed"] = all(s["completed"] for s in speeds.values())
    return figures


def seconds_per_simulated_second(figures: dict) -> dict[str, float]:
    """From :func:`run`'s figures: the wall seconds one simulated second costs, per controller."""
    return {c: 1.0 / figures[f"{c}_x_realtime"] for c in CONTROLLERS if f"{c}_x_realtime" in figures}
