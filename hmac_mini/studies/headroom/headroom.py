"""A world's headroom: what a perfectly learned hierarchy could gain there (chapter 8).

    python -m hmac_mini.studies.headroom --world NAME [--quick] [--seeds N] [--duration S]
                                         [--jobs N] [--out DIR] [--overwrite]

Three structures (:data:`STRUCTURES`: NF-ideal, NF5-ideal, HMAC-ideal) fly the ideal features
of :mod:`hmac_mini.studies.headroom.ideal_features` with the world's gains, all on the composite
adaptation law of paper eqs. 6-8. :func:`headroom` flies them; :func:`summarise` gives the
headroom on each path, HMAC-ideal's MSE over that of the better one-block structure, paired by
flight seed. Writes ``headroom_<world>.json`` in ``--out`` (default ``<output>/headroom``);
refuses to replace one unless ``--overwrite``. Every world's headroom is frozen in
``frozen_headroom/`` (:mod:`hmac_mini.studies.headroom.results`, with the fingerprint of
:mod:`hmac_mini.studies.headroom.fingerprint`). Derived in chapter 8, 'Ideal features: what
the hierarchy could buy'.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from pathlib import Path

from hmac_mini.command_line import OneLineParser, add_flight_study_arguments
from hmac_mini.control.adaptive_controller import CompositeAdaptiveController
from hmac_mini.control.gains import AdaptiveGains, adaptive_gains
from hmac_mini.flight.simulator import FlightResult
from hmac_mini.paths import OutputFolderError, output_dir, prepare_folder
from hmac_mini.studies.fleet import ControllerRecipe, Plan, fly_plans
from hmac_mini.studies.headroom.fingerprint import world_fingerprint
from hmac_mini.studies.headroom.ideal_features import ideal_features
from hmac_mini.studies.headroom.representation import Joined
from hmac_mini.studies.headroom.results import (
    FORMAT,
    PATHS,
    STRUCTURES,
    summarise,
)
from hmac_mini.world.environment import Scenario
from hmac_mini.world.params import SensorParams
from hmac_mini.world.wind import TEST_CONDITION
from hmac_mini.world.worlds import World, world, world_names


@dataclass(frozen=True)
class HeadroomConfig:
    """Seeds, flight length and the skipped start-up transient. Full mode (:meth:`make`): 10
    seeds of 60 s, the first 5 s skipped; quick: 2 seeds of 12 s, 4 s skipped."""

    seeds: tuple[int, ...]
    duration: float
    transient: float
    condition: str = TEST_CONDITION

    @staticmethod
    def make(
        quick: bool, n_seeds: int | None = None, duration: float | None = None
    ) -> "HeadroomConfig":
        n = (2 if quick else 10) if n_seeds is None else int(n_seeds)
        duration = (12.0 if quick else 60.0) if duration is None else float(duration)
        transient = 4.0 if quick else 5.0
        if n < 2:
            raise ValueError(f"--seeds must be at least 2 (a paired interval needs two), got {n}")
        if duration <= transient:
            raise ValueError(
                f"--duration must exceed the {transient} s start-up transient, got {duration}"
            )
        return HeadroomConfig(tuple(range(n)), duration, transient)


def ideal_controller(
    structure: str, features: dict, gains: AdaptiveGains, sensors: SensorParams = SensorParams()
) -> CompositeAdaptiveController:
    """One of :data:`STRUCTURES`, built on the composite law with the given gains; its label
    noise R is computed from ``sensors``."""
    phi_m, phi_r = features["phi_m"], features["phi_r"]
    if structure == "NF-ideal":
        blocks, gain_blocks = [phi_m], [gains.manageable]
    elif structure == "NF5-ideal":
        blocks, gain_blocks = [Joined(phi_m, phi_r)], [gains.manageable]
    elif structure == "HMAC-ideal":
        blocks, gain_blocks = [phi_m, phi_r], [gains.manageable, gains.latent]
    else:
        raise ValueError(f"unknown structure {structure!r}; valid: {', '.join(STRUCTURES)}")
    return CompositeAdaptiveController(
        blocks, gain_blocks, name=structure, gains=gains, sensors=sensors
    )


def build_ideal_controller(
    simulator,
    structure: str,
    features: dict,
    gains: AdaptiveGains,
    sensors: SensorParams = SensorParams(),
) -> CompositeAdaptiveController:
    """:func:`ideal_controller` as a :class:`~hmac_mini.studies.fleet.ControllerRecipe` builds it
    in a worker (the simulator is not needed)."""
    return ideal_controller(structure, features, gains, sensors)


def ideal_recipe(
    structure: str,
    features: dict,
    gains: AdaptiveGains,
    key: Hashable,
    sensors: SensorParams = SensorParams(),
) -> ControllerRecipe:
    """The picklable recipe of one of :data:`STRUCTURES` with these features, gains and label
    noise. ``key`` names the features and gains (a world's name, a regime point): flights with
    the same structure and key fly with one controller object, one row each."""
    return ControllerRecipe(
        (structure, key),
        build_ideal_controller,
        {"structure": structure, "features": features, "gains": gains, "sensors": sensors},
    )


def world_recipes(
    the_world: World, gains: AdaptiveGains | None = None
) -> dict[str, ControllerRecipe]:
    """Per structure, its recipe in ``the_world``: the world's ideal features, and its gains
    (:func:`~hmac_mini.control.gains.adaptive_gains`) unless ``gains`` are given."""
    gains = adaptive_gains(the_world.name) if gains is None else gains
    features = ideal_features(the_world)
    return {s: ideal_recipe(s, features, gains, (the_world, gains)) for s in STRUCTURES}


def flight_record(plan: Plan, result: FlightResult) -> dict:
    """One flight's record: the MSE of the true position over t >= the transient the flights
    were flown with (None if it crashed)."""
    crashed = bool(result.status.crashed)
    return {
        "controller": plan.controller.options["structure"],
        "scenario": plan.trajectory,
        "seed": int(plan.seed),
        "crashed": crashed,
        "mse_m2": None if crashed else result.summary.mse,
    }


def fly_records(
    plans: Sequence[Plan], config: HeadroomConfig, jobs: int | None = None
) -> list[dict]:
    """Fly ``plans`` (:func:`~hmac_mini.studies.fleet.fly_plans`, ``config``'s transient); one
    record each, in order."""
    plans = list(plans)
    return [flight_record(p, r) for p, r in zip(plans, fly_plans(plans, jobs, config.transient))]


def fly_structure(
    structure: str,
    scenario: Scenario,
    features: dict,
    gains: AdaptiveGains,
    path: str,
    seed: int,
    config: HeadroomConfig,
    sensors: SensorParams = SensorParams(),
) -> dict:
    """One flight's record (:func:`flight_record`), flown here: ``structure`` with these
    features and gains along ``path`` in ``scenario``."""
    recipe = ideal_recipe(structure, features, gains, "given", sensors)
    return fly_records(
        [Plan(recipe, path, scenario, seed, config.duration, sensors)], config, jobs=1
    )[0]


def fly_ideal(
    structure: str,
    the_world: World,
    path: str,
    seed: int,
    config: HeadroomConfig,
    gains: AdaptiveGains | None = None,
) -> dict:
    """One flight of ``structure`` in ``the_world`` with its ideal features and gains, flown
    here; the record the study keeps of it, bit for bit."""
    if structure not in STRUCTURES:
        raise ValueError(f"unknown structure {structure!r}; valid: {', '.join(STRUCTURES)}")
    plan = Plan(
        world_recipes(the_world, gains)[structure],
        path,
        the_world.scenario(config.condition),
        seed,
        config.duration,
    )
    return fly_records([plan], config, jobs=1)[0]


def headroom_plans(world_name: str, config: HeadroomConfig) -> list[Plan]:
    """Every flight of a world's headroom: path x structure x seed, in that order."""
    the_world = world(world_name)
    recipes, scenario = world_recipes(the_world), the_world.scenario(config.condition)
    return [
        Plan(recipes[s], path, scenario, seed, config.duration)
        for path in PATHS
        for s in STRUCTURES
        for seed in config.seeds
    ]


def headroom(world_name: str, config: HeadroomConfig, jobs: int | None = None) -> dict:
    """Fly every structure x path x seed in ``world_name`` (``jobs`` worker processes, default
    the machine's cores; 1: here); the records and the paired ratios.

    Flights are the experiment's (chapter 7): the test condition wind3, the figure-8 and the
    wave, the MSE of the true position after a start-up transient. Every flight goes through
    :func:`hmac_mini.studies.fleet.fly_plans`: lockstep batches over the worker processes, each
    structure of a world one controller object with one row per flight; the MSE is the
    flight's :class:`~hmac_mini.flight.records.FlightSummary`, summed tick by tick."""
    the_world = world(world_name)
    records = fly_records(headroom_plans(world_name, config), config, jobs)
    return {
        "format": FORMAT,
        "world": the_world.name,
        "world_summary": the_world.summary,
        "world_fingerprint": world_fingerprint(world_name),
        "condition": config.condition,
        "seeds": list(config.seeds),
        "duration_s": config.duration,
        "transient_s": config.transient,
        "records": records,
        "summary": summarise(records),
    }


def describe(results: dict) -> str:
    """A few lines for the terminal: the headroom per path with its interval."""
    lines = [
        f"world {results['world']}: {len(results['seeds'])} seeds x {results['duration_s']:g} s, "
        f"{results['condition']}, error after {results['transient_s']:g} s"
    ]
    for path, s in results["summary"].items():
        mse = ", ".join(
            f"{k} {1e6 * v:.3f}" if v is not None else f"{k} crash"
            for k, v in s["geometric_mean_mse_m2"].items()
        )
        h = s["headroom"]
        interval = "" if h is None or h["low"] is None else f" [{h['low']:.3f}, {h['high']:.3f}]"
        head = "none (crashes)" if h is None else f"{h['geometric_mean']:.3f}{interval}"
        lines.append(
            f"  {path}: MSE [mm^2] {mse}; headroom HMAC-ideal/{s['better_one_block']} = {head}"
        )
    return "\n".join(lines)


def prepare_study(args, default_folder: str, file_name: str) -> tuple[HeadroomConfig, Path] | None:
    """The shared checks of the headroom and regime commands: the flight settings, the job count
    and the results file (never replaced without ``--overwrite``). Prints the problem and
    returns None when one fails (the command then exits with 2)."""
    try:
        config = HeadroomConfig.make(args.quick, args.seeds, args.duration)
        if args.jobs < 1:
            raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
        folder = prepare_folder(args.out) if args.out is not None else output_dir(default_folder)
    except (ValueError, OutputFolderError) as error:
        print(f"error: {error}", file=sys.stderr)
        return None
    target = folder / file_name
    if target.exists() and not args.overwrite:
        print(f"error: {target} exists; pass --overwrite or another --out", file=sys.stderr)
        return None
    return config, target


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog="python -m hmac_mini.studies.headroom", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--world", default="benign", help=f"one of: {', '.join(world_names())}")
    add_flight_study_arguments(parser, "2 seeds of 12 s (a smoke test)")
    args = parser.parse_args(argv)
    if args.world not in world_names():
        print(
            f"error: unknown world {args.world!r}; valid: {', '.join(world_names())}",
            file=sys.stderr,
        )
        return 2
    prepared = prepare_study(args, "headroom", f"headroom_{args.world}.json")
    if prepared is None:
        return 2
    config, target = prepared
    results = headroom(args.world, config, args.jobs)
    target.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    print(describe(results))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
