"""The paper's flight experiment (Sec. IV-D, Table I) in simulation: :func:`run_experiment`.

    python -m hmac_mini.experiment [--quick] [--seeds N] [--jobs N] [--out DIR]
                                   [--world NAME] [--features book|ideal]
                                   [--controllers NAME ...] [--scenarios NAME ...]
                                   [--duration S] [--overwrite]

Every controller of :mod:`hmac_mini.control.factory` flies the scenarios of :mod:`.scenarios`
in the unseen wind3 of one named world, over common seeds. Here: :func:`run_experiment` (the
protocol, what is measured, reproducibility, the outputs) and :func:`fly` (one flight).
The pieces live beside it: what it returns in :mod:`.result`, the flights' plans in
:mod:`.plans`, the feature sources in :mod:`.features`, the per-flight numbers and the summary
in :mod:`.metrics`,
``table.md`` in :mod:`.report`, the recordings in :mod:`.recordings`, the command line in
:mod:`.command`; their public names are importable from here too. Derived in chapter 7,
'The protocol'.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from hmac_mini.control.factory import CONTROLLER_NAMES
from hmac_mini.machine import machine_record
from hmac_mini.parallel import check_jobs
from hmac_mini.paths import OutputFolderError, prepare_folder
from hmac_mini.studies.book.datasets import simulator_fingerprint
from hmac_mini.studies.experiment.features import (
    FEATURE_SOURCES,
    BookFeatures,
    FixedFeatures,
    IdealFeatures,
    ModelSetFeatures,
    features_fingerprint,
)
from hmac_mini.studies.experiment.force_error_response import (
    estimate_error_effect,
    estimate_error_filter,
)
from hmac_mini.studies.experiment.metrics import (
    INTERVAL_METHOD,
    PAIRS,
    flight_record,
    log_record,
    summarise,
)
from hmac_mini.studies.experiment.plans import (
    build_controller,
    check_shippable,
    controller_recipe,
    feature_source,
    flight_plan,
    fly_experiment_plans,
)
from hmac_mini.studies.experiment.recordings import (
    MAGNIFIED_GROUP,
    MAGNIFY,
    recording_name,
    write_recording,
)
from hmac_mini.studies.experiment.report import markdown_table
from hmac_mini.studies.experiment.result import ExperimentResult, FlightOutcome
from hmac_mini.studies.experiment.scenarios import (
    ADAPTIVE,
    ALL_CONTROLLERS,
    DIAGNOSTIC_CONTROLLERS,
    FULL_SEEDS,
    LEARNED,
    PAPER_TABLE_I,
    QUICK_SEEDS,
    SCENARIO_NAMES,
    SCENARIOS,
    TABLE_I_WORLD,
    ExperimentConfig,
    ExperimentScenario,
    default_config,
    paper_ratio,
)
from hmac_mini.studies.seed_statistics import paired_ratio, t_interval
from hmac_mini.world.worlds import DEFAULT_WORLD
from hmac_mini.world.worlds import world as lookup_world

__all__ = [  # the experiment's public names, wherever they are defined
    "ADAPTIVE",
    "ALL_CONTROLLERS",
    "DIAGNOSTIC_CONTROLLERS",
    "FORMAT",
    "FULL_SEEDS",
    "INTERVAL_METHOD",
    "LEARNED",
    "MAGNIFIED_GROUP",
    "MAGNIFY",
    "PAIRS",
    "PAPER_TABLE_I",
    "QUICK_SEEDS",
    "SCENARIOS",
    "SCENARIO_NAMES",
    "SCHEMA_VERSION",
    "TABLE_I_WORLD",
    "FEATURE_SOURCES",
    "IdealFeatures",
    "BookFeatures",
    "ExperimentConfig",
    "ExperimentResult",
    "ExperimentScenario",
    "FixedFeatures",
    "FlightOutcome",
    "ModelSetFeatures",
    "check_shippable",
    "feature_source",
    "OutputFolderError",
    "build_controller",
    "controller_recipe",
    "default_config",
    "estimate_error_effect",
    "estimate_error_filter",
    "features_fingerprint",
    "flight_plan",
    "flight_record",
    "fly",
    "fly_experiment_plans",
    "log_record",
    "prepare_folder",
    "markdown_table",
    "paired_ratio",
    "paper_ratio",
    "recording_name",
    "run_experiment",
    "summarise",
    "t_interval",
    "write_recording",
]

FORMAT = "hmac_mini.experiment"
SCHEMA_VERSION = 2  # 2: the world and the plate flown are in the configuration


# --- the flights ---------------------------------------------------------------------------------
def fly(
    controller: str,
    spec: ExperimentScenario,
    seed: int,
    config: ExperimentConfig,
    features,
    keep_log: bool = False,
    world: str = DEFAULT_WORLD,
) -> FlightOutcome:
    """One controller through one scenario with one seed in a world, flown here as a batch of
    one: the experiment's flight alone (:func:`flight_plan`), with its record. ``features``: the
    loaded mapping {controller: {...}}, or a feature source."""
    result = fly_experiment_plans(
        [flight_plan(controller, spec, seed, config, features, world, keep_log)], config
    )[0]
    return FlightOutcome(
        flight_record(result, controller, spec.name, seed, controller in ADAPTIVE), result.log
    )


# --- the experiment ------------------------------------------------------------------------------
def _check_names(controllers, scenarios) -> tuple[list[str], list[ExperimentScenario]]:
    controllers = list(controllers)
    unknown = [c for c in controllers if c not in ALL_CONTROLLERS]
    if unknown:
        raise ValueError(
            f"unknown controller(s) {', '.join(map(repr, unknown))}; valid: "
            f"{', '.join(ALL_CONTROLLERS)}"
        )
    if not controllers or len(set(controllers)) != len(controllers):
        raise ValueError(f"give each controller once, at least one; got {controllers}")
    specs = []
    for s in scenarios:
        if isinstance(s, ExperimentScenario):
            specs.append(s)
        elif s in SCENARIOS:
            specs.append(SCENARIOS[s])
        else:
            raise ValueError(f"unknown scenario {s!r}; valid: {', '.join(SCENARIO_NAMES)}")
    names = [s.name for s in specs]
    if not specs or len(set(names)) != len(names):
        raise ValueError(f"give each scenario once, at least one; got {names}")
    return controllers, specs


def _write(path: Path, text: str) -> None:
    try:
        path.write_text(text)
    except OSError as exc:
        raise OutputFolderError(
            f"cannot write {path} ({exc.strerror or exc}); name a folder you can write to"
        ) from exc


def run_experiment(
    config: ExperimentConfig,
    *,
    out_dir: str | os.PathLike,
    controllers: Sequence[str] = CONTROLLER_NAMES,
    scenarios: Sequence[str | ExperimentScenario] = SCENARIO_NAMES,
    features=None,
    jobs: int = 1,
    overwrite: bool = False,
    recording_prefix: str = "experiment",
    recording_dir: str | Path | None = None,
    recordings: bool = True,
    progress: bool = False,
    models_dir: str | Path | None = None,
    world: str = DEFAULT_WORLD,
) -> ExperimentResult:
    """Run the experiment and write its files.

    **Protocol** (the paper's, Sec. IV-C/D), in one named world (:mod:`hmac_mini.world.worlds`;
    the command's default is :data:`TABLE_I_WORLD`). The learned features are trained once, on
    the world's training flights: the three training conditions (no wind, wind 1, wind 2) with
    the world's training plate (:mod:`hmac_mini.studies.book.models`); ``--features ideal``
    flies the world's ideal features instead (:class:`IdealFeatures`). Every controller then
    flies in the unseen test condition wind3, with the world's adaptive gains:

        ================= ============ ============== =====================================
        scenario          trajectory   air plate      what it tests
        ================= ============ ============== =====================================
        figure8           figure-8     test plate     a new wind, the training vehicle
        wave              wave         test plate     a new wind and a new path
        figure8-transfer  figure-8     transfer plate ... and a new air plate, not retrained
        wave-transfer     wave         transfer plate ... both
        ================= ============ ============== =====================================

    (benign world: type 1, and type 2 for the transfer; crooked-plate: type 2 re-fitted every
    flight, and a re-fitted type 1 for the transfer), with the six controllers of
    :mod:`hmac_mini.control.factory` (PID, INDI, NF-C, NF, HMAC, oracle), each over the same
    seeds. Two more, outside Table I, can be asked for to tell *why* HMAC and NF differ
    (:data:`DIAGNOSTIC_CONTROLLERS`): NF5 (one block of five DAIML features) and HMAC-phi_m
    (HMAC's manageable network without its latent one).

    **What is measured**, per controller x scenario x seed: the position error
    e(t) = ||p(t) - p_d(t)|| of the *true* position (the simulator knows it; motion capture
    would add its noise), counted after a start-up transient ``transient`` (the trajectories
    ramp in and a^ starts from zero); from it MSE = mean_t e(t)^2 over t >= transient (Table
    I's "mean-square error") and RMSE = sqrt(MSE), per axis too; for the adaptive controllers
    also the error of their force estimate and the position error it alone would cause
    (:func:`estimate_error_effect`). A flight that leaves the flight volume, tilts past 80 deg
    or returns NaN is a crash (:class:`hmac_mini.flight.simulator.FlightStatus`): it has no MSE
    and the table prints "crash" as the paper does, with the count ("crash (3/20)"). Each cell
    is the mean over seeds with a 95 % Student-t interval; the seeds are *common random
    numbers* (every controller of one seed meets the same turbulence, latent realisation and
    sensor noise, :mod:`hmac_mini.flight.simulator`), so two controllers are compared paired,
    seed by seed, by the geometric mean of their MSE ratio (:func:`paired_ratio`); only seeds
    on which both completed enter a ratio.

    **Reproducibility.** Every number is a function of the seeds and the configuration: the
    flights are :class:`hmac_mini.studies.fleet.Plan` s (one per scenario x controller x seed,
    the features' source travelling in the controller recipes, :mod:`.plans`), flown in
    lockstep batches over ``jobs`` spawned worker processes
    (:func:`hmac_mini.studies.fleet.fly_plans`: one contiguous share per worker, one controller
    object per controller in a share) and put back in a fixed order. A flight's random streams
    and controller rows are its own, so any number of jobs, and any batch it shares, gives
    identical results. Each flight's numbers are reduced while it flies
    (:class:`hmac_mini.flight.records.FlightSummary`); only the showcase seed's flights keep
    their logs, for the recordings.

    **Outputs** in ``out_dir`` (the command's default
    ``<output>/experiment_<world>[_ideal][_quick]``): ``results.json`` (the configuration, the
    simulator's fingerprint :func:`hmac_mini.studies.book.datasets.simulator_fingerprint`, a
    fingerprint of the features (their outputs on fixed inputs), one record per flight and the
    summary; no times or paths, so two runs write identical files), ``table.md`` (laid out like
    Table I, the paper's numbers beside ours) and one rerun recording per scenario,
    ``experiment_<scenario>.rrd``, in which all controllers' flights of one seed
    (``showcase_seed``) can be compared side by side. Full mode (:func:`default_config`): 20
    seeds, 60 s flights (ten figure-8 loops, the length of the paper's data flights), the first
    5 s skipped; quick mode: 3 seeds, 12 s flights, 4 s skipped.

    Args:
        config: seeds, flight length and transient (:func:`default_config`).
        controllers: names from :data:`ALL_CONTROLLERS` (default: the six of Table I).
        scenarios: names from :data:`SCENARIO_NAMES`, or :class:`ExperimentScenario` objects.
        features: a source with ``load() -> {"NF": {...}, "HMAC": {...}, ...}`` (one features
            mapping per learned controller that flies) and ``describe()`` (default
            :class:`BookFeatures`); only used when a learned controller flies. With ``jobs > 1`` it
            travels to the workers, pickled, and each loads it once (:func:`check_shippable`).
        jobs: worker processes (1: in this process), each flying its share of the flights as one
            lockstep batch. Any number gives the same results.
        out_dir: where results.json, table.md (and by default the recordings) go; created if
            missing (:class:`OutputFolderError` if it cannot be). An existing results.json or
            table.md there is never replaced unless ``overwrite`` (:class:`FileExistsError`).
        recording_prefix, recording_dir: recordings are ``<recording_dir>/<prefix>_<scenario>.rrd``.
        recordings: False skips the recordings (and keeps no flight logs).
        progress: say on stderr how many flights fly, and how long they took.
        models_dir: the book's output folder whose ``models/`` caches the trained models that the
            default :class:`BookFeatures` loads (default: ``recording_dir``, else ``out_dir``).
        world: the named world every flight is flown in (:mod:`hmac_mini.world.worlds`): its
            plates, latent processes and adaptive gains; the default :class:`BookFeatures` are
            the models trained in it. (The command's default is :data:`TABLE_I_WORLD`.)
    """
    world = lookup_world(world).name
    controllers, specs = _check_names(controllers, scenarios)
    if not isinstance(config, ExperimentConfig):
        raise TypeError(
            f"config must be an ExperimentConfig (from default_config(quick)), got {config!r}"
        )
    check_jobs(jobs)
    out = prepare_folder(out_dir)
    folder = (
        prepare_folder(recording_dir, "recording folder")
        if recordings and recording_dir is not None
        else out
    )
    results_path, table_path = out / "results.json", out / "table.md"
    existing = [p for p in (results_path, table_path) if p.exists()]
    if existing and not overwrite:
        raise FileExistsError(
            f"{existing[0]} exists; pass --overwrite (overwrite=True) to replace it, "
            f"or --out a new folder"
        )

    started = time.perf_counter()
    learned = [c for c in controllers if c in LEARNED]
    if features is None and learned:
        features = BookFeatures(
            config.quick,
            models_dir
            if models_dir is not None
            else (recording_dir if recording_dir is not None else out),
            world=world,
        )
    source = features if learned else FixedFeatures({})
    loaded = source.load()  # trains and caches the book's models on first use, here, once
    missing = [c for c in learned if c not in loaded]
    if missing:
        raise ValueError(f"the feature source gives no features for {', '.join(missing)}")
    if jobs > 1:
        check_shippable(source, learned)
    model_s = time.perf_counter() - started

    keys = [(c, spec, seed) for spec in specs for c in controllers for seed in config.seeds]
    plans = [
        flight_plan(
            c,
            spec,
            seed,
            config,
            source,
            world,
            keep_log=recordings and seed == config.showcase_seed,
        )
        for c, spec, seed in keys
    ]
    if progress:
        print(
            f"  {len(plans)} flights in lockstep over {min(jobs, len(plans))} worker process(es)",
            file=sys.stderr,
        )
    flown = time.perf_counter()
    results = fly_experiment_plans(plans, config, jobs)
    if progress:
        print(
            f"  flew {len(plans)} flights in {time.perf_counter() - flown:.1f} s", file=sys.stderr
        )
    flights = [
        FlightOutcome(flight_record(r, c, spec.name, seed, c in ADAPTIVE), r.log)
        for (c, spec, seed), r in zip(keys, results)
    ]

    records = [f.record for f in flights]
    scenario_names = [s.name for s in specs]
    results = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "simulator_fingerprint": simulator_fingerprint(),
        "machine": machine_record(),
        "config": {
            "world": world,
            "world_summary": lookup_world(world).summary,
            "quick": config.quick,
            "seeds": list(config.seeds),
            "duration_s": config.duration,
            "transient_s": config.transient,
            "showcase_seed": config.showcase_seed,
            "controllers": controllers,
            "scenarios": scenario_names,
            "scenario_specs": {
                s.name: {**asdict(s), "plate_flown": s.plate_in(lookup_world(world))} for s in specs
            },
            "scenario_labels": {s.name: s.label or s.name for s in specs},
            "metric": (
                "MSE = mean over t >= transient of ||p - p_d||^2 (true position) [m^2]; RMSE = "
                "sqrt(MSE) [m]"
            ),
            "features": {
                **source.describe(),
                "fingerprints": features_fingerprint({c: loaded[c] for c in learned}),
            },
        },
        "interval_method": INTERVAL_METHOD,
        "paper_table_i": PAPER_TABLE_I,
        "records": records,
        "summary": summarise(records, controllers, scenario_names),
    }
    table = markdown_table(results)
    _write(results_path, json.dumps(results, indent=1, allow_nan=False) + "\n")
    _write(table_path, table)
    paths = {"results": results_path, "table": table_path}

    showcase: dict[str, dict[str, FlightOutcome]] = {}
    if recordings:
        for spec in specs:
            showcase[spec.name] = {
                f.record["controller"]: f
                for f in flights
                if f.log is not None and f.record["scenario"] == spec.name
            }
            paths[f"recording:{spec.name}"] = write_recording(
                folder,
                recording_name(recording_prefix, spec.name),
                spec,
                showcase[spec.name],
                config,
            )
    return ExperimentResult(results, showcase, table, paths, time.perf_counter() - started, model_s)
