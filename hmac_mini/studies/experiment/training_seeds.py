"""The learned controllers over several training seeds, in each world (chapter 7).

    python -m hmac_mini.studies.experiment.training_seeds [--quick] [--worlds NAME ...]
        [--training-seeds N] [--flight-seeds N] [--jobs N] [--out DIR] [--overwrite]

A network trained once is one draw: a difference between two trained controllers is the
method *or* the draw of one training run. So in each world the book's three models
(:mod:`hmac_mini.studies.book.models`: NF, NF5, HMAC) are trained from several training seeds,
and each set flies the figure-8 and the wave in wind3 over the same paired flight seeds, beside
the world's ideal features. :func:`training_seed_study` trains, flies and summarises
(:func:`study_settings` its seeds); :func:`summarise` gives each ratio two intervals, over
flight seeds and over training seeds. Writes ``training_seeds.json`` in ``--out`` (default
``<output>/training_seeds``); models are cached in ``<output>/models`` as the book's are.
Derived in chapter 7, 'Training seeds: one network is one draw'.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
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
from hmac_mini.studies.headroom.representation import WINDOWS, Joined, representation_table
from hmac_mini.studies.record_fields import read_field
from hmac_mini.studies.seed_statistics import paired_ratio, t_interval
from hmac_mini.world.worlds import WORLDS

FORMAT = "hmac_mini.training_seeds"
PATHS = ("figure8", "wave")
CONTROLLERS = ("NF", "NF5", "HMAC")
WORLD_NAMES = ("benign", "crooked-plate")
LEARNED_RATIOS = (("HMAC", "NF"), ("NF5", "NF"), ("HMAC", "NF5"))
IDEAL = "ideal"
"""The training-seed entry of the ideal features' flights."""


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


def _ratio_over_training_seeds(
    records: list[dict],
    numerator: tuple,
    denominator: tuple,
    path: str,
    training_seeds: Sequence[int],
) -> dict:
    """Per training seed, the geometric mean over flight seeds of the paired ratio; then their
    t-interval on logs. ``numerator``/``denominator``: (controller, training seed or None = the
    same as the loop's, or IDEAL)."""
    per_seed = []
    for s in training_seeds:
        rows = []
        for (controller, fixed), tag in ((numerator, "a"), (denominator, "b")):
            seed = s if fixed is None else fixed
            rows += [
                {**r, "controller": tag}
                for r in records
                if r["controller"] == controller and r["training_seed"] == seed
            ]
        ratio = paired_ratio(rows, "a", "b", path)
        if ratio["geometric_mean"] is not None:
            per_seed.append(ratio["geometric_mean"])
    stats = t_interval(np.log(per_seed))
    out = {
        "per_training_seed": per_seed,
        "n": stats["n"],
        "geometric_mean": None,
        "low": None,
        "high": None,
        "wins": int(sum(r < 1 for r in per_seed)),
    }
    if stats["mean"] is not None:
        out["geometric_mean"] = math.exp(stats["mean"])
    if stats["low"] is not None:
        out.update(low=math.exp(stats["low"]), high=math.exp(stats["high"]))
    return out


def summarise(records: list[dict], training_seeds: Sequence[int]) -> dict:
    """Per path: the learned ratios with both intervals, and learned over ideal.

    Two intervals for one ratio, e.g. HMAC/NF on a path:

    * *flight seeds only*: the book's models (training seed 0), the t-interval of the
      per-flight-seed log-ratios (:func:`hmac_mini.studies.seed_statistics.paired_ratio`), as
      Table I has it;
    * *training seeds*: per training seed, the geometric mean of the paired ratio over the
      flight seeds; then the t-interval of those logs over the training seeds. It holds the
      spread of training, which the first does not.

    Learned against ideal (HMAC/HMAC-ideal, NF/NF-ideal, NF5/NF5-ideal) pairs each training
    seed's flights with the ideal flights of the same flight seed, summarised the second way.
    """
    out = {}
    for path in PATHS:
        entry = {}
        for a, b in LEARNED_RATIOS:
            book = [r for r in records if r["training_seed"] == training_seeds[0]]
            flight_only = paired_ratio(book, a, b, path)
            entry[f"{a}/{b}"] = {
                "training_seeds": _ratio_over_training_seeds(
                    records, (a, None), (b, None), path, training_seeds
                ),
                "flight_seeds_book_model": {
                    k: flight_only[k] for k in ("geometric_mean", "low", "high", "n", "wins")
                },
            }
        for c in CONTROLLERS:
            entry[f"{c}/{c}-ideal"] = {
                "training_seeds": _ratio_over_training_seeds(
                    records, (c, None), (c, IDEAL), path, training_seeds
                )
            }
        ideal = [r for r in records if r["training_seed"] == IDEAL]
        for a, b in LEARNED_RATIOS:
            r = paired_ratio(ideal, a, b, path)
            entry[f"{a}-ideal/{b}-ideal"] = {
                k: r[k] for k in ("geometric_mean", "low", "high", "n", "wins")
            }
        out[path] = entry
    return out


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


@dataclass(frozen=True)
class SeedSummary:
    """One world's :func:`summarise` (per path, every ratio), read by name. ``record``: the
    JSON as written (what :func:`hmac_mini.studies.regime.regime_map.learned_headroom` reads)."""

    record: dict

    @property
    def paths(self) -> list[str]:
        """The paths it has ("figure8", "wave")."""
        return list(self.record)

    def _ratio(self, path: str, pair: str) -> dict:
        entry = read_field(self.record, path, "the training-seed summary")
        return read_field(entry, pair, f"the training-seed summary of {path!r}")

    def over_training_seeds(self, path: str, pair: str) -> dict:
        """A learned ratio ("HMAC/NF", "NF/NF-ideal", ...) over the training seeds: its geometric
        mean and interval, ``wins``, ``n`` and ``per_training_seed`` (the geometric mean over
        flight seeds of each training seed's ratio)."""
        return read_field(self._ratio(path, pair), "training_seeds", f"the ratio {pair}")

    def book_model(self, path: str, pair: str) -> dict:
        """A learned ratio ("HMAC/NF", "NF5/NF", "HMAC/NF5") of the book's models (training seed
        0) alone, with its interval over flight seeds, as Table I has it."""
        return read_field(self._ratio(path, pair), "flight_seeds_book_model", f"the ratio {pair}")

    def ideal(self, path: str, pair: str) -> dict:
        """A ratio of the ideal structures ("HMAC-ideal/NF-ideal", ...), over flight seeds."""
        return self._ratio(path, pair)


@dataclass(frozen=True)
class RepresentationTables:
    """One world's representation check (:func:`_representation`), read by name: the
    whole-flight R² of the true forces by each learned feature set, per training seed, and by
    the ideal features."""

    record: dict

    def _tables(self, key: str) -> dict:
        return read_field(self.record, key, "the representation check")

    @property
    def learned_names(self) -> list[str]:
        """The learned feature sets ("NF phi_m", ..., "HMAC phi_r", ...)."""
        return list(next(iter(self._tables("per_training_seed").values())))

    @property
    def ideal_names(self) -> list[str]:
        """The ideal feature sets ("phi_m*", "phi_r*", "[phi_m*, phi_r*]")."""
        return list(self._tables("ideal"))

    @staticmethod
    def _flight(table: dict, name: str, force: str) -> float:
        row = read_field(read_field(table, name, "a representation table"), "flight", name)
        return read_field(row, force, f"the whole-flight R² of {name}")

    def learned_r2(self, name: str, force: str) -> list[float]:
        """Per training seed, a learned feature set's whole-flight R² of the true ``force``
        ("manageable" or "latent")."""
        tables = self._tables("per_training_seed").values()
        return [self._flight(table, name, force) for table in tables]

    def ideal_r2(self, name: str, force: str) -> float:
        """An ideal feature set's whole-flight R² of the true ``force``."""
        return self._flight(self._tables("ideal"), name, force)


@dataclass(frozen=True)
class TrainingSeedStudy:
    """What :func:`training_seed_study` returns (and chapter 7 writes as
    ``training_seeds.json``), read by name."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> TrainingSeedStudy:
        """The study as :func:`training_seed_study` returned it, or as its file holds it."""
        return cls(record)

    def _get(self, key: str):
        return read_field(self.record, key, "the training-seed study")

    @property
    def worlds(self) -> list[str]:
        """The worlds it flew in."""
        return self._get("worlds")

    @property
    def training_seeds(self) -> list[int]:
        """The training seeds (0: the book's models)."""
        return self._get("training_seeds")

    @property
    def flight_seeds(self) -> list[int]:
        """The flight seeds every trained set flew."""
        return self._get("flight_seeds")

    @property
    def duration_s(self) -> float:
        """Each flight's duration [s]."""
        return self._get("duration_s")

    @property
    def machine(self) -> dict:
        """The machine it ran on (:func:`hmac_mini.machine.machine_record`)."""
        return self._get("machine")

    def summary(self, world_name: str) -> SeedSummary:
        """One world's ratios per path."""
        return SeedSummary(read_field(self._get("summary"), world_name, "the study's summary"))

    def representation(self, world_name: str) -> RepresentationTables:
        """One world's representation check."""
        tables = read_field(self._get("representation"), world_name, "the representation")
        return RepresentationTables(tables)


def findings(results: dict) -> dict:
    """What the study's summary says, as numbers a text can quote (chapter 7 does): per ratio,
    over every world and path, the range of its geometric means, how many of its intervals lie
    wholly above 1 and wholly below 1, and per cell how many training seeds the numerator won;
    the book model's (training seed 0) HMAC/NF per cell; and how much wider the interval over
    training seeds is than the book model's over flight seeds."""
    cells = [(w, path, results["summary"][w][path]) for w in results["worlds"] for path in PATHS]

    def over(key: str, field: str | None = "training_seeds") -> dict:
        rows = [entry[key][field] if field else entry[key] for _, _, entry in cells]
        means = [r["geometric_mean"] for r in rows if r["geometric_mean"] is not None]
        return {
            "low": min(means) if means else None,
            "high": max(means) if means else None,
            "above_1": sum(r["low"] is not None and r["low"] > 1.0 for r in rows),
            "below_1": sum(r["high"] is not None and r["high"] < 1.0 for r in rows),
            "wins": [r.get("wins") for r in rows],
            "n": [r.get("n") for r in rows],
        }

    out = {
        "training_seeds": len(results["training_seeds"]),
        "cells": len(cells),
        "cell_names": [(w, path) for w, path, _ in cells],
    }
    for a, b in LEARNED_RATIOS:
        out[f"{a}/{b}"] = over(f"{a}/{b}")
    for c in CONTROLLERS:
        out[f"{c}/{c}-ideal"] = over(f"{c}/{c}-ideal")
    for b in ("NF", "NF5"):
        out[f"HMAC-ideal/{b}-ideal"] = over(f"HMAC-ideal/{b}-ideal", None)
    out["book_model_HMAC/NF"] = [
        entry["HMAC/NF"]["training_seeds"]["per_training_seed"][0] for _, _, entry in cells
    ]
    widths = []
    for _, _, entry in cells:
        seeds, book = (
            entry["HMAC/NF"]["training_seeds"],
            entry["HMAC/NF"]["flight_seeds_book_model"],
        )
        if None not in (seeds["low"], book["low"]) and book["high"] > book["low"]:
            widths.append(
                math.log(seeds["high"] / seeds["low"]) / math.log(book["high"] / book["low"])
            )
    out["width_over_flight_seeds"] = (min(widths), max(widths)) if widths else None
    return out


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
