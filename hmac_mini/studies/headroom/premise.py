"""The premise test: is the latent force outside what phi_m* holds over a short window? (chapter 8)

A second, slow block can only pay where the latent force f_r is not already in the span of the
manageable features phi_m* over the time the fast block adapts in: there the fast block holds it
too. The test measures that span with the ideal features on a world's test flights (the
headroom's: wind3, the figure-8 and the wave), from the logged true f_r and the true state, as
the uncentred windowed R^2(f_r | Phi, T) of :func:`premise_of_logs`. :func:`world_premise` gives
it per path with the world's frozen ideal headroom; a world is a candidate for the hierarchy
(:func:`is_candidate`) only if R^2(f_r | phi_m*, 2 s) < :data:`CANDIDATE_BELOW` on every path.
Derived in chapter 8, 'The premise test'.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hmac_mini.data.residual import network_input
from hmac_mini.studies.fleet import ControllerRecipe, Plan, fly_plans
from hmac_mini.studies.headroom.headroom import world_recipes
from hmac_mini.studies.headroom.ideal_features import ideal_features
from hmac_mini.studies.headroom.results import PATHS, FrozenHeadroomError, frozen_results
from hmac_mini.world.environment import Scenario
from hmac_mini.world.params import RateParams, SensorParams
from hmac_mini.world.wind import TEST_CONDITION
from hmac_mini.world.worlds import world

WINDOW_S = 2.0
"""[s] the short window: about twice the manageable block's time scale (1 s)."""
CANDIDATE_BELOW = 0.8
"""A world is a candidate only if phi_m* holds less than this share of f_r over every 2 s window."""


def held_sums(
    force: np.ndarray, rows: np.ndarray, window: int | None, centred: bool = False
) -> tuple[float, float]:
    """(sum of squared residuals, sum of squares) of ``force`` (N, 2) fitted by ``rows`` (N, p),
    per axis by least squares in consecutive windows of ``window`` samples (None: all of them
    at once; a last, shorter window is dropped); ``centred``: the squares about each window's
    mean (the share of the force's variation within a window, not of the force)."""
    n = len(force) if window is None else int(window)
    residual = total = 0.0
    for start in range(0, len(force) - n + 1, n):
        f, phi = force[start : start + n], rows[start : start + n]
        coefficients = np.linalg.lstsq(phi, f, rcond=None)[0]
        residual += float(np.sum(np.square(f - phi @ coefficients)))
        total += float(np.sum(np.square(f - f.mean(axis=0) if centred else f)))
    return residual, total


def held_share(sums: Sequence[tuple[float, float]]) -> float:
    """R^2 = 1 - sum residual / sum of squares, over several :func:`held_sums`."""
    residual, total = np.sum(np.asarray(sums, dtype=float), axis=0)
    return float(1.0 - residual / total)


def premise_of_logs(
    logs,
    features: dict,
    transient: float,
    window_s: float = WINDOW_S,
    dt: float = RateParams().control_dt,
) -> dict[str, float]:
    """The three R^2 pooled over the logged flights ``logs``, after
    ``transient`` seconds: ``"window"`` R^2(f_r | phi_m*, window_s), ``"window_centred"`` the
    same of f_r's variation within each window, ``"flight"`` R^2(f_r | phi_m*, flight),
    ``"flight_with_phi_r"`` R^2(f_r | [phi_m*, phi_r*], flight); and ``"rms_N"``, f_r's RMS
    per axis [N] (sqrt(mean |f_r|^2 / 2)).

        R^2(f_r | Phi, T) = 1 - sum_w sum_k |f_r,k - Phi(x_k) a_w|^2 / sum_w sum_k |f_r,k|^2,

    a_w the least-squares coefficients fitted in each window w of T seconds, per axis (the
    paper's eq. 14: one row, separate coefficients per axis), the sums over every window of
    every flight after the start-up transient. It is uncentred: the share of the latent
    force's square that the features hold, its mean included (phi_m* has the constant feature,
    so a window's mean is held, as a fast block holds it). T = 2 s is about twice the
    manageable block's own time scale; T the whole flight is the share one set of coefficients
    holds. The centred share (``"window_centred"``) is for the reader."""
    window = int(round(window_s / dt))
    sums: dict[str, list] = {
        "window": [],
        "window_centred": [],
        "flight": [],
        "flight_with_phi_r": [],
    }
    for log in logs:
        after = log.t >= transient
        x = network_input(log.v, log.theta, log.thrust_prev)[after]
        f_r, phi_m = log.f_r[after], features["phi_m"].batch(x)
        both = np.hstack([phi_m, features["phi_r"].batch(x)])
        sums["window"].append(held_sums(f_r, phi_m, window))
        sums["window_centred"].append(held_sums(f_r, phi_m, window, centred=True))
        sums["flight"].append(held_sums(f_r, phi_m, None))
        sums["flight_with_phi_r"].append(held_sums(f_r, both, None))
    squares = [np.square(log.f_r[log.t >= transient]) for log in logs]
    rms = float(np.sqrt(np.mean(np.concatenate(squares))))
    return {**{name: held_share(s) for name, s in sums.items()}, "rms_N": rms}


def premise_flights(
    recipe: ControllerRecipe,
    features: dict,
    scenario: Scenario,
    paths: Sequence[str],
    seeds: Sequence[int],
    duration: float,
    transient: float,
    sensors: SensorParams = SensorParams(),
    jobs: int | None = None,
    path_seed: int | None = None,
) -> dict[str, dict]:
    """Per path, :func:`premise_of_logs` of logged flights of ``recipe`` in ``scenario``, one
    per seed (:func:`hmac_mini.studies.fleet.fly_plans`, ``jobs`` workers); a random path's
    seed is ``path_seed`` + the flight's seed where given (else the flight's)."""
    plans = [
        Plan(
            recipe,
            path,
            scenario,
            seed,
            duration,
            sensors,
            keep_log=True,
            path_seed=None if path_seed is None else path_seed + seed,
        )
        for path in paths
        for seed in seeds
    ]
    results = fly_plans(plans, jobs)
    out = {}
    for path in paths:
        logs = [r.log for p, r in zip(plans, results) if p.trajectory == path]
        out[path] = premise_of_logs(logs, features, transient)
    return out


def world_premise(
    world_name: str,
    seeds: Sequence[int] = (0, 1),
    duration: float = 60.0,
    transient: float = 5.0,
    jobs: int | None = None,
) -> dict[str, dict]:
    """Per headroom path, a world's premise R^2 (:func:`premise_flights`, HMAC-ideal flying the
    world's ideal features in the test condition) with its frozen ideal headroom (ratio and
    interval) where one is frozen (else None)."""
    the_world = world(world_name)
    out = premise_flights(
        world_recipes(the_world)["HMAC-ideal"],
        ideal_features(the_world),
        the_world.scenario(TEST_CONDITION),
        PATHS,
        seeds,
        duration,
        transient,
        jobs=jobs,
    )
    try:
        frozen = frozen_results(world_name)["summary"]
    except FrozenHeadroomError:
        frozen = None
    for path in PATHS:
        out[path]["headroom"] = None if frozen is None else frozen[path]["headroom"]
    return out


def is_candidate(premise: dict[str, dict]) -> bool:
    """The gate: phi_m* holds less than :data:`CANDIDATE_BELOW` of f_r over 2 s on every path."""
    return all(entry["window"] < CANDIDATE_BELOW for entry in premise.values())
