"""The learned controllers over several training seeds, in each world (chapter 7).

    python -m hmac_mini.studies.experiment.training_seeds [--quick] [--worlds NAME ...]
        [--training-seeds N] [--flight-seeds N] [--jobs N] [--out DIR] [--overwrite]

A network trained once is one draw: a difference between two trained controllers is the
method *or* the draw of one training run. So in each world the book's three models
(:mod:`hmac_mini.studies.book.models`: NF, NF5, HMAC) are trained from several training seeds,
and each set flies the figure-8 and the wave in wind3 over the same paired flight seeds, beside
the world's ideal features. :func:`training_seed_study` trains, flies and summarises
(:func:`study_settings` its seeds);
:func:`~hmac_mini.studies.experiment.training_seed_results.summarise` gives each ratio two
intervals, over flight seeds and over training seeds. Writes ``training_seeds.json`` in
``--out`` (default ``<output>/training_seeds``); models are cached in ``<output>/models`` as
the book's are.
Derived in chapter 7, 'Training seeds: one network is one draw'.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hmac_mini.command_line import OneLineParser
from hmac_mini.machine import machine_record
from hmac_mini.parallel import check_jobs, default_jobs
from hmac_mini.paths import OutputFolderError, output_dir, prepare_folder
from hmac_mini.studies.book.datasets import book_dataset, simulator_fingerprint
from hmac_mini.studies.book.models import MODEL_NAMES, trained_sets
from hmac_mini.studies.experiment.features import IdealFeatures, ModelSetFeatures
from hmac_mini.studies.experiment.protocol import (
    SCENARIOS,
    default_config,
    flight_plan,
    fly_experiment_plans,
)
from hmac_mini.studies.experiment.training_seed_results import (
    CONTROLLERS,
    FORMAT,
    IDEAL,
    LEARNED_RATIOS,
    PATHS,
    WORLD_NAMES,
    summarise,
)
from hmac_mini.studies.headroom.representation import WINDOWS, Joined, representation_table
from hmac_mini.world.worlds import WORLDS


def study_settings(
    quick: bool, training_seeds: int | None = None, flight_seeds: int | None = None
) -> dict:
    """Seeds and flight length of the study, checked. Full mode: 10 training seeds (seed 0 is
    the book's model), 6 flight seeds of 60 s (5 s skipped); quick: 2 training seeds, 2 flight
    seeds of 12 s (4 s skipped)."""
    n_train = (2 if quick else 10) if training_seeds is None else int(training_seeds)
    n_flight = (2 if quick else 6) if flight_seeds is None else int(flight_seeds)
    if n_train < 2:
        raise ValueError(
            "--training-seeds must be at least 2 (an interval over training seeds needs two), "
            f"got {n_train}"
        )
    if n_flight < 2:
        raise ValueError(
            f"--flight-seeds must be at least 2 (a paired interval needs two), got {n_flight}"
        )
    return {
        "quick": bool(quick),
        "training_seeds": list(range(n_train)),
        "config": default_config(quick, n_flight),
    }


def _representation(world_name: str, models: dict, quick: bool, models_dir: Path) -> dict:
    """The windowed R² table per training seed, and the ideal features' row
    (:mod:`hmac_mini.studies.headroom.representation`): on the world's held-out flights
    (:func:`hmac_mini.studies.book.datasets.book_dataset`), the windowed R² of the true latent
    force by HMAC's phi_r, by each model's phi_m and by phi_r*, and of the true manageable
    force by each phi_m and by phi_m*."""
    heldout = book_dataset("heldout", quick, models_dir, world=world_name)
    ideal = IdealFeatures(world_name).load()
    out = {
        "windows_samples": WINDOWS,
        "ideal": representation_table(
            heldout,
            {
                "phi_m*": ideal["NF"]["phi_m"],
                "phi_r*": ideal["HMAC"]["phi_r"],
                "[phi_m*, phi_r*]": Joined(ideal["NF"]["phi_m"], ideal["HMAC"]["phi_r"]),
            },
        ),
        "per_training_seed": {},
    }
    for seed, model_set in models.items():
        f = {name: model_set[name].features() for name in MODEL_NAMES}
        out["per_training_seed"][str(seed)] = representation_table(
            heldout,
            {
                "NF phi_m": f["NF"]["phi_m"],
                "NF5 phi_m": f["NF5"]["phi_m"],
                "HMAC phi_m": f["HMAC"]["phi_m"],
                "HMAC phi_r": f["HMAC"]["phi_r"],
                "HMAC [phi_m, phi_r]": Joined(f["HMAC"]["phi_m"], f["HMAC"]["phi_r"]),
            },
        )
    return out


def training_seed_study(
    settings: dict,
    models_dir: Path,
    worlds: Sequence[str] = WORLD_NAMES,
    jobs: int | None = None,
    progress: bool = False,
) -> dict:
    """Train, fly and summarise; the JSON-ready result. ``jobs``: processes for the trainings
    and the flights (default: the machine's cores).

    Every set flies the experiment's flights
    (:func:`hmac_mini.studies.experiment.protocol.flight_plan`, with the world's gains); the
    world's ideal features fly the same flights once
    (:class:`hmac_mini.studies.experiment.protocol.IdealFeatures`: NF-ideal, NF5-ideal,
    HMAC-ideal). All the flights go through :func:`hmac_mini.studies.fleet.fly_plans` at once:
    lockstep batches over ``jobs`` spawned workers, each set of features one controller object
    per share (the set's models travel to the workers, which make its features); the records
    do not depend on ``jobs``. The representation table per seed is :func:`_representation`'s.
    """
    jobs = default_jobs() if jobs is None else check_jobs(jobs)
    quick, seeds, config = settings["quick"], settings["training_seeds"], settings["config"]
    started = time.perf_counter()
    sets = trained_sets(quick, models_dir, [(w, s) for w in worlds for s in seeds], jobs=jobs)
    train_s = time.perf_counter() - started
    models = {w: {s: sets[(w, s)] for s in seeds} for w in worlds}
    # one feature source per set: its models travel to the workers, which make the features
    sources = {}
    for w in worlds:
        for s in seeds:
            sources[(w, s)] = ModelSetFeatures(models[w][s])
        sources[(w, IDEAL)] = IdealFeatures(w)
    keys = [
        (w, s, c, path, f)
        for w in worlds
        for s in (*seeds, IDEAL)
        for c in CONTROLLERS
        for path in PATHS
        for f in config.seeds
    ]
    plans = [
        flight_plan(c, SCENARIOS[path], f, config, sources[(w, s)], world=w, tag=s)
        for w, s, c, path, f in keys
    ]
    started = time.perf_counter()
    results = fly_experiment_plans(plans, config, jobs)
    records = [
        {
            "world": w,
            "training_seed": s,
            "controller": c,
            "scenario": path,
            "seed": f,
            "crashed": bool(r.status.crashed),
            "mse_m2": None if r.status.crashed else r.summary.mse,
        }
        for (w, s, c, path, f), r in zip(keys, results)
    ]
    fly_s = time.perf_counter() - started
    if progress:
        print(
            f"trained {len(sets)} sets in {train_s:.0f} s, flew {len(plans)} flights in "
            f"{fly_s:.0f} s",
            file=sys.stderr,
        )
    return {
        "format": FORMAT,
        "simulator_fingerprint": simulator_fingerprint(),
        "machine": machine_record(),
        "quick": quick,
        "worlds": list(worlds),
        "training_seeds": seeds,
        "flight_seeds": list(config.seeds),
        "duration_s": config.duration,
        "transient_s": config.transient,
        "condition": "wind3",
        "metric": "MSE of the true position after the transient [m^2]",
        "records": records,
        "summary": {w: summarise([r for r in records if r["world"] == w], seeds) for w in worlds},
        "representation": {w: _representation(w, models[w], quick, models_dir) for w in worlds},
    }


def _interval(r: dict) -> str:
    if r.get("geometric_mean") is None:
        return "n/a"
    inside = "" if r.get("low") is None else f" [{r['low']:.3f}, {r['high']:.3f}]"
    return f"{r['geometric_mean']:.3f}{inside}"


def describe(results: dict) -> str:
    """The terminal summary: per world and path, each ratio with both intervals, then R²."""
    lines = [
        f"{len(results['training_seeds'])} training seeds x {len(results['flight_seeds'])} flight "
        f"seeds x {results['duration_s']:g} s, wind3"
    ]
    for w in results["worlds"]:
        lines.append(f"world {w}:")
        for path, entry in results["summary"][w].items():
            for a, b in LEARNED_RATIOS:
                r = entry[f"{a}/{b}"]
                lines.append(
                    f"  {path:8s} {a}/{b}: training seeds {_interval(r['training_seeds'])}, "
                    f"flight seeds (book model) {_interval(r['flight_seeds_book_model'])}"
                )
            lines.append(
                f"  {path:8s} learned/ideal: "
                + ", ".join(
                    f"{c} {_interval(entry[f'{c}/{c}-ideal']['training_seeds'])}"
                    for c in CONTROLLERS
                )
            )
        rep = results["representation"][w]
        for label in WINDOWS:
            mean = {
                name: {
                    t: float(
                        np.mean([row[name][label][t] for row in rep["per_training_seed"].values()])
                    )
                    for t in ("manageable", "latent")
                }
                for name in next(iter(rep["per_training_seed"].values()))
            }
            ideal = {name: v[label] for name, v in rep["ideal"].items()}
            lines.append(
                f"  R^2 over {label} windows (manageable, latent; learned: mean over training "
                "seeds): "
                + "; ".join(
                    f"{name} {v['manageable']:.2f}, {v['latent']:.2f}"
                    for name, v in {**ideal, **mean}.items()
                )
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog="python -m hmac_mini.studies.experiment.training_seeds",
        description=__doc__.split("\n")[0],
    )
    parser.add_argument(
        "--quick", action="store_true", help="2 training seeds, 2 flight seeds of 12 s"
    )
    parser.add_argument(
        "--worlds",
        nargs="+",
        choices=tuple(WORLDS),
        default=list(WORLD_NAMES),
        metavar="NAME",
        help=f"worlds, of: {', '.join(WORLDS)}",
    )
    parser.add_argument("--training-seeds", type=int, default=None, metavar="N")
    parser.add_argument("--flight-seeds", type=int, default=None, metavar="N")
    parser.add_argument(
        "--jobs",
        type=int,
        default=default_jobs(),
        metavar="N",
        help="processes for the trainings and the flights (default: the machine's cores)",
    )
    parser.add_argument("--out", type=Path, default=None, metavar="DIR")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing training_seeds.json"
    )
    args = parser.parse_args(argv)
    try:
        settings = study_settings(args.quick, args.training_seeds, args.flight_seeds)
        if args.jobs < 1:
            raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
        folder = prepare_folder(args.out) if args.out is not None else output_dir("training_seeds")
        models_dir = output_dir()
    except (ValueError, OutputFolderError) as error:
        parser.error(str(error))
    target = folder / "training_seeds.json"
    if target.exists() and not args.overwrite:
        parser.error(f"{target} exists; pass --overwrite or another --out")
    results = training_seed_study(settings, models_dir, args.worlds, args.jobs, progress=True)
    target.write_text(json.dumps(results, indent=1) + "\n")
    print(describe(results))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
