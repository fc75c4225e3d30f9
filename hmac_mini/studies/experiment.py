"""The paper's flight experiment (Sec. IV-D, Table I) in simulation.

    python -m hmac_mini.experiment [--quick] [--seeds N] [--jobs N] [--out DIR]
                                   [--controllers NAME ...] [--scenarios NAME ...]
                                   [--duration S] [--overwrite]

**Protocol** (the paper's, Sec. IV-C/D). The learned features are trained once, on the
book's training flights: the three training conditions (no wind, wind 1, wind 2) with
air plate type 1 (:mod:`hmac_mini.studies.book_models`). Every controller then flies in the
unseen test condition wind3:

    ================= ============ ========== =========================================
    scenario          trajectory   air plate  what it tests
    ================= ============ ========== =========================================
    figure8           figure-8     type 1     a new wind, the training vehicle
    wave              wave         type 1     a new wind and a new path
    figure8-transfer  figure-8     type 2     ... and a new air plate, models not retrained
    wave-transfer     wave         type 2     ... both
    ================= ============ ========== =========================================

with the six controllers of :mod:`hmac_mini.control.factory` (PID, INDI, NF-C, NF, HMAC,
oracle), each over the same seeds. Two more, outside Table I, can be asked for to tell
*why* HMAC and NF differ (:data:`DIAGNOSTIC_CONTROLLERS`): NF5 (one block of five DAIML
features) and HMAC-phi_m (HMAC's manageable network without its latent one).

**What is measured**, per controller x scenario x seed: the position error
e(t) = ||p(t) - p_d(t)|| of the *true* position (the simulator knows it; motion capture
would add its 0.5 mm noise), counted after a start-up transient ``transient`` (the
trajectories ramp in over 2 s and a^ starts from zero). From it the mean-square error

    MSE = mean_t e(t)^2   over t >= transient    (Table I's "mean-square error")

and RMSE = sqrt(MSE), per axis too; for the adaptive controllers also the error of their
force estimate and the position error it alone would cause (:func:`estimate_error_effect`).
A flight that leaves the flight volume, tilts past
80 deg or returns NaN is a crash (:class:`hmac_mini.flight.simulator.FlightStatus`): it has no MSE
and the table prints "crash" as the paper does (with the count: "crash (3/20)").

**Statistics.** Each table cell is the mean over seeds with a 95 % Student-t interval,
mean +- t_{0.975, n-1} s / sqrt(n) (s: the sample standard deviation over seeds). The
seeds are *common random numbers*: the simulator gives every controller of one seed the
same wind turbulence, latent realisation (battery, draft, plate flutter) and sensor
noise (:mod:`hmac_mini.flight.simulator`). So two controllers are best compared *paired*, seed by
seed: the HMAC/NF ratio r_i = MSE_HMAC,i / MSE_NF,i is summarised by its geometric mean
exp(mean log r_i) with the t-interval of mean log r_i mapped back through exp (the log
makes the ratio symmetric: 0.8 and 1.25 are equally far from 1). Only seeds on which both
controllers completed enter a ratio.

**Reproducibility.** Every number is a function of the seeds and the configuration:
flights are independent tasks, run in ``--jobs N`` processes that fly the same features
(forked copies on Linux; elsewhere spawned, each loading the parent's cache) and put back
in a fixed order, so any N gives identical results.
``results.json`` holds the configuration, the simulator's fingerprint
(:func:`hmac_mini.studies.book_data.simulator_fingerprint`), a fingerprint of the features
(their outputs on fixed inputs), one record per flight and the summary; it contains no
times or paths, so two runs write identical files. The run refuses to replace an existing
``results.json`` unless ``--overwrite`` is given (or ``--out`` names a new folder).

**Outputs** in ``--out`` (default ``<output>/experiment`` or ``<output>/experiment_quick``):
``results.json``, ``table.md`` (laid out like Table I, the paper's numbers beside ours)
and one rerun recording per scenario, ``experiment_<scenario>.rrd``, in which all
controllers' flights of one seed (``showcase_seed``) can be compared side by side.

Full mode: 20 seeds, 60 s flights (ten figure-8 loops, the length of the paper's data
flights), the first 5 s skipped. Quick mode: 3 seeds, 12 s flights, 4 s skipped.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy import signal

from hmac_mini.studies.book_data import simulator_fingerprint
from hmac_mini.control.factory import CONTROLLER_NAMES, make_controller
from hmac_mini.world.environment import Scenario
from hmac_mini.flight.simulator import FlightLog, Simulator
from hmac_mini.control.gains import BANDWIDTH
from hmac_mini.world.params import SensorParams, VehicleParams
from hmac_mini.paths import output_dir, quick_mode
from hmac_mini.data.residual import D_IN
from hmac_mini.studies.seed_statistics import paired_ratio, t_interval
from hmac_mini.flight.trajectories import make_trajectory

FORMAT = "hmac_mini.experiment"
SCHEMA_VERSION = 1
DIAGNOSTIC_CONTROLLERS: dict[str, tuple[str, str, str]] = {
    "NF5": ("NF", "NF5", "Neural-Fly's law (eqs. 6-8, one block) with a 5-feature DAIML phi_m: as many "
                         "features as HMAC's 3 + 2, without the hierarchy"),
    "HMAC-phi_m": ("NF", "HMAC", "Neural-Fly's law with HMAC's phi_m alone (its phi_r left out): what "
                                 "HMAC's manageable network does without the latent one"),
}
"""Controllers outside Table I, for telling apart *why* HMAC and NF differ: name ->
(the law of :func:`hmac_mini.control.factory.make_controller`, the book model whose features it
flies, what it isolates). Run only when asked for (``--controllers ... NF5 HMAC-phi_m``)."""

ALL_CONTROLLERS = CONTROLLER_NAMES + tuple(DIAGNOSTIC_CONTROLLERS)
LEARNED = ("NF", "HMAC") + tuple(DIAGNOSTIC_CONTROLLERS)
"""The controllers that need trained features (from :mod:`hmac_mini.studies.book_models`)."""
ADAPTIVE = ("NF-C",) + LEARNED


# --- the scenarios -------------------------------------------------------------------------------
@dataclass(frozen=True)
class ExperimentScenario:
    """One column of Table I: a trajectory flown in a wind condition with an air plate.

    The paper's four scenarios use only the first four fields. Two more exist for studies
    around them, never for Table I itself: ``sensors`` changes the motion-capture noise (the
    adaptive controllers are told it, as their label noise R is computed from it), and
    ``constant_force`` adds a constant world force [N] (see
    :class:`hmac_mini.world.environment.Scenario`), e.g. so that a test can build a scenario in
    which every flight crashes and check that the table says so.
    """

    name: str
    trajectory: str
    plate: str
    condition: str = "wind3"
    label: str = ""
    constant_force: tuple[float, float] = (0.0, 0.0)
    sensors: SensorParams = SensorParams()

    def scenario(self) -> Scenario:
        return Scenario(self.condition, self.plate, constant_force=self.constant_force)


SCENARIOS: dict[str, ExperimentScenario] = {
    s.name: s for s in (
        ExperimentScenario("figure8", "figure8", "type1", label="Figure 8"),
        ExperimentScenario("wave", "wave", "type1", label="Wave"),
        ExperimentScenario("figure8-transfer", "figure8", "type2", label="Figure8-transfer"),
        ExperimentScenario("wave-transfer", "wave", "type2", label="Wave-transfer"),
    )
}
SCENARIO_NAMES = tuple(SCENARIOS)

PAPER_TABLE_I: dict[str, dict[str, float | str]] = {
    "PID": {"figure8": 0.251, "wave": "crash", "figure8-transfer": "-", "wave-transfer": "crash"},
    "INDI": {"figure8": 0.312, "wave": "crash", "figure8-transfer": "-", "wave-transfer": "crash"},
    "NF": {"figure8": 0.036, "wave": 0.059, "figure8-transfer": 0.047, "wave-transfer": "crash"},
    "HMAC": {"figure8": 0.027, "wave": 0.042, "figure8-transfer": 0.037, "wave-transfer": 0.051},
}
"""Table I of the paper as printed: "mean-square error", unit not stated; "-": not flown.
NF-C and the oracle are not in the paper."""


# --- the configuration ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ExperimentConfig:
    """How long, how many seeds, what is skipped. Use :func:`default_config`."""

    quick: bool
    seeds: tuple[int, ...]
    duration: float  # [s] per flight
    transient: float  # [s] skipped at the start of every flight
    showcase_seed: int  # the seed whose flights are drawn in the recordings

    def __post_init__(self):
        if not self.seeds:
            raise ValueError("the experiment needs at least one seed")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct, got {self.seeds}")
        if not (self.duration > self.transient >= 0):
            raise ValueError(f"need duration > transient >= 0, got {self.duration} and {self.transient}")
        if self.showcase_seed not in self.seeds:
            raise ValueError(f"the showcase seed {self.showcase_seed} is not among the seeds {self.seeds}")


FULL_SEEDS, QUICK_SEEDS = 20, 3


def default_config(quick: bool | None = None, n_seeds: int | None = None,
                   duration: float | None = None) -> ExperimentConfig:
    """Full mode: 20 seeds x 60 s, 5 s skipped; quick: 3 seeds x 12 s, 4 s skipped.

    Seeds are 0 .. n_seeds - 1. (The book's training flights use 32-bit seeds hashed from
    their own base seed, :func:`hmac_mini.data.dataset.collect`, so no test flight shares a
    latent realisation with a training flight.)
    """
    quick = quick_mode() if quick is None else quick
    n = (QUICK_SEEDS if quick else FULL_SEEDS) if n_seeds is None else int(n_seeds)
    if n < 1:
        raise ValueError(f"--seeds must be at least 1, got {n}")
    duration = (12.0 if quick else 60.0) if duration is None else float(duration)
    transient = 4.0 if quick else 5.0
    if duration <= transient:
        raise ValueError(f"--duration must exceed the {transient} s start-up transient, got {duration}")
    return ExperimentConfig(quick=quick, seeds=tuple(range(n)), duration=duration, transient=transient,
                            showcase_seed=0)


# --- the learned features ------------------------------------------------------------------------
class BookFeatures:
    """The book's trained features (:mod:`hmac_mini.studies.book_models`): NF, HMAC, and for the
    diagnostics NF5 and HMAC's phi_m alone.

    The parent's :meth:`load` trains the models the first time and caches them, so training
    happens once, in the parent, before any flight. Forked workers inherit what it loaded;
    spawned workers (not on Linux) call :meth:`load` themselves and read that cache: the
    object holds only the mode, so it pickles.
    """

    def __init__(self, quick: bool):
        self.quick = bool(quick)

    def load(self) -> dict[str, dict]:
        # book_models trains NF, HMAC and NF5 on first use and caches them; later calls, in
        # this process or another, load the cache. Its features() are book_features(name).
        from hmac_mini.studies.book_models import book_models

        models = book_models(self.quick, output_dir())
        features = {name: models[name].features() for name in ("NF", "HMAC", "NF5")}
        features["HMAC-phi_m"] = {"phi_m": features["HMAC"]["phi_m"]}
        return features

    def describe(self) -> dict:
        return {"source": "hmac_mini.studies.book_models.book_models (book_features)", "quick": self.quick}


class FixedFeatures:
    """Features given directly, {"NF": {"phi_m": f}, "HMAC": {"phi_m": f, "phi_r": g}}.

    For tests and exercises. With ``jobs > 1`` the functions must be picklable (module-level
    functions are).
    """

    def __init__(self, features: Mapping[str, Mapping], description: str = "fixed functions"):
        self.features = {name: dict(value) for name, value in features.items()}
        self.description = description

    def load(self) -> dict[str, dict]:
        return self.features

    def describe(self) -> dict:
        return {"source": self.description}


def features_fingerprint(features: Mapping[str, Mapping]) -> dict[str, str]:
    """Per controller, a hash of its feature functions' outputs on 64 fixed inputs: two runs
    with the same fingerprint flew the same functions, however they were stored."""
    rng = np.random.default_rng(12345)
    inputs = np.column_stack([rng.uniform(-1.5, 1.5, (64, 2)), np.cos(rng.uniform(-0.5, 0.5, 64)),
                              np.sin(rng.uniform(-0.5, 0.5, 64)), rng.uniform(0.6, 1.4, (64, 2))])
    assert inputs.shape[1] == D_IN
    out = {}
    for name in sorted(features):
        digest = hashlib.sha256()
        for key in ("phi_m", "phi_r"):
            phi = features[name].get(key)
            if phi is None:
                continue
            values = np.array([np.asarray(phi(x), dtype=float) for x in inputs])
            digest.update(key.encode() + np.round(values, 12).tobytes())
        out[name] = digest.hexdigest()[:12]
    return out


# --- one flight ----------------------------------------------------------------------------------
@dataclass
class Flight:
    """One flight's outcome; ``log`` and ``estimate`` are kept for the showcase seed only."""

    record: dict
    log: FlightLog | None = None
    estimate: np.ndarray | None = None  # Phi a^ per tick (N, 2), adaptive controllers only


def flight_record(log: FlightLog, controller: str, scenario: str, seed: int, transient: float,
                  estimate: np.ndarray | None = None) -> dict:
    """The numbers of one flight (see the module docstring); None where a crash leaves none.

    ``estimate`` (N, 2): the force Phi a^ an adaptive controller cancelled at each tick.
    Two diagnostics of it are recorded (never seen by the controller): its RMS error against
    the simulator's force per axis (``force_rmse_x_N``, ``force_rmse_z_N``), and the RMS of
    the position error that this force error alone would cause (``estimate_error_effect_m``,
    :func:`estimate_error_effect`): the feedback filters the force error, so its slow part
    moves the vehicle and its fast part hardly does.
    """
    status = log.status
    record = {"controller": controller, "scenario": scenario, "seed": int(seed),
              "crashed": bool(status.crashed), "crash_reason": status.reason or None,
              "crash_time_s": float(status.time) if status.crashed else None,
              "mse_m2": None, "rmse_m": None, "rmse_x_m": None, "rmse_z_m": None, "max_error_m": None,
              "force_rmse_x_N": None, "force_rmse_z_N": None, "estimate_error_effect_m": None}
    if status.crashed:
        return record
    keep = log.t >= transient
    error = (log.p - log.p_d)[keep]
    squared = (error**2).sum(axis=1)
    mse = float(squared.mean())
    record.update(mse_m2=mse, rmse_m=math.sqrt(mse),
                  rmse_x_m=float(np.sqrt(np.mean(error[:, 0] ** 2))),
                  rmse_z_m=float(np.sqrt(np.mean(error[:, 1] ** 2))),
                  max_error_m=float(np.sqrt(squared.max())))
    if estimate is not None:
        force_error = (estimate - log.f_true)[keep]
        effect = estimate_error_effect(estimate - log.f_true, log.meta["control_dt"])[keep]
        record.update(force_rmse_x_N=float(np.sqrt(np.mean(force_error[:, 0] ** 2))),
                      force_rmse_z_N=float(np.sqrt(np.mean(force_error[:, 1] ** 2))),
                      estimate_error_effect_m=float(np.sqrt(np.mean((effect**2).sum(axis=1)))))
    return record


def estimate_error_effect(force_error: np.ndarray, dt: float, mass: float = VehicleParams().mass,
                          bandwidth: float = BANDWIDTH) -> np.ndarray:
    """The position error (N, 2) [m] that a force-estimate error Phi a^ - f (N, 2) [N] alone causes.

    With eq. 6's control law the closed loop is m s' + K s = -(Phi a^ - f) (paper Sec. III-D,
    :mod:`hmac_mini.control.adaptive_controller`) and s = q~' + Lambda q~; with K = m Lambda
    (:mod:`hmac_mini.control.gains`) that is q~ = -(Phi a^ - f) / (m (s + Lambda)^2) in the Laplace
    variable s: a double low-pass at Lambda = 4.5 rad/s. Discretised with a zero-order hold
    over the control period (the estimate is held for one period). It leaves out what no
    estimate changes: the attitude loop's lag and the sensor noise.
    """
    num, den, _ = signal.cont2discrete(([-1.0 / mass], [1.0, 2.0 * bandwidth, bandwidth**2]), dt, method="zoh")
    return signal.lfilter(np.ravel(num), den, np.asarray(force_error, dtype=float), axis=0)


def fly(controller: str, spec: ExperimentScenario, seed: int, config: ExperimentConfig,
        features: Mapping[str, Mapping], keep_log: bool = False) -> Flight:
    """Fly one controller through one scenario with one seed; the experiment's unit of work."""
    sim = Simulator(spec.scenario(), sensors=spec.sensors)
    adaptive = controller in ADAPTIVE
    law = DIAGNOSTIC_CONTROLLERS[controller][0] if controller in DIAGNOSTIC_CONTROLLERS else controller
    options = {"sensors": spec.sensors, "record": True} if adaptive else {}
    c = make_controller(law, features=features[controller] if controller in LEARNED else None,
                        truth=sim.truth_probe() if controller == "oracle" else None, **options)
    c.name = controller
    log = sim.fly(c, make_trajectory(spec.trajectory), config.duration, seed)
    estimate = c.history()["force"] if adaptive else None
    record = flight_record(log, controller, spec.name, seed, config.transient, estimate)
    return Flight(record, log, estimate) if keep_log else Flight(record)


# Worker processes. On Linux they are forked: each starts as a copy of the parent, with the
# features the parent loaded already in memory, bit for bit (nothing is pickled but the
# tasks and the results), and without re-running the caller's script. Elsewhere they are
# spawned: each imports hmac_mini afresh and loads the features from the cache the parent
# wrote; the calling script must then guard its top level with `if __name__ == "__main__":`
# (multiprocessing re-imports it), and a chapter should be run with jobs=1 there.
_WORKER: dict = {}


def workers_are_forked() -> bool:
    """True where worker processes start as forked copies of this one (Linux)."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def _process_context():
    return multiprocessing.get_context("fork" if workers_are_forked() else "spawn")


def _worker_init(source) -> None:
    if "features" not in _WORKER:  # a forked worker has the parent's already
        _WORKER["features"] = source.load()


def _worker_fly(task) -> Flight:
    controller, spec, seed, config, keep_log = task
    return fly(controller, spec, seed, config, _WORKER["features"], keep_log)


# --- statistics (the generic part lives in seed_statistics) ---------------------------------------
def summarise(records: Sequence[dict], controllers: Sequence[str], scenarios: Sequence[str]) -> dict:
    """Per controller x scenario: crashes, MSE, RMSE and the force-estimate diagnostics (mean
    and 95 % t-interval over the completed seeds); and per scenario the paired ratios of
    :data:`PAIRS` whose two controllers both flew (HMAC/NF first)."""
    cells: dict[str, dict[str, dict]] = {}
    for c in controllers:
        cells[c] = {}
        for s in scenarios:
            rows = [r for r in records if r["controller"] == c and r["scenario"] == s]
            done = [r for r in rows if not r["crashed"]]
            cells[c][s] = {
                "flights": len(rows),
                "crashes": len(rows) - len(done),
                "mse_m2": t_interval([r["mse_m2"] for r in done]),
                "rmse_m": t_interval([r["rmse_m"] for r in done]),
                "rmse_x_m": t_interval([r["rmse_x_m"] for r in done]),
                "rmse_z_m": t_interval([r["rmse_z_m"] for r in done]),
                "force_rmse_x_N": t_interval([r["force_rmse_x_N"] for r in done if r["force_rmse_x_N"] is not None]),
                "force_rmse_z_N": t_interval([r["force_rmse_z_N"] for r in done if r["force_rmse_z_N"] is not None]),
                "estimate_error_effect_m": t_interval([r["estimate_error_effect_m"] for r in done
                                                       if r["estimate_error_effect_m"] is not None]),
            }
    summary = {"cells": cells, "ratios": {}}
    for numerator, denominator in PAIRS:
        if numerator in controllers and denominator in controllers:
            summary["ratios"][f"{numerator}/{denominator}"] = {
                s: paired_ratio(records, numerator, denominator, s) for s in scenarios}
    return summary


PAIRS = (("HMAC", "NF"), ("NF5", "NF"), ("HMAC-phi_m", "NF"), ("HMAC", "HMAC-phi_m"), ("INDI", "NF-C"))
"""The paired MSE ratios the summary reports when both controllers flew: HMAC/NF is the
paper's comparison; the others separate its causes (see :data:`DIAGNOSTIC_CONTROLLERS`)."""


def paper_ratio(scenario: str) -> float | None:
    """HMAC/NF from the paper's Table I for one scenario (None where NF crashed)."""
    h, n = PAPER_TABLE_I["HMAC"][scenario], PAPER_TABLE_I["NF"][scenario]
    return h / n if isinstance(h, float) and isinstance(n, float) else None


# --- the table -----------------------------------------------------------------------------------
INTERVAL_METHOD = ("mean over seeds with a 95 % Student-t interval (mean +- t_{0.975,n-1} s/sqrt(n)); "
                   "paired ratios: geometric mean of the per-seed ratios, 95 % t-interval on their logs")


def _cell(cell: dict, key: str, scale: float, digits: int) -> str:
    if cell["flights"] == 0:
        return "-"
    if cell["crashes"]:
        return f"crash ({cell['crashes']}/{cell['flights']})"
    st = cell[key]
    if st["low"] is None:
        return f"{scale * st['mean']:.{digits}f}"
    return f"{scale * st['mean']:.{digits}f} [{scale * st['low']:.{digits}f}, {scale * st['high']:.{digits}f}]"


def _ratio_cell(r: dict) -> tuple[str, str, str]:
    if r["geometric_mean"] is None:
        return "no pair (crashes)", "-", "-"
    interval = "" if r["low"] is None else f" [{r['low']:.3f}, {r['high']:.3f}]"
    return f"{r['geometric_mean']:.3f}{interval}", f"{r['percent_change']:+.1f} %", f"{r['wins']}/{r['n']}"


def markdown_table(results: dict) -> str:
    """Table I laid out as in the paper (rows: controllers, columns: scenarios), ours with the
    paper's printed value beside it; then RMSE, per-axis RMSE, the force-estimate error of the
    adaptive controllers, and the paired ratios (HMAC/NF first, with the paper's)."""
    config, summary = results["config"], results["summary"]
    controllers, scenarios = config["controllers"], config["scenarios"]
    cells = summary["cells"]
    labels = [config["scenario_labels"][s] for s in scenarios]
    n = len(config["seeds"])
    head = "| Controller | " + " | ".join(labels) + " |\n|---|" + "---|" * len(scenarios)
    lines = [
        f"# Table I in simulation ({'quick' if config['quick'] else 'full'} mode)",
        "",
        f"{n} seeds (common random numbers), {config['duration_s']:g} s flights, error counted for "
        f"t >= {config['transient_s']:g} s; position error of the true position; "
        f"statistics: {results['interval_method']}. Simulator {results['simulator_fingerprint']}.",
        "",
        "## Mean-square position error [mm^2], mean [95 % interval]; the paper's Table I value in parentheses",
        "",
        "The paper prints its values without a unit; the scales cannot be compared, only the orderings "
        "and ratios (\"-\": not flown in the paper; NF-C and the oracle are not in the paper).",
        "",
        head,
    ]
    for c in controllers:
        row = []
        for s in scenarios:
            ours = _cell(cells[c][s], "mse_m2", 1e6, 2)
            paper = PAPER_TABLE_I.get(c, {}).get(s)
            row.append(ours if paper is None else f"{ours} (paper {paper})")
        lines.append(f"| {c} | " + " | ".join(row) + " |")
    diagnostics = [c for c in controllers if c in DIAGNOSTIC_CONTROLLERS]
    if diagnostics:
        lines += [""] + [f"Diagnostic row {c}: {DIAGNOSTIC_CONTROLLERS[c][2]}." for c in diagnostics]
    lines += ["", "## RMSE [mm], mean [95 % interval]", "", head]
    for c in controllers:
        lines.append(f"| {c} | " + " | ".join(_cell(cells[c][s], "rmse_m", 1e3, 2) for s in scenarios) + " |")
    lines += ["", "## RMSE per axis [mm], mean over seeds: x (along the fans' wind) / z (vertical, across the jets)",
              "", head]
    for c in controllers:
        row = []
        for s in scenarios:
            cell = cells[c][s]
            if cell["flights"] == 0 or cell["crashes"]:
                row.append(_cell(cell, "rmse_x_m", 1e3, 2))
            else:
                row.append(f"{1e3 * cell['rmse_x_m']['mean']:.2f} / {1e3 * cell['rmse_z_m']['mean']:.2f}")
        lines.append(f"| {c} | " + " | ".join(row) + " |")
    adaptive = [c for c in controllers if c in ADAPTIVE]
    if adaptive:
        lines += ["", "## The adaptive controllers' force estimates: RMS(Phi a^ - f) [mN] x / z, and the RMS "
                      "position error that error alone causes through the feedback [mm], mean over seeds",
                  "", head]
        for c in adaptive:
            row = []
            for s in scenarios:
                cell = cells[c][s]
                if cell["flights"] == 0 or cell["crashes"] or cell["force_rmse_x_N"]["mean"] is None:
                    row.append(_cell(cell, "force_rmse_x_N", 1e3, 2))
                else:
                    row.append(f"{1e3 * cell['force_rmse_x_N']['mean']:.2f} / "
                               f"{1e3 * cell['force_rmse_z_N']['mean']:.2f} -> "
                               f"{1e3 * cell['estimate_error_effect_m']['mean']:.2f} mm")
            lines.append(f"| {c} | " + " | ".join(row) + " |")
    ratios = summary["ratios"]
    if ratios:
        lines += ["", "## Paired by seed: MSE ratio, geometric mean [95 % interval], change, seeds where the "
                      "first is better", "", "| ratio | | " + " | ".join(labels) + " |",
                  "|---|---|" + "---|" * len(scenarios)]
        for pair, per_scenario in ratios.items():
            parts = [_ratio_cell(per_scenario[s]) for s in scenarios]
            lines += [f"| {pair} | ours | " + " | ".join(p[0] for p in parts) + " |",
                      f"| | change | " + " | ".join(p[1] for p in parts) + " |",
                      f"| | seeds better | " + " | ".join(p[2] for p in parts) + " |"]
            if pair == "HMAC/NF":
                paper = []
                for s in scenarios:
                    p = paper_ratio(s) if s in SCENARIOS else None
                    paper.append("NF crashed" if p is None else f"{p:.3f} ({100 * (p - 1):+.0f} %)")
                lines.append("| | paper (Table I) | " + " | ".join(paper) + " |")
    return "\n".join(lines) + "\n"


# --- the recordings ------------------------------------------------------------------------------
@contextmanager
def _output_root(folder: Path):
    """Point HMAC_OUT at ``folder`` while a recording is opened (recordings are written to
    ``<HMAC_OUT>/<name>.rrd``), then restore it."""
    old = os.environ.get("HMAC_OUT")
    os.environ["HMAC_OUT"] = str(folder)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("HMAC_OUT", None)
        else:
            os.environ["HMAC_OUT"] = old


MAGNIFY = 50
"""The recordings also draw p_d + MAGNIFY (p - p_d): the error, magnified, around the path."""
MAGNIFIED_GROUP = f"magnified_{MAGNIFY}x"  # their entity group: /world/magnified_50x/<controller>/path


@dataclass
class _Path:
    """Just the positions, for :func:`hmac_mini.views.log_flight_path`."""

    p: np.ndarray


def recording_name(prefix: str, scenario: str) -> str:
    return f"{prefix}_{scenario.replace('-', '_')}"


def write_recording(folder: Path, name: str, spec: ExperimentScenario, flights: Mapping[str, Flight],
                    config: ExperimentConfig) -> Path:
    """One scenario, every controller's flight of the showcase seed, side by side.

    Entities: ``/world/reference/<trajectory>``, ``/world/flights/<controller>/path`` and
    ``.../vehicle`` (animated), ``/world/magnified_50x/<controller>/path`` (the error
    drawn 50 times larger around the reference, in a view of its own), ``/plots/error/<controller>`` (||p - p_d|| [mm]),
    ``/plots/error_x/<controller>``, ``/plots/error_z/<controller>`` [mm], and for the
    adaptive controllers ``/plots/force_x/<controller>``, ``/plots/force_z/<controller>``
    (their estimate Phi a^ [N]) next to ``/plots/force_x/true``, ``/plots/force_z/true``
    (the simulator's force during the HMAC flight, or the first flight drawn).
    """
    from hmac_mini import views
    from hmac_mini.studies import blueprints
    from hmac_mini.world.wind import FanRowWind, wind_condition

    with _output_root(folder):
        rec = views.open_recording(name)
    with rec:
        condition = wind_condition(spec.condition)
        views.log_fans(rec, condition)
        views.log_wind_field(rec, FanRowWind(condition, np.random.default_rng(0)))
        trajectory = make_trajectory(spec.trajectory)
        views.log_reference(rec, spec.trajectory, trajectory.sample(np.linspace(0.0, config.duration, 3000)))
        truth_from = "HMAC" if "HMAC" in flights else next(iter(flights))
        for i, (controller, flight) in enumerate(flights.items()):
            log = flight.log
            color = views.flight_colors(controller, i)
            views.log_flight_path(rec, controller, log, color=color)
            views.log_vehicle_animation(rec, controller, log, every=10, color=color)
            # The errors are millimetres on a metre-sized path: draw them magnified as well.
            magnified = log.p_d + MAGNIFY * (log.p - log.p_d)
            views.log_flight_path(rec, controller, _Path(magnified), color=color, group=MAGNIFIED_GROUP)
            error_mm = 1e3 * (log.p - log.p_d)
            views.log_series(rec, f"error/{controller}", log.t, np.linalg.norm(error_mm, axis=1),
                             names=[controller], colors=[color])
            views.log_series(rec, f"error_x/{controller}", log.t, error_mm[:, 0], names=[controller], colors=[color])
            views.log_series(rec, f"error_z/{controller}", log.t, error_mm[:, 1], names=[controller], colors=[color])
            if flight.estimate is not None:
                views.log_series(rec, f"force_x/{controller}", log.t, flight.estimate[:, 0], names=[controller],
                                 colors=[color])
                views.log_series(rec, f"force_z/{controller}", log.t, flight.estimate[:, 1], names=[controller],
                                 colors=[color])
        truth = flights[truth_from].log
        grey = views.flight_colors("reference")
        views.log_series(rec, "force_x/true", truth.t, truth.f_true[:, 0], names=[f"true ({truth_from} flight)"],
                         colors=[grey])
        views.log_series(rec, "force_z/true", truth.t, truth.f_true[:, 1], names=[f"true ({truth_from} flight)"],
                         colors=[grey])
        rec.blueprint(blueprints.experiment(MAGNIFIED_GROUP))
    return rec.path


# --- the experiment ------------------------------------------------------------------------------
@dataclass
class ExperimentResult:
    """What :func:`run_experiment` returns: the JSON content, the showcase flights, the files."""

    results: dict
    showcase: dict[str, dict[str, Flight]]
    table: str
    paths: dict[str, Path] = field(default_factory=dict)
    wall_s: float = float("nan")
    model_s: float = float("nan")

    @property
    def records(self) -> list[dict]:
        return self.results["records"]

    @property
    def summary(self) -> dict:
        return self.results["summary"]


def _check_names(controllers, scenarios) -> tuple[list[str], list[ExperimentScenario]]:
    controllers = list(controllers)
    unknown = [c for c in controllers if c not in ALL_CONTROLLERS]
    if unknown:
        raise ValueError(f"unknown controller(s) {', '.join(map(repr, unknown))}; valid: {', '.join(ALL_CONTROLLERS)}")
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


def run_experiment(config: ExperimentConfig | None = None, *, controllers: Sequence[str] = CONTROLLER_NAMES,
                   scenarios: Sequence[str | ExperimentScenario] = SCENARIO_NAMES, features=None, jobs: int = 1,
                   out_dir: str | Path | None = None, overwrite: bool = False,
                   recording_prefix: str = "experiment", recording_dir: str | Path | None = None,
                   recordings: bool = True, progress: bool = False) -> ExperimentResult:
    """Run the experiment and write its files; see the module docstring.

    Args:
        config: seeds, flight length and transient (:func:`default_config`).
        controllers: names from :data:`ALL_CONTROLLERS` (default: the six of Table I).
        scenarios: names from :data:`SCENARIO_NAMES`, or :class:`ExperimentScenario` objects.
        features: a source with ``load() -> {"NF": {...}, "HMAC": {...}, ...}`` (one features
            mapping per learned controller that flies) and ``describe()`` (default
            :class:`BookFeatures`); only used when a learned controller flies.
        jobs: worker processes (1: in this process). Any number gives the same results.
        out_dir: where results.json, table.md (and by default the recordings) go; default
            ``<output>/experiment`` (``experiment_quick`` in quick mode). An existing
            results.json or table.md there is never replaced unless ``overwrite``.
        recording_prefix, recording_dir: recordings are ``<recording_dir>/<prefix>_<scenario>.rrd``.
        recordings: False skips the recordings (and keeps no flight logs).
    """
    config = default_config() if config is None else config
    controllers, specs = _check_names(controllers, scenarios)
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    out = Path(out_dir) if out_dir is not None else output_dir("experiment_quick" if config.quick else "experiment")
    out.mkdir(parents=True, exist_ok=True)
    results_path, table_path = out / "results.json", out / "table.md"
    existing = [p for p in (results_path, table_path) if p.exists()]
    if existing and not overwrite:
        raise FileExistsError(f"{existing[0]} exists; pass --overwrite (overwrite=True) to replace it, "
                              f"or --out a new folder")

    started = time.perf_counter()
    learned = [c for c in controllers if c in LEARNED]
    source = (features if features is not None else BookFeatures(config.quick)) if learned else FixedFeatures({})
    loaded = source.load()  # trains and caches the book's models on first use, here, once
    missing = [c for c in learned if c not in loaded]
    if missing:
        raise ValueError(f"the feature source gives no features for {', '.join(missing)}")
    model_s = time.perf_counter() - started

    tasks = [(c, spec, seed, config, recordings and seed == config.showcase_seed)
             for spec in specs for c in controllers for seed in config.seeds]
    if jobs == 1:
        flights = []
        for k, (c, spec, seed, cfg, keep) in enumerate(tasks):
            flights.append(fly(c, spec, seed, cfg, loaded, keep))
            if progress and (k + 1) % 20 == 0:
                print(f"  {k + 1}/{len(tasks)} flights", file=sys.stderr)
    else:
        _WORKER["features"] = loaded  # inherited by forked workers
        try:
            with ProcessPoolExecutor(max_workers=jobs, mp_context=_process_context(), initializer=_worker_init,
                                     initargs=(source,)) as pool:
                flights = list(pool.map(_worker_fly, tasks, chunksize=max(1, len(tasks) // (8 * jobs))))
        finally:
            _WORKER.clear()

    records = [f.record for f in flights]
    scenario_names = [s.name for s in specs]
    results = {
        "format": FORMAT, "schema_version": SCHEMA_VERSION,
        "simulator_fingerprint": simulator_fingerprint(),
        "config": {
            "quick": config.quick, "seeds": list(config.seeds), "duration_s": config.duration,
            "transient_s": config.transient, "showcase_seed": config.showcase_seed,
            "controllers": controllers, "scenarios": scenario_names,
            "scenario_specs": {s.name: asdict(s) for s in specs},
            "scenario_labels": {s.name: s.label or s.name for s in specs},
            "metric": "MSE = mean over t >= transient of ||p - p_d||^2 (true position) [m^2]; RMSE = sqrt(MSE) [m]",
            "features": {**source.describe(), "fingerprints": features_fingerprint({c: loaded[c] for c in learned})},
        },
        "interval_method": INTERVAL_METHOD,
        "paper_table_i": PAPER_TABLE_I,
        "records": records,
        "summary": summarise(records, controllers, scenario_names),
    }
    table = markdown_table(results)
    results_path.write_text(json.dumps(results, indent=1, allow_nan=False) + "\n")
    table_path.write_text(table)
    paths = {"results": results_path, "table": table_path}

    showcase: dict[str, dict[str, Flight]] = {}
    if recordings:
        for spec in specs:
            showcase[spec.name] = {f.record["controller"]: f for f in flights
                                   if f.log is not None and f.record["scenario"] == spec.name}
            folder = Path(recording_dir) if recording_dir is not None else out
            paths[f"recording:{spec.name}"] = write_recording(
                folder, recording_name(recording_prefix, spec.name), spec, showcase[spec.name], config)
    return ExperimentResult(results, showcase, table, paths, time.perf_counter() - started, model_s)


# --- the command line ----------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """argparse that names the valid flags when it meets an unknown one."""

    def error(self, message: str):
        if "unrecognized arguments" in message:
            flags = sorted({o for a in self._actions for o in a.option_strings})
            message += f"; valid flags: {', '.join(flags)}"
        super().error(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m hmac_mini.experiment", allow_abbrev=False,
                     description="Table I of the HMAC paper in simulation (see the module docstring).")
    parser.add_argument("--quick", action="store_true", help="3 seeds x 12 s flights (default: 20 seeds x 60 s)")
    parser.add_argument("--seeds", type=int, metavar="N", help="number of seeds, 0 .. N-1")
    parser.add_argument("--duration", type=float, metavar="S", help="flight length [s]")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                        help="worker processes (default: the number of CPUs; results do not depend on it)")
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder (default <output>/experiment[_quick])")
    parser.add_argument("--controllers", nargs="+", choices=ALL_CONTROLLERS, default=list(CONTROLLER_NAMES),
                        metavar="NAME", help=f"subset of: {', '.join(ALL_CONTROLLERS)} (default: the first six; "
                                             "the last two are diagnostics, see DIAGNOSTIC_CONTROLLERS)")
    parser.add_argument("--scenarios", nargs="+", choices=SCENARIO_NAMES, default=list(SCENARIO_NAMES),
                        metavar="NAME", help=f"subset of: {', '.join(SCENARIO_NAMES)}")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing results.json")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    try:
        config = default_config(args.quick, args.seeds, args.duration)
    except ValueError as error:
        parser.error(str(error))
    print(f"{'quick' if config.quick else 'full'} mode: {len(args.controllers)} controllers x "
          f"{len(args.scenarios)} scenarios x {len(config.seeds)} seeds, {config.duration:g} s flights "
          f"(first {config.transient:g} s skipped), {args.jobs} job(s)")
    try:
        result = run_experiment(config, controllers=args.controllers, scenarios=args.scenarios, jobs=args.jobs,
                                out_dir=args.out, overwrite=args.overwrite, progress=True)
    except FileExistsError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    print(result.table)
    for key, path in result.paths.items():
        print(f"{'Recording saved' if key.startswith('recording') else key.capitalize() + ' written'}: {path}")
    print(f"wall time {result.wall_s:.1f} s (of which features {result.model_s:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
