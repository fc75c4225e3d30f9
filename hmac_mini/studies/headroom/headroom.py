"""A world's headroom: what a perfectly learned hierarchy could gain there (chapter 8).

    python -m hmac_mini.studies.headroom --world NAME [--quick] [--seeds N] [--duration S]
                                         [--jobs N] [--out DIR] [--overwrite]

Three structures (:data:`STRUCTURES`: NF-ideal, NF5-ideal, HMAC-ideal) fly the ideal features
of :mod:`hmac_mini.studies.headroom.ideal_features` with the world's gains, all on the composite
adaptation law of paper eqs. 6-8. :func:`headroom` flies them; :func:`summarise` gives the
headroom on each path, HMAC-ideal's MSE over that of the better one-block structure, paired by
flight seed. Writes ``headroom_<world>.json`` in ``--out`` (default ``<output>/headroom``);
refuses to replace one unless ``--overwrite``. Every world's headroom is frozen in
``frozen_headroom/`` (:func:`frozen_results`, with the fingerprint of :func:`world_fingerprint`
over the code of :func:`code_tree`). Derived in chapter 8, 'Ideal features: what the hierarchy
could buy'.
"""

from __future__ import annotations

import ast
import hashlib
import json
import sys
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hmac_mini.command_line import OneLineParser, add_flight_study_arguments
from hmac_mini.control.adaptive_controller import CompositeAdaptiveController
from hmac_mini.control.gains import AdaptiveGains, adaptive_gains
from hmac_mini.flight.simulator import FlightResult
from hmac_mini.paths import OutputFolderError, output_dir, prepare_folder
from hmac_mini.studies.fleet import ControllerRecipe, Plan, fly_plans
from hmac_mini.studies.headroom.ideal_features import ideal_features
from hmac_mini.studies.headroom.representation import Joined
from hmac_mini.studies.record_fields import read_field
from hmac_mini.studies.seed_statistics import paired_ratio
from hmac_mini.world.environment import Scenario
from hmac_mini.world.latent import air_plate
from hmac_mini.world.params import SensorParams
from hmac_mini.world.wind import TEST_CONDITION
from hmac_mini.world.worlds import World, world, world_names

STRUCTURES = ("NF-ideal", "NF5-ideal", "HMAC-ideal")
"""The three controllers on the ideal features, with the world's gains
(:func:`hmac_mini.control.gains.adaptive_gains`), all on the composite adaptation law of paper
eqs. 6-8 (:class:`hmac_mini.control.adaptive_controller.CompositeAdaptiveController`):

    ============ ==================================================================
    NF-ideal     phi_m* in one fast block (the manageable gains)
    NF5-ideal    [phi_m*, phi_r*] in one fast block: the right shapes, no hierarchy
    HMAC-ideal   phi_m* fast, phi_r* slow: block-diagonal lambda and Q (eqs. 7-8)
    ============ ==================================================================
"""
PATHS = ("figure8", "wave")
FORMAT = "hmac_mini.headroom"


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


PACKAGE = Path(__file__).resolve().parents[2]
"""The ``hmac_mini`` package folder, whose force-law sources :func:`force_law_digest` reads."""

FORCE_LAW_SOURCES = ("world", "studies/headroom/ideal_features.py")
"""What the forces of a headroom flight come from, relative to :data:`PACKAGE`: every module of
the world package (the drag laws and their constants, the air plates, the fans' wind, the latent
processes and their random streams, the named worlds) and the ideal features the structures fly.
A folder covers every module in it, so a new force-law module is covered the day it is added."""


def _one_name_imports(statement: ast.Import | ast.ImportFrom) -> list[ast.stmt]:
    """An import statement as one statement per name it binds."""
    if isinstance(statement, ast.Import):
        return [ast.Import(names=[name]) for name in statement.names]
    return [
        ast.ImportFrom(module=statement.module, names=[name], level=statement.level)
        for name in statement.names
    ]


def _in_one_order(statements: list[ast.stmt]) -> list[ast.stmt]:
    """``statements`` with every run of consecutive imports in one order (one name each, sorted),
    so that sorting or merging imports (``ruff check --select I --fix``) changes nothing."""
    ordered, imports = [], []
    for statement in [*statements, None]:
        if isinstance(statement, (ast.Import, ast.ImportFrom)):
            imports.extend(_one_name_imports(statement))
            continue
        ordered.extend(sorted(imports, key=ast.dump))
        imports = []
        if statement is not None:
            ordered.append(statement)
    return ordered


class _CodeOnly(ast.NodeTransformer):
    """Drops every bare string statement (docstrings, and the strings that document a constant)
    and puts every run of imports in one order."""

    def visit_Expr(self, node: ast.Expr) -> ast.Expr | None:
        documentation = isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)
        return None if documentation else node

    def generic_visit(self, node: ast.AST) -> ast.AST:
        super().generic_visit(node)
        for field in ("body", "orelse", "finalbody"):
            statements = getattr(node, field, None)
            if isinstance(statements, list):
                setattr(node, field, _in_one_order(statements))
        return node


def code_tree(source: str) -> str:
    """The syntax tree of Python ``source`` without its bare string statements (docstrings, and
    the strings that document a constant), its imports in one order, as :func:`ast.dump` text.
    Rewording a comment or a docstring, laying the code out differently (line breaks, brackets,
    quotes, trailing commas: what ``ruff format`` changes) or sorting its imports leaves it
    unchanged; any other change to a statement or a constant changes it."""
    return ast.dump(_CodeOnly().visit(ast.parse(source)))


def force_law_digest(package: Path = PACKAGE) -> str:
    """SHA-256 over the code (:func:`code_tree`) of every module of :data:`FORCE_LAW_SOURCES`
    under ``package``, each with its path, in sorted order."""
    digest = hashlib.sha256()
    for entry in FORCE_LAW_SOURCES:
        path = Path(package) / entry
        for module in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(module.relative_to(package).as_posix().encode() + b"\0")
            digest.update(code_tree(module.read_text()).encode() + b"\0")
    return digest.hexdigest()


def world_fingerprint(world_name: str, package: Path = PACKAGE) -> str:
    """A hash of everything that defines a world's flights and its gains: the World record, its
    air plates, its gains and the code of the force laws and ideal features
    (:func:`force_law_digest` of ``package``). Two results files with the same fingerprint were
    flown in the same world, under the same force laws, with the same features and gains. The
    simulator's stepping and the controllers' code are not part of it: the reference flights of
    ``tests/flight/golden.py`` pin those."""
    the_world = world(world_name)
    plates = [
        air_plate(name)
        for name in (the_world.training_plate, the_world.test_plate, the_world.transfer_plate)
    ]
    text = (
        repr(replace(the_world, summary=""))
        + repr(plates)
        + repr(adaptive_gains(world_name))
        + force_law_digest(package)
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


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


# --- the frozen headroom ---------------------------------------------------------------------
FROZEN = Path(__file__).resolve().parent / "frozen_headroom"
"""The worlds' frozen headroom files, ``headroom_<world>.json`` (README.md there)."""


class FrozenHeadroomError(ValueError):
    """A frozen headroom file that is missing or no longer belongs to today's world and gains."""


def frozen_results(world_name: str, folder: Path = FROZEN) -> dict:
    """A world's frozen headroom results (the file :func:`headroom` wrote when it was frozen),
    checked to belong to today's world and gains: a :class:`FrozenHeadroomError` that says what
    to do when its fingerprint is not :func:`world_fingerprint` ``(world_name)``.

    Every world's headroom was flown once, before any learned controller flew there, and
    frozen in ``frozen_headroom/`` (its README lists them) with the fingerprint of the world,
    force laws, ideal features and gains it was flown with; this is the one reader of those
    files."""
    path = Path(folder) / f"headroom_{world_name}.json"
    if not path.is_file():
        raise FrozenHeadroomError(
            f"no frozen headroom for world {world_name!r}: {path} does not exist "
            f"(frozen worlds: {', '.join(sorted(frozen_worlds(folder))) or 'none'})"
        )
    results = json.loads(path.read_text())
    today = world_fingerprint(world_name)
    if results.get("world_fingerprint") != today:
        raise FrozenHeadroomError(
            f"{path} was flown in world {world_name!r} with fingerprint "
            f"{results.get('world_fingerprint')}, but today's world and gains give {today}: the "
            "world, its air plates, its gains, the force laws or the ideal features changed "
            "after the headroom was frozen. Undo that change, or, if it is meant, fly the "
            "headroom again and freeze it (python -m hmac_mini.studies.headroom --world "
            f"{world_name} --seeds 10 --out {path.parent} --overwrite) and update the table in "
            "README.md there"
        )
    return results


def frozen_worlds(folder: Path = FROZEN) -> list[str]:
    """The worlds with a frozen headroom file in ``folder``."""
    return sorted(p.stem.removeprefix("headroom_") for p in Path(folder).glob("headroom_*.json"))


def geometric_mean_mse(records: list[dict], structure: str, path: str) -> float | None:
    values = [
        r["mse_m2"] for r in records if r["controller"] == structure and r["scenario"] == path
    ]
    if not values or any(v is None for v in values):
        return None  # a crash: this structure cannot be the better one
    return float(np.exp(np.mean(np.log(values))))


def summarise(records: list[dict]) -> dict:
    """Per path: each structure's geometric-mean MSE, the pairwise ratios and the headroom.

    The **headroom** on a path is HMAC-ideal's MSE over that of the better of NF-ideal and
    NF5-ideal (the one with the smaller geometric-mean MSE over the seeds), paired by flight
    seed: the geometric mean of the per-seed ratios with the t-interval of their logs
    (:func:`hmac_mini.studies.seed_statistics.paired_ratio`). Below 1 the hierarchy's
    structure alone pays; about 1, no learning of phi_r could make HMAC beat Neural-Fly there.
    """
    out = {}
    for path in PATHS:
        means = {s: geometric_mean_mse(records, s, path) for s in STRUCTURES}
        one_block = [s for s in ("NF-ideal", "NF5-ideal") if means[s] is not None]
        better = min(one_block, key=lambda s: means[s]) if one_block else None
        ratios = {
            f"{a}/{b}": paired_ratio(records, a, b, path)
            for a, b in (
                ("HMAC-ideal", "NF-ideal"),
                ("HMAC-ideal", "NF5-ideal"),
                ("NF5-ideal", "NF-ideal"),
            )
        }
        head = ratios[f"HMAC-ideal/{better}"] if better else None
        out[path] = {
            "geometric_mean_mse_m2": means,
            "better_one_block": better,
            "ratios": ratios,
            "headroom": None
            if head is None
            else {k: head[k] for k in ("geometric_mean", "low", "high", "n", "wins")},
        }
    return out


@dataclass(frozen=True)
class HeadroomSummary:
    """:func:`summarise`'s per-path summary, read by name: the headroom, the better one-block
    structure, each structure's geometric-mean MSE and the pairwise ratios. ``record`` is the
    JSON as written (a world's file, a regime point's ``summary``)."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> HeadroomSummary:
        """The summary of a headroom file or a regime point (its ``summary``)."""
        return cls(record)

    @property
    def paths(self) -> list[str]:
        """The paths it has ("figure8", "wave")."""
        return list(self.record)

    def _path(self, path: str) -> dict:
        return read_field(self.record, path, "the headroom summary")

    def headroom(self, path: str) -> dict | None:
        """The headroom on ``path``: HMAC-ideal's MSE over the better one-block structure's, as
        a paired ratio (``geometric_mean``, ``low``, ``high``, ``n``, ``wins``); None where the
        one-block structures both crashed."""
        return read_field(self._path(path), "headroom", f"the headroom summary of {path!r}")

    def better_one_block(self, path: str) -> str | None:
        """The one-block structure with the smaller geometric-mean MSE on ``path``
        ("NF-ideal" or "NF5-ideal"); None where both crashed."""
        return read_field(self._path(path), "better_one_block", f"the headroom summary of {path!r}")

    def mses(self, path: str) -> dict[str, float | None]:
        """Each structure's geometric-mean position MSE [m^2] over the seeds on ``path``, by
        structure; None after a crash."""
        return read_field(self._path(path), "geometric_mean_mse_m2", f"the summary of {path!r}")

    def mse(self, path: str, structure: str) -> float | None:
        """One structure's geometric-mean position MSE [m^2] on ``path`` (:meth:`mses`)."""
        return read_field(self.mses(path), structure, f"the geometric-mean MSEs on {path!r}")

    def ratio(self, path: str, pair: str) -> dict:
        """The paired ratio ``pair`` ("HMAC-ideal/NF-ideal", ...) on ``path``."""
        ratios = read_field(self._path(path), "ratios", f"the headroom summary of {path!r}")
        return read_field(ratios, pair, f"the ratios on {path!r}")


@dataclass(frozen=True)
class HeadroomResults:
    """What :func:`headroom` returns and writes (``headroom_<world>.json``), read by name."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> HeadroomResults:
        """A world's headroom results, as :func:`headroom` wrote them."""
        return cls(record)

    @classmethod
    def frozen(cls, world_name: str, folder: Path = FROZEN) -> HeadroomResults:
        """A world's frozen headroom (:func:`frozen_results`, which checks its fingerprint)."""
        return cls(frozen_results(world_name, folder))

    def _get(self, key: str):
        return read_field(self.record, key, "the headroom results")

    @property
    def summary(self) -> HeadroomSummary:
        """The headroom per path (:func:`summarise`)."""
        return HeadroomSummary(self._get("summary"))

    @property
    def records(self) -> list[dict]:
        """One record per flight (:func:`flight_record`)."""
        return self._get("records")

    @property
    def duration_s(self) -> float:
        """Each flight's duration [s]."""
        return self._get("duration_s")

    @property
    def transient_s(self) -> float:
        """The start-up transient left out of every MSE [s]."""
        return self._get("transient_s")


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
