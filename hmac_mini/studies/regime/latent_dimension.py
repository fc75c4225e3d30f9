"""The regime map along the latent dimension, in flights with ideal features (chapter 8).

    python -m hmac_mini.studies.regime.latent_dimension [--quick] [--seeds N] [--duration S]
                                                        [--jobs N] [--out DIR] [--overwrite]

The benign world plus a shape mixture (:class:`hmac_mini.world.shaped_force.ShapeMixture`,
:func:`mixture`): ``dim`` latent shapes that phi_m* does not hold, of one total size, over the
axes of :func:`points` (dim, drift, noise, size), on the non-periodic random path. The
structures are the headroom's (NF-ideal, NF5-ideal, HMAC-ideal) with phi_r* holding the
mixture's shapes exactly (:func:`point_plans`); :func:`latent_dimension_map` flies them and puts
the theory beside each point (:func:`theory_point`), :func:`point_premise` gives a point's
premise test (:mod:`hmac_mini.studies.headroom.premise`). Writes ``latent_dimension.json`` in
``--out`` (default ``<output>/regime``). Derived in chapter 8, 'The map along the latent
dimension, in flights'.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, replace

import numpy as np

from hmac_mini.command_line import OneLineParser, add_flight_study_arguments
from hmac_mini.control.gains import ADAPTIVE_GAINS, LATENT, AdaptiveGains, BlockGains
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.machine import machine_record
from hmac_mini.parallel import default_jobs, run_tasks
from hmac_mini.studies.fleet import Plan
from hmac_mini.studies.headroom.headroom import (
    STRUCTURES,
    HeadroomConfig,
    fly_records,
    ideal_recipe,
)
from hmac_mini.studies.headroom.ideal_features import LatentFeatures, ManageableFeatures
from hmac_mini.studies.headroom.premise import premise_flights
from hmac_mini.studies.record_fields import read_field
from hmac_mini.studies.regime.kalman_theory import TheoryPoint
from hmac_mini.studies.regime.theory import TheoryRow, dimension_row
from hmac_mini.studies.seed_statistics import paired_ratio
from hmac_mini.world.params import SensorParams
from hmac_mini.world.shaped_force import ShapeMixture, mixture_shapes
from hmac_mini.world.worlds import world

PATH = "random"
PATH_SEED = 1000
"""The map's path: the random one, seed PATH_SEED + the flight's seed (away from the datasets')."""
TIME_SCALE = 20.0
"""[s] the walk's time constant and the jumps' mean interval: the background draft's."""
SIZE = 0.02
"""[N] the latent mixture's total size: about the worlds' own latent force. A velocity-dependent
force of this size has a velocity gradient well below the loop's damping 2 m Lambda on the map's
path; a few times more and some flights leave the flight volume (the :data:`BEYOND` points)."""
BEYOND = 0.2
"""[N] the check where the theory says two blocks win: half the vehicle's weight in latent force."""
DIMS, QUICK_DIMS = (1, 4, 8), (1, 8)
DRIFTS, QUICK_DRIFTS = ("constant", "walk", "jumps"), ("constant", "jumps")
NOISES, QUICK_NOISES = (1.0, 3.0), (1.0,)


def mixture_scales(dim: int, seeds=range(10), duration: float = 30.0) -> tuple[float, ...]:
    """Per shape, 1 / its RMS along the map's path (seeds PATH_SEED + ``seeds``, no ramp), so
    that every shape has unit RMS there."""
    t = np.arange(0.0, duration, 0.05)
    v = np.concatenate(
        [make_trajectory(PATH, seed=PATH_SEED + s, ramp=0.0).sample(t)[:, 2:4] for s in seeds]
    )
    shapes = mixture_shapes(np.ones(dim), v[:, 0], v[:, 1])
    return tuple(float(1.0 / math.sqrt(np.mean(np.square(shapes[:, i])))) for i in range(dim))


class MixtureFeature:
    """phi_r*'s extra entries for the mixture: its dim shapes of the measured velocity.
    Picklable."""

    def __init__(self, scales: tuple[float, ...]):
        self.scales = tuple(scales)

    def __call__(self, x) -> tuple:
        x = np.asarray(x, dtype=float)
        shapes = mixture_shapes(self.scales, x[..., 0], x[..., 1])
        return tuple(shapes[..., i] for i in range(len(self.scales)))


def mixture(point: dict) -> ShapeMixture:
    """The point's shape mixture: ``dim`` shapes of size ``size / sqrt(dim)`` each: products of
    the velocities that phi_m* does not hold, each of unit RMS along the map's path and with
    its own coefficient (the total latent force's size is ``size`` [N] whatever the number of
    shapes)."""
    dim = point["dim"]
    return ShapeMixture(
        point["size"] / math.sqrt(dim), mixture_scales(dim), point["drift"], TIME_SCALE
    )


def mixture_gains(force: ShapeMixture) -> AdaptiveGains:
    """The benign latent block widened by the mixture's coefficients (per unit shape): level in
    squares with their size, change over 10 s with what a walk of that size and time scale
    gives, 2 size^2 10 / time_scale (jumps: the same second moments; constant: none)."""
    moving = (
        0.0
        if force.drift == "constant"
        else 2.0 * force.size**2 * LATENT.time_scale / force.time_scale
    )
    latent = BlockGains(
        level=math.hypot(LATENT.level, force.size),
        change=math.sqrt(LATENT.change**2 + moving),
        time_scale=LATENT.time_scale,
    )
    return replace(ADAPTIVE_GAINS, latent=latent)


def points(quick: bool) -> list[dict]:
    """dim x drift x noise at the book's size, then dims 1 and the largest beyond it (constant
    coefficients, the book's noise): where the theory says two blocks win.

    * ``dim``: the number of latent shapes (the axis along which a slow block should win, if
      anywhere: a fast block pays a variance price for every coefficient it adapts);
    * ``drift``: the coefficients constant per flight, a random walk, or jumps to new values
      at random instants, both with the background draft's time scale (:data:`TIME_SCALE`);
    * ``noise``: the motion-capture velocity noise as a multiple of the book's (the label
      noise);
    * ``size``: the book's latent size, and a check beyond the physical range where the theory
      predicts that two blocks win.
    """
    dims, drifts, noises = (
        (QUICK_DIMS, QUICK_DRIFTS, QUICK_NOISES) if quick else (DIMS, DRIFTS, NOISES)
    )
    grid = [
        {"dim": d, "drift": k, "noise": n, "size": SIZE}
        for n in noises
        for k in drifts
        for d in dims
    ]
    beyond = (dims[-1],) if quick else (dims[0], dims[-1])
    return grid + [{"dim": d, "drift": "constant", "noise": 1.0, "size": BEYOND} for d in beyond]


def point_plans(point: dict, config: HeadroomConfig) -> list[Plan]:
    """Every flight at one point: structure x seed, on the map's path: the non-periodic random
    one (:class:`hmac_mini.flight.trajectories.RandomSmooth`, path seed :data:`PATH_SEED` +
    flight seed), all through one :func:`hmac_mini.studies.fleet.fly_plans`. HMAC's latent
    gains follow the mixture's physics (:func:`mixture_gains`), as for any world."""
    force = mixture(point)
    sensors = SensorParams(velocity_noise=SensorParams().velocity_noise * point["noise"])
    scenario = replace(world("benign").scenario(config.condition), shape_mixture=force)
    features = {
        "phi_m": ManageableFeatures(),
        "phi_r": LatentFeatures(extra=(MixtureFeature(force.scales),)),
    }
    key = tuple(sorted(point.items()))
    recipes = {s: ideal_recipe(s, features, mixture_gains(force), key, sensors) for s in STRUCTURES}
    return [
        Plan(recipes[s], PATH, scenario, seed, config.duration, sensors, path_seed=PATH_SEED + seed)
        for s in STRUCTURES
        for seed in config.seeds
    ]


def point_premise(point: dict, config: HeadroomConfig, jobs: int | None = None) -> dict:
    """The premise test (:func:`hmac_mini.studies.headroom.premise.premise_flights`) at one
    point: HMAC-ideal's logged flights on the map's path, the point's features and scenario."""
    plan = point_plans(point, config)[-1]  # an HMAC-ideal flight: its recipe, scenario, sensors
    features = plan.controller.options["features"]
    return premise_flights(
        plan.controller,
        features,
        plan.scenario,
        (PATH,),
        config.seeds,
        config.duration,
        config.transient,
        plan.sensors,
        jobs,
        PATH_SEED,
    )[PATH]


def theory_point(point: dict) -> TheoryPoint:
    """The linear-Gaussian theory's point for a map point: the same number of shapes, total
    size, label noise and time scale (constant: 10^6 s; jumps: the walk's, with the same second
    moments). Approximate in the shapes (sinusoids in the paths' band) and the size (the
    theory's coefficients are zero-mean, as the mixture's are)."""
    time_scale = 1e6 if point["drift"] == "constant" else TIME_SCALE
    return TheoryPoint(
        sigma_r=point["size"],
        latent_dim=point["dim"],
        time_scale_r=time_scale,
        noise=point["noise"],
    )


def summarise(records: list[dict]) -> dict:
    """HMAC-ideal over the better one-block structure on the map's path (paired by seed), and
    the two one-block ratios."""
    ratios = {
        f"{a}/{b}": paired_ratio(records, a, b, PATH)
        for a, b in (
            ("HMAC-ideal", "NF-ideal"),
            ("HMAC-ideal", "NF5-ideal"),
            ("NF5-ideal", "NF-ideal"),
        )
    }
    better = "NF5-ideal" if ratios["NF5-ideal/NF-ideal"]["geometric_mean"] < 1.0 else "NF-ideal"
    head = ratios[f"HMAC-ideal/{better}"]
    return {
        "better_one_block": better,
        "ratios": ratios,
        "headroom": {k: head[k] for k in ("geometric_mean", "low", "high", "n", "wins")},
    }


def latent_dimension_map(config: HeadroomConfig, quick: bool, jobs: int | None = None) -> dict:
    """Fly every point x structure x seed through one fly_plans (``jobs`` workers); per point
    the summary and the theory beside it."""
    grid = points(quick)
    per_point = [point_plans(point, config) for point in grid]
    records = fly_records([plan for plans in per_point for plan in plans], config, jobs)
    theory = run_tasks(dimension_row, [theory_point(p) for p in grid], jobs or default_jobs())
    results, start = [], 0
    for point, plans, row in zip(grid, per_point, theory):
        chunk, start = records[start : start + len(plans)], start + len(plans)
        results.append(
            {"point": point, "records": chunk, "summary": summarise(chunk), "theory": row}
        )
    return {
        "format": "hmac_mini.latent_dimension",
        "machine": machine_record(),
        "path": PATH,
        "condition": config.condition,
        "seeds": list(config.seeds),
        "duration_s": config.duration,
        "transient_s": config.transient,
        "time_scale_s": TIME_SCALE,
        "points": results,
    }


@dataclass(frozen=True)
class DimensionPoint:
    """One point of :func:`latent_dimension_map`'s ``points``, read by name: where it lies
    (number of shapes, drift, size, noise), its headroom and the theory beside it."""

    record: dict

    def _get(self, key: str):
        return read_field(self.record, key, "a latent-dimension map's point")

    def _point(self, key: str):
        return read_field(self._get("point"), key, "a latent-dimension point's coordinates")

    @property
    def dim(self) -> int:
        """Its number of latent shapes."""
        return self._point("dim")

    @property
    def drift(self) -> str:
        """How its coefficients move (``constant``, or one of :data:`DRIFTS`' others)."""
        return self._point("drift")

    @property
    def size(self) -> float:
        """The latent force's total size [N]."""
        return self._point("size")

    @property
    def noise(self) -> float:
        """The label noise as a multiple of the book's."""
        return self._point("noise")

    @property
    def point(self) -> dict:
        """Its coordinates as written: ``dim``, ``drift``, ``noise``, ``size``."""
        return self._get("point")

    @property
    def headroom(self) -> dict:
        """HMAC-ideal over the better one-block structure, a paired ratio with its interval."""
        return read_field(self._get("summary"), "headroom", "a latent-dimension point's summary")

    @property
    def better_one_block(self) -> str:
        """The one-block structure the headroom is taken against ("NF-ideal", "NF5-ideal")."""
        return read_field(self._get("summary"), "better_one_block", "a latent-dimension summary")

    @property
    def records(self) -> list[dict]:
        """One record per flight at this point."""
        return self._get("records")

    @property
    def theory(self) -> TheoryRow:
        """The linear-Gaussian theory at this point."""
        return TheoryRow(self._get("theory"))


@dataclass(frozen=True)
class LatentDimensionMap:
    """What :func:`latent_dimension_map` returns and writes, read by name."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> LatentDimensionMap:
        """The map as :func:`latent_dimension_map` wrote it."""
        return cls(record)

    @property
    def points(self) -> list[DimensionPoint]:
        """The map's points, in :func:`points`' order."""
        return [DimensionPoint(e) for e in read_field(self.record, "points", "the latent map")]


def config_for(
    quick: bool, seeds: int | None = None, duration: float | None = None
) -> HeadroomConfig:
    """Quick: 3 seeds of 12 s, 4 s skipped; full: 10 seeds of 30 s, 5 s skipped."""
    n = (3 if quick else 10) if seeds is None else int(seeds)
    base = HeadroomConfig.make(
        quick, n, (12.0 if quick else 30.0) if duration is None else duration
    )
    return base


def describe(results: dict) -> str:
    lines = [
        f"latent dimension map: {len(results['seeds'])} seeds x {results['duration_s']:g} s on the "
        f"{results['path']} path, {results['condition']}"
    ]
    for entry in results["points"]:
        h, p = entry["summary"]["headroom"], entry["point"]
        lines.append(
            f"  dim {p['dim']}, {p['drift']}, noise {p['noise']:g}, size {p['size']:g} N: headroom "
            f"{h['geometric_mean']:.3f} [{h['low']:.3f}, {h['high']:.3f}] "
            f"(vs {entry['summary']['better_one_block']}); theory {entry['theory']['position']:.3f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(
        prog="python -m hmac_mini.studies.regime.latent_dimension",
        description=__doc__.split("\n")[0],
    )
    add_flight_study_arguments(parser, "fewer points, 3 seeds of 12 s")
    args = parser.parse_args(argv)
    from hmac_mini.paths import OutputFolderError, output_dir, prepare_folder

    try:
        config = config_for(args.quick, args.seeds, args.duration)
        if args.jobs < 1:
            raise ValueError(f"--jobs must be at least 1, got {args.jobs}")
        folder = prepare_folder(args.out) if args.out is not None else output_dir("regime")
    except (ValueError, OutputFolderError) as error:
        parser.error(str(error))
    target = folder / "latent_dimension.json"
    if target.exists() and not args.overwrite:
        parser.error(f"{target} exists; pass --overwrite or another --out")
    results = latent_dimension_map(config, args.quick, args.jobs)
    target.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    print(describe(results))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
