"""The full-mode book's budget: how much work each study is, and an estimate of its wall time.

The work is *counted* from the code's own settings, never typed in here, so the count follows
the code when a setting changes (:func:`book_plan`: the datasets, the trainings, Table I, the
training seeds, the headroom and the regime map). Its unit costs are measured in the same run:
a flight's from :mod:`hmac_mini.bench.flights` (:data:`COST_AS`, :data:`IDEAL_COST`), a
training's per model of a lockstep group (:func:`training_unit_costs`, scaled to the schedule's
caps by :func:`model_estimates`). :func:`estimate` spreads each study over the machine's worker
processes; :func:`run` gives the figures ``python -m hmac_mini.bench`` prints in its "budget"
section. Everything here is an estimate from this run's unit costs on this machine: a busy
machine inflates every figure, the ratios between studies less so.
"""

from __future__ import annotations

import time
from dataclasses import replace

from hmac_mini.control.factory import CONTROLLER_NAMES
from hmac_mini.data.synthetic import TwoSourceSpec, two_source_flights
from hmac_mini.learning.lockstep import (
    DAIMLTask,
    SSMLTask,
    train_daiml_lockstep,
    train_ssml_lockstep,
)
from hmac_mini.parallel import default_jobs
from hmac_mini.studies.book import datasets as book_data
from hmac_mini.studies.book.models import (
    FULL,
    MODEL_NAMES,
    QUICK,
    SAMPLE_RATE_HZ,
    BookModelsConfig,
    single_thread,
    validation_split,
)
from hmac_mini.studies.book.training import LOCKSTEP_MODELS, group_sizes
from hmac_mini.studies.experiment import training_seeds
from hmac_mini.studies.experiment.protocol import (
    ALL_CONTROLLERS,
    SCENARIO_NAMES,
    TABLE_I_WORLD,
    default_config,
)
from hmac_mini.studies.headroom.headroom import STRUCTURES, HeadroomConfig
from hmac_mini.studies.headroom.results import PATHS as HEADROOM_PATHS
from hmac_mini.studies.regime import regime_map as regime

TABLE_I_PLAN = {"benign": ALL_CONTROLLERS, TABLE_I_WORLD: CONTROLLER_NAMES + ("NF5",)}
"""Chapter 7's Table I runs: every controller with both diagnostics in the benign
world, and the six with NF5 in the world of the main table."""

COST_AS = {"HMAC-phi_m": "NF"}
"""Controllers costed as another of :mod:`hmac_mini.bench.flights`: HMAC-phi_m flies Neural-Fly's
law on a 3-feature phi_m."""
IDEAL_COST = {"NF": "NF-ideal", "NF5": "NF5-ideal", "HMAC": "HMAC-ideal"}
"""The training-seed study's ideal flights, costed as the headroom's structures."""

STUDIES = ("datasets", "table_I", "training_seeds", "headroom", "regime")


def _add(seconds: dict, kind: str, simulated_s: float) -> None:
    kind = COST_AS.get(kind, kind)
    seconds[kind] = seconds.get(kind, 0.0) + simulated_s


def _study(flights: list[tuple[str, float]]) -> dict:
    """{"flights": n, "simulated_s": {controller: seconds}} from (controller, seconds) pairs."""
    seconds: dict[str, float] = {}
    for kind, duration in flights:
        _add(seconds, kind, duration)
    return {"flights": len(flights), "simulated_s": seconds}


def training_shape(quick: bool = False) -> dict:
    """The training set's shape (full mode unless ``quick``): flights per condition, conditions,
    samples per flight, and how many of them train (the rest validate), from book_data's and
    book_models' rules."""
    spec = book_data._spec("training", quick=quick)
    samples = int(round(spec["duration"] * SAMPLE_RATE_HZ))
    flights = _synthetic(len(spec["conditions"]), len(spec["trajectories"]), 1.0)
    fit, validation = validation_split(flights)
    return {
        "conditions": len(spec["conditions"]),
        "flights_per_condition": len(spec["trajectories"]),
        "samples_per_flight": samples,
        "fit_flights": len(fit),
        "validation_flights": len(validation),
    }


def book_plan(training_seeds_per_world: int | None = None) -> dict:
    """The full-mode book's work: the trainings and every study's flights (with
    ``training_seeds_per_world`` in the training-seed study instead of its own number;
    ``book_plan(10)`` gives the figures ``..._at_10_seeds``).

    * **datasets** (:mod:`hmac_mini.studies.book.datasets`): per world of the training-seed
      study, the training and the held-out PID flights (their conditions x paths x duration);
    * **trainings** (:mod:`hmac_mini.studies.book.models`,
      :mod:`hmac_mini.studies.experiment.training_seeds`): worlds x training seeds x the three
      models (NF, NF5, HMAC); seed 0 of each world is the book's model set, which Table I flies;
    * **Table I** (:mod:`hmac_mini.studies.experiment.protocol`): per world of
      :data:`TABLE_I_PLAN`, its controllers x the four scenarios x the full-mode seeds, each
      flight of the full-mode length;
    * **training seeds**: the study's own tasks, worlds x (training seeds + the ideal features)
      x NF, NF5, HMAC x its two paths x its flight seeds;
    * **headroom** (:mod:`hmac_mini.studies.headroom.headroom`; its results are frozen, so this
      is the cost of flying them again): per world, the three ideal structures x two paths x
      its seeds;
    * **regime map** (:mod:`hmac_mini.studies.regime.regime_map`): the full map's points x
      structures x paths x seeds.

    Not counted: the chapters' own smaller flights (e.g. chapter 7's velocity-noise study), the
    recordings, the representation tables, and the chapters' rendering."""
    worlds = training_seeds.WORLD_NAMES
    seed_settings = training_seeds.study_settings(
        quick=False, training_seeds=training_seeds_per_world
    )
    n_training_seeds = len(seed_settings["training_seeds"])

    datasets = []
    for _ in worlds:
        for name in ("training", "heldout"):
            spec = book_data._spec(name, quick=False)
            datasets += [("PID", spec["duration"])] * (
                len(spec["conditions"]) * len(spec["trajectories"])
            )

    table = default_config(quick=False)
    table_i = [
        (c, table.duration)
        for w, controllers in TABLE_I_PLAN.items()
        for c in controllers
        for _ in SCENARIO_NAMES
        for _ in table.seeds
    ]

    flown = seed_settings["config"]
    seeds_flights = []
    for _ in worlds:
        for s in (*seed_settings["training_seeds"], training_seeds.IDEAL):
            for c in training_seeds.CONTROLLERS:
                kind = IDEAL_COST[c] if s == training_seeds.IDEAL else c
                seeds_flights += [(kind, flown.duration)] * (
                    len(training_seeds.PATHS) * len(flown.seeds)
                )

    head = HeadroomConfig.make(quick=False)
    headroom = [
        (s, head.duration)
        for _ in worlds
        for s in STRUCTURES
        for _ in HEADROOM_PATHS
        for _ in head.seeds
    ]
    regime_flights = [
        (s, head.duration)
        for _ in regime.points(quick=False)
        for s in regime.STRUCTURES
        for _ in regime.PATHS
        for _ in head.seeds
    ]

    return {
        "worlds": list(worlds),
        "trainings": {
            "sets": [(w, s) for w in worlds for s in seed_settings["training_seeds"]],
            "models": list(MODEL_NAMES),
            "count": len(worlds) * n_training_seeds * len(MODEL_NAMES),
        },
        "studies": {
            "datasets": _study(datasets),
            "table_I": _study(table_i),
            "training_seeds": _study(seeds_flights),
            "headroom": _study(headroom),
            "regime": _study(regime_flights),
        },
    }


def _synthetic(n_conditions: int, per_condition: int, duration_s: float):
    return two_source_flights(
        TwoSourceSpec(
            n_conditions=n_conditions,
            flights_per_condition=per_condition,
            duration_s=duration_s,
            dt=1.0 / SAMPLE_RATE_HZ,
        )
    )


def synthetic_training_set(quick: bool, duration_s: float):
    """Synthetic flights (:mod:`hmac_mini.data.synthetic`) of the training set's shape (full mode
    unless ``quick``: as many flights, at the book's 100 Hz) but ``duration_s`` long, split by
    the book's validation rule: (fit flights, validation flights)."""
    shape = training_shape(quick)
    return validation_split(
        _synthetic(shape["conditions"], shape["flights_per_condition"], duration_s)
    )


def training_unit_costs(
    epochs: int = 20,
    ssml_steps: int = 200,
    quick: bool = False,
    repeats: int = 2,
    models_at_once: int = LOCKSTEP_MODELS,
) -> dict:
    """Seconds per model per DAIML epoch (NF's and NF5's networks) and per SSML step (HMAC's
    phi_r) when ``models_at_once`` models train in lockstep, as the book trains them
    (:mod:`hmac_mini.studies.book.training`), on a short run with the full-mode settings and the
    full training set's shape, the best of ``repeats`` runs; ``quick``: quick mode's settings
    and shape instead.

    The book trains the same model of all its sets together,
    :data:`hmac_mini.studies.book.training.LOCKSTEP_MODELS` at a time in lockstep
    (:mod:`hmac_mini.learning.lockstep`), so both costs are per model of such a group, with the
    book's learner settings (:data:`hmac_mini.studies.book.models.FULL`), one torch thread as
    the book trains, on synthetic flights (:mod:`hmac_mini.data.synthetic`) of the training
    set's shape: as many flights, split by the same validation rule, at the book's 100 Hz.

    * a DAIML epoch is one step per training flight on fixed-size batches, plus a validation
      check every ``validate_every`` epochs, so its cost does not depend on the flights' length:
      measured over ``epochs`` epochs (whole checks included);
    * an SSML pass at stride 1 is one step per window position, each step over all flights at
      once: the cost per step is measured over ``ssml_steps`` steps on flights cut to a few
      hundred window positions.

    The same scaling with quick mode's settings (``training_unit_costs(quick=True)``,
    ``model_estimates(..., config=QUICK)``) can be held against a real quick-mode training of
    one set, which is short."""
    config = QUICK if quick else FULL
    daiml = config.daiml_alone
    if (
        epochs < 1
        or epochs % daiml.validate_every
        or ssml_steps < 1
        or repeats < 1
        or models_at_once < 1
    ):
        raise ValueError(
            f"epochs must be a positive multiple of {daiml.validate_every} (whole validation "
            f"checks), ssml_steps, repeats and models_at_once positive; got {epochs}, "
            f"{ssml_steps}, {repeats}, {models_at_once}"
        )
    enough = (daiml.adapt_batch + daiml.train_batch) * 4 / SAMPLE_RATE_HZ  # pools of a few batches
    fit, validation = synthetic_training_set(quick, enough)
    ssml = replace(config.hierarchical.ssml, passes=1, stride=1)
    ssml_fit, _ = synthetic_training_set(quick, (ssml.window + ssml_steps - 1) / SAMPLE_RATE_HZ)
    seeds = range(models_at_once)
    out, steps = {}, 0
    with single_thread():
        train_daiml_lockstep(
            [DAIMLTask(fit, validation=validation)], replace(daiml, epochs=1, patience=None)
        )  # warm-up
        for _ in range(repeats):  # best of: the least disturbed by other processes
            for key, learner in (
                ("daiml_epoch_s", daiml),
                ("daiml_wide_epoch_s", config.daiml_wide),
            ):
                start = time.perf_counter()
                train_daiml_lockstep(
                    [DAIMLTask(fit, validation=validation, seed=s) for s in seeds],
                    replace(learner, epochs=epochs, patience=None),
                )
                seconds = (time.perf_counter() - start) / (epochs * models_at_once)
                out[key] = min(out.get(key, float("inf")), seconds)
            start = time.perf_counter()
            steps = len(
                train_ssml_lockstep([SSMLTask(ssml_fit, seed=s) for s in seeds], ssml)[
                    0
                ].history.step_loss
            )
            seconds = (time.perf_counter() - start) / (steps * models_at_once)
            out["ssml_step_s"] = min(out.get("ssml_step_s", float("inf")), seconds)
    out.update(
        epochs_timed=epochs, ssml_steps_timed=steps, best_of=repeats, models_at_once=models_at_once
    )
    return out


def model_estimates(
    units: dict, shape: dict | None = None, config: BookModelsConfig = FULL
) -> dict[str, float]:
    """Seconds to train each model at the caps of ``config``: NF and NF5 their DAIML epochs, HMAC
    the schedule's DAIML epochs and its SSML passes over flights of the shape's length (per model,
    at the units' cost: in lockstep with ``units["models_at_once"]`` models, if measured so).

    The epochs are the schedule's *caps*: DAIML stops early on its validation flights, so the
    estimate is an upper bound, not a prediction; the bookkeeping around the learners
    (normalisation, the hierarchical rounds' least-squares fits, saving) is left out."""
    shape = training_shape() if shape is None else shape
    h = config.hierarchical
    steps_per_pass = len(range(0, shape["samples_per_flight"] - h.ssml.window + 1, h.ssml.stride))
    passes = h.rounds * h.passes_per_round
    return {
        "NF": config.daiml_alone.epochs * units["daiml_epoch_s"],
        "NF5": config.daiml_wide.epochs * units["daiml_wide_epoch_s"],
        "HMAC": config.daiml_epochs * units["daiml_epoch_s"]
        + passes * steps_per_pass * units["ssml_step_s"],
    }


def greedy_makespan(durations: list[float], workers: int) -> float:
    """Wall time of jobs handed out longest first, each to the worker that frees up first."""
    loads = [0.0] * max(1, workers)
    for d in sorted(durations, reverse=True):
        loads[loads.index(min(loads))] += d
    return max(loads)


def default_workers() -> int:
    """Worker processes of the studies on this machine: its cores, every study's default
    ``--jobs``."""
    return default_jobs()


def training_groups(
    plan: dict, models: dict[str, float], size: int = LOCKSTEP_MODELS
) -> list[float]:
    """Seconds of each lockstep group the plan's trainings make
    (:func:`hmac_mini.studies.book.training.lockstep_groups`: one model of every set, the worlds'
    flights having one shape, in groups of at most ``size``), each the sum of its models' ``models``
    seconds (per model, in lockstep)."""
    n_sets = len(plan["trainings"]["sets"])
    return [
        n * models[name] for name in plan["trainings"]["models"] for n in group_sizes(n_sets, size)
    ]


def estimate(
    plan: dict,
    flight_cost: dict[str, float],
    models: dict[str, float],
    workers: int,
    training_workers: int | None = None,
) -> dict:
    """Per study its flights, simulated hours and estimated wall minutes; the trainings' too.

    ``flight_cost``: wall seconds per simulated second per controller; ``models``: seconds per
    model of each kind trained in lockstep (:func:`model_estimates`); the trainings' lockstep
    groups go longest first to ``training_workers`` processes (default ``workers``).

    A flight costs its simulated seconds times the wall seconds per simulated second of its
    controller on one core, flown in a lockstep batch as the studies fly it
    (:func:`hmac_mini.studies.fleet.fly_plans`), from :mod:`hmac_mini.bench.flights` (its batch
    of :data:`hmac_mini.bench.flights.BUDGET_BATCH` flights sharing one controller, the
    crooked-plate figure-8 in wind3; the benign world and the regime map's shaped force are
    taken to cost the same). The headroom and the regime map are costed as batched too, which
    they are once they fly through the fleet runner like the Table I family. HMAC-phi_m flies
    Neural-Fly's law on a 3-feature phi_m and is costed as NF (:data:`COST_AS`); the
    training-seed study's ideal flights are costed as the headroom's NF-ideal, NF5-ideal and
    HMAC-ideal (:data:`IDEAL_COST`), the same laws on the same features.

    Flights spread over the ``workers`` as a perfect share, one lockstep batch per worker;
    trainings over :func:`hmac_mini.parallel.run_tasks`'s processes, their lockstep groups as
    the longest-first greedy schedule (:func:`greedy_makespan`) that
    :func:`hmac_mini.studies.book.training.train_missing` follows (HMAC first)."""
    out = {}
    for name, study in plan["studies"].items():
        missing = sorted(set(study["simulated_s"]) - set(flight_cost))
        if missing:
            raise ValueError(
                f"no measured cost for {', '.join(missing)}; add it to hmac_mini.bench.flights"
            )
        wall = sum(s * flight_cost[k] for k, s in study["simulated_s"].items()) / workers
        out[name] = {
            "flights": study["flights"],
            "simulated_h": sum(study["simulated_s"].values()) / 3600,
            "wall_min": wall / 60,
        }
    groups = training_groups(plan, models)
    out["trainings"] = {
        "count": plan["trainings"]["count"],
        "groups": len(groups),
        "wall_min": greedy_makespan(groups, training_workers or workers) / 60,
    }
    return out


def run(quick: bool = False, flight_figures: dict | None = None) -> dict:
    """The flat figures ``python -m hmac_mini.bench`` prints in its "budget" section.

    ``flight_figures``: the "flights" section of the same run (measured here if not given)."""
    from hmac_mini.bench import flights

    if flight_figures is None:
        flight_figures = flights.run(quick=quick)
    units = training_unit_costs(epochs=5 if quick else 20, ssml_steps=40 if quick else 200)
    shape = training_shape()
    models = model_estimates(units, shape)
    workers, training_workers = default_workers(), default_jobs()
    cost = flights.seconds_per_simulated_second(flight_figures)
    est = estimate(book_plan(), cost, models, workers, training_workers)
    figures = {
        "workers": workers,
        "training_workers": training_workers,
        "training_fit_flights": shape["fit_flights"],
        "training_models_at_once": units["models_at_once"],
        "daiml_epoch_s": units["daiml_epoch_s"],
        "daiml_nf5_epoch_s": units["daiml_wide_epoch_s"],
        "ssml_step_s": units["ssml_step_s"],
    }
    figures.update({f"train_{name}_at_caps_min": s / 60 for name, s in models.items()})
    figures["trainings"] = est["trainings"]["count"]
    figures["training_groups"] = est["trainings"]["groups"]
    figures["trainings_wall_est_min"] = est["trainings"]["wall_min"]
    for name in STUDIES:
        figures[f"{name}_flights"] = est[name]["flights"]
        figures[f"{name}_simulated_h"] = est[name]["simulated_h"]
        figures[f"{name}_wall_est_min"] = est[name]["wall_min"]
    figures["book_wall_est_h"] = (
        est["trainings"]["wall_min"] + sum(est[n]["wall_min"] for n in STUDIES)
    ) / 60
    ten = estimate(book_plan(10), cost, models, workers, training_workers)
    figures["trainings_at_10_seeds"] = ten["trainings"]["count"]
    figures["trainings_wall_est_min_at_10_seeds"] = ten["trainings"]["wall_min"]
    figures["book_wall_est_h_at_10_seeds"] = (
        ten["trainings"]["wall_min"] + sum(ten[n]["wall_min"] for n in STUDIES)
    ) / 60
    return figures
