"""The regime map with ideal features: where the hierarchy's structure pays (chapter 8).

    python -m hmac_mini.studies.regime [--quick] [--seeds N] [--duration S] [--jobs N]
                                       [--out DIR] [--overwrite]

The benign world plus a synthetic latent force a(t) psi_beta(v) of chosen size, shape and
time scale (:mod:`hmac_mini.world.shaped_force`), whose exact shape the ideal phi_r* holds,
flown around one base point, one axis at a time (:func:`points`), with the latent block's gains
recomputed from the synthetic force's physics (:func:`latent_gains`). :func:`regime_map` flies
it, with the headroom of :mod:`hmac_mini.studies.headroom.headroom`. Writes ``regime.json`` in
``--out`` (default ``<output>/regime``). The theory beside the map is
:mod:`hmac_mini.studies.regime.theory`, its picture :mod:`hmac_mini.studies.regime.picture`, and
:func:`frozen_headroom` and :func:`learned_headroom` give the two worlds' points on it. Derived
in chapter 8, 'Where the hierarchy pays: the regime map'.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, replace

import numpy as np

from hmac_mini.command_line import OneLineParser, add_flight_study_arguments
from hmac_mini.control.gains import ADAPTIVE_GAINS, LATENT, AdaptiveGains, BlockGains
from hmac_mini.machine import machine_record
from hmac_mini.studies.fleet import Plan
from hmac_mini.studies.headroom.headroom import (
    HeadroomConfig,
    fly_records,
    ideal_recipe,
    prepare_study,
)
from hmac_mini.studies.headroom.ideal_features import LatentFeatures, ManageableFeatures
from hmac_mini.studies.headroom.results import (
    PATHS,
    STRUCTURES,
    HeadroomSummary,
    frozen_results,
    summarise,
)
from hmac_mini.studies.record_fields import read_field
from hmac_mini.world.params import SensorParams
from hmac_mini.world.shaped_force import ShapedForce, shape
from hmac_mini.world.worlds import world

BASE = {"size": 0.05, "beta": 1.0, "time_scale": 1000.0, "noise": 1.0}
AXES = {
    "size": (0.0, 0.025, 0.05, 0.1),
    "beta": (0.0, 0.5, 1.0),
    "time_scale": (3.0, 30.0, 1000.0),
    "noise": (1.0, 3.0, 10.0),
}
QUICK_AXES = {
    "size": (0.0, 0.1),
    "beta": (0.0, 1.0),
    "time_scale": (3.0, 1000.0),
    "noise": (1.0, 3.0),
}


class ShapeFeature:
    """phi_r*'s extra entries for the synthetic force: psi_beta of the measured velocity, a pair
    of floats for one input x (6,), of columns (N,) for N inputs (N, 6). Picklable."""

    def __init__(self, beta: float):
        self.beta = float(beta)

    def __call__(self, x) -> tuple:
        x = np.asarray(x, dtype=float)
        return shape(self.beta, x[..., 0], x[..., 1])

    def batch(self, x: np.ndarray) -> np.ndarray:
        """The two entries of N inputs (N, 6) side by side, (N, 2)."""
        return np.stack(self(x), axis=-1)


def latent_gains(force: ShapedForce) -> AdaptiveGains:
    """The benign latent block widened by the synthetic coefficient: level in squares with its
    size (1 + spread^2)^(1/2), change over 10 s from its wander,
    2 (size spread)^2 10 / time_scale. As for any world, the gains follow the force's physics:
    the level is the coefficient's size, the change what the wander gives over 10 s."""
    size = force.size * math.sqrt(1.0 + force.spread**2)
    wander = 2.0 * (force.size * force.spread) ** 2 * LATENT.time_scale / force.time_scale
    latent = BlockGains(
        level=math.hypot(LATENT.level, size),
        change=math.sqrt(LATENT.change**2 + wander),
        time_scale=LATENT.time_scale,
    )
    return replace(ADAPTIVE_GAINS, latent=latent)


def points(quick: bool) -> list[dict]:
    """The map's points: the base point, then one axis varied at a time (duplicates dropped).

    * ``size``: the coefficient's scale [N per unit shape];
    * ``beta``: how far the shape lies outside phi_m*'s span (0 inside, 1 outside);
    * ``time_scale``: how fast the coefficient wanders [s];
    * ``noise``: the motion-capture velocity noise as a multiple of the book's, which sets the
      label noise R and with it how fast the manageable block can adapt.
    """
    out, seen = [], set()
    for axis, values in (QUICK_AXES if quick else AXES).items():
        for value in values:
            point = dict(BASE, **{axis: value})
            key = tuple(sorted(point.items()))
            if key not in seen:
                seen.add(key)
                out.append(point)
    return out


def point_plans(point: dict, config: HeadroomConfig) -> list[Plan]:
    """Every flight at one point of the map: path x structure x seed, in that order. Its
    structures fly the point's features, gains and sensors."""
    force = ShapedForce(point["size"], point["beta"], point["time_scale"])
    sensors = SensorParams(velocity_noise=SensorParams().velocity_noise * point["noise"])
    scenario = replace(world("benign").scenario(config.condition), shaped_force=force)
    features = {
        "phi_m": ManageableFeatures(),
        "phi_r": LatentFeatures(extra=(ShapeFeature(point["beta"]),)),
    }
    key = tuple(sorted(point.items()))
    recipes = {s: ideal_recipe(s, features, latent_gains(force), key, sensors) for s in STRUCTURES}
    return [
        Plan(recipes[s], path, scenario, seed, config.duration, sensors)
        for path in PATHS
        for s in STRUCTURES
        for seed in config.seeds
    ]


def regime_map(config: HeadroomConfig, quick: bool, jobs: int | None = None) -> dict:
    """Fly every point x structure x path x seed (all of them through one
    :func:`~hmac_mini.studies.fleet.fly_plans`, ``jobs`` worker processes, default the machine's
    cores; 1: here); per point the headroom summary."""
    grid = points(quick)
    per_point = [point_plans(point, config) for point in grid]
    records = fly_records([plan for plans in per_point for plan in plans], config, jobs)
    results, start = [], 0
    for point, plans in zip(grid, per_point):
        chunk, start = records[start : start + len(plans)], start + len(plans)
        results.append(
            {
                "point": point,
                "latent_gains": latent_gains(
                    ShapedForce(point["size"], point["beta"], point["time_scale"])
                ).latent.__dict__,
                "records": chunk,
                "summary": summarise(chunk),
            }
        )
    return {
        "format": "hmac_mini.regime",
        "machine": machine_record(),
        "base": BASE,
        "condition": config.condition,
        "seeds": list(config.seeds),
        "duration_s": config.duration,
        "transient_s": config.transient,
        "points": results,
    }


@dataclass(frozen=True)
class RegimePoint:
    """One point of :func:`regime_map`'s ``points``, read by name: where it lies on the map and
    its headroom per path. ``record`` is the JSON as written."""

    record: dict

    @property
    def point(self) -> dict[str, float]:
        """Its coordinates on the map: ``size``, ``beta``, ``time_scale``, ``noise``."""
        return read_field(self.record, "point", "a regime map's point")

    def coordinate(self, axis: str) -> float:
        """Its value on one axis of the map (``size``, ``beta``, ``time_scale``, ``noise``)."""
        return read_field(self.point, axis, "a regime map point's coordinates")

    @property
    def summary(self) -> HeadroomSummary:
        """Its headroom summary per path (:func:`~hmac_mini.studies.headroom.results.summarise`
        gives it)."""
        return HeadroomSummary(read_field(self.record, "summary", "a regime map's point"))

    def headroom(self, path: str) -> dict | None:
        """Its headroom on ``path``, a paired ratio with its interval."""
        return self.summary.headroom(path)


@dataclass(frozen=True)
class RegimeMap:
    """What :func:`regime_map` returns and writes (``regime.json``), read by name."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> RegimeMap:
        """The regime map as :func:`regime_map` wrote it (extra keys, e.g. the chapter's
        ``theory``, are kept and ignored)."""
        return cls(record)

    @property
    def points(self) -> list[RegimePoint]:
        """The map's points, in :func:`points`' order."""
        return [RegimePoint(e) for e in read_field(self.record, "points", "the regime map")]

    @property
    def base(self) -> dict[str, float]:
        """The base point every axis passes through."""
        return read_field(self.record, "base", "the regime map")

    def axes(self) -> dict[str, list[int]]:
        """Per axis, the indices of its points (:func:`axes_of`)."""
        return axes_of(self.record)


def axes_of(results: dict) -> dict[str, list[int]]:
    """Per axis, the indices into ``results["points"]`` of the points on it (every other axis at
    the base point), in the axis's order; the base point lies on every axis."""
    entries, base = results["points"], results["base"]
    out = {}
    for axis in base:
        on = [
            i
            for i, e in enumerate(entries)
            if all(e["point"][k] == base[k] for k in base if k != axis)
        ]
        out[axis] = sorted(on, key=lambda i: entries[i]["point"][axis])
    return out


def frozen_headroom(world_name: str) -> dict:
    """Per path, a world's frozen ideal-feature headroom: the ratio with its interval and the
    better one-block structure (read by :func:`~hmac_mini.studies.headroom.results.frozen_results`,
    which checks that the file belongs to today's world and gains)."""
    summary = frozen_results(world_name)["summary"]
    return {
        path: {**summary[path]["headroom"], "better": summary[path]["better_one_block"]}
        for path in PATHS
    }


def learned_headroom(world_summary: dict) -> dict:
    """Per path, the learned HMAC over the better of the learned NF and NF5, over training seeds,
    from one world's ``summary`` of
    :func:`hmac_mini.studies.experiment.training_seeds.training_seed_study`: the better is NF5 where
    NF5/NF is below 1 (then HMAC/NF5, else HMAC/NF); with HMAC/HMAC-ideal."""
    out = {}
    for path in PATHS:
        entry = world_summary[path]
        better = "NF5" if entry["NF5/NF"]["training_seeds"]["geometric_mean"] < 1.0 else "NF"
        ratio = entry[f"HMAC/{better}"]["training_seeds"]
        ideal = entry["HMAC/HMAC-ideal"]["training_seeds"]
        out[path] = {
            **{k: ratio[k] for k in ("geometric_mean", "low", "high", "n")},
            "better": better,
            "hmac_over_ideal": {k: ideal[k] for k in ("geometric_mean", "low", "high")},
        }
    return out


def describe(results: dict) -> str:
    lines = [
        f"regime map: {len(results['seeds'])} seeds x {results['duration_s']:g} s, "
        f"{results['condition']}"
    ]
    for entry in results["points"]:
        cells = []
        for path in PATHS:
            h = entry["summary"][path]["headroom"]
            cells.append(
                f"{path} "
                + (
                    "crash"
                    if h is None
                    else f"{h['geometric_mean']:.3f} [{h['low']:.3f}, {h['high']:.3f}]"
                )
            )
        point = ", ".join(f"{k} {v:g}" for k, v in entry["point"].items())
        lines.append(f"  {point}: " + "; ".join(cells))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog="python -m hmac_mini.studies.regime", description=__doc__.split("\n")[0]
    )
    add_flight_study_arguments(parser, "fewer points, 2 seeds of 12 s")
    args = parser.parse_args(argv)
    prepared = prepare_study(args, "regime", "regime.json")
    if prepared is None:
        return 2
    config, target = prepared
    results = regime_map(config, args.quick, args.jobs)
    target.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    print(describe(results))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
