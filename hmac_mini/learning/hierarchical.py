"""Hierarchical iterative learning (paper Sec. III-A, Fig. 3): phi_m and phi_r, trained in turn.

With the residual y ≈ phi_m(x) a_m(condition) + phi_r(x) a_r(t) (eq. 2), each network is
trained on the labels *minus the other network's current explanation* (:func:`train_hierarchical`):

    1. DAIML (eq. 3) trains phi_m on y for ``initial_epochs`` epochs.
    2. Then, for ``rounds`` rounds:
       a. a_m,k = clipped least squares of the current y_m on phi_m, pooled over condition k;
          y_r = y - phi_m a_m,k              (the dataset D_r,k; :func:`latent_residuals`)
       b. SSML (Alg. 1) trains phi_r on y_r for ``passes_per_round`` passes.
       c. a_r(i) = least squares of y_r on phi_r over the window of b samples centred on
          sample i; y_m = y - phi_r a_r(i)   (the dataset D_m,k; :func:`latent_parts`)
       d. DAIML trains phi_m on y_m for ``epochs_per_round`` epochs.

Open choices: in each function's docstring. Derived in chapter 4, 'Hierarchical iterative learning'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from tqdm import tqdm  # the text bar: a widget bar would be lost in the static book

from hmac_mini.data.subdataset import SubDataset
from hmac_mini.learning.daiml import DAIMLConfig, DAIMLHistory, DAIMLResult, train_daiml
from hmac_mini.learning.daiml_data import group_by_condition
from hmac_mini.learning.features import FeatureNet
from hmac_mini.learning.lockstep import (
    DAIMLTask,
    SSMLTask,
    train_daiml_lockstep,
    train_ssml_lockstep,
)
from hmac_mini.learning.lstsq import fit_coefficients, rolling_fits
from hmac_mini.learning.model_io import save_networks
from hmac_mini.learning.ssml import SSMLConfig, SSMLHistory, SSMLResult, train_ssml


@dataclass(frozen=True)
class HierarchicalConfig:
    """The schedule of Fig. 3; the learners' own settings live in ``daiml`` and ``ssml``.

    The paper gives no numbers for the schedule; these are ours. ``daiml.epochs`` and
    ``ssml.passes`` are ignored (the schedule sets them).
    """

    daiml: DAIMLConfig = DAIMLConfig()
    ssml: SSMLConfig = SSMLConfig()
    initial_epochs: int = 200  # n: as Neural-Fly's single DAIML run
    rounds: int = 3  # alternations of step 2
    passes_per_round: int = 1  # SSML passes per round
    epochs_per_round: int = 50  # DAIML epochs per round

    def __post_init__(self) -> None:
        if min(self.initial_epochs, self.rounds, self.passes_per_round, self.epochs_per_round) < 0:
            raise ValueError("HierarchicalConfig: epochs, rounds and passes must be >= 0.")


@dataclass
class RoundHistory:
    ssml: SSMLHistory
    daiml: DAIMLHistory
    residual_rms_before: float  # RMS of y - phi_m a_m at the start of the round (y_r)
    residual_rms_after: float  # RMS of y - phi_m a_m - phi_r a_r after step (c)


@dataclass
class HierarchicalResult:
    """Both trained networks with what produced them."""

    phi_m: FeatureNet
    phi_r: FeatureNet
    discriminator: FeatureNet
    config: HierarchicalConfig
    initial_daiml: DAIMLHistory
    rounds: list[RoundHistory] = field(default_factory=list)
    condition_indices: list[int] = field(default_factory=list)

    def save(self, path, *, overwrite: bool = False):
        """Write phi_m and phi_r with the config
        (:func:`hmac_mini.learning.model_io.save_networks`); read back with
        ``load_networks(path, expect_networks=("phi_m", "phi_r"))``."""
        return save_networks(
            path,
            {"phi_m": self.phi_m, "phi_r": self.phi_r},
            config=self.config,
            metadata={"trained_by": "hierarchical", "condition_indices": self.condition_indices},
            overwrite=overwrite,
        )


def manageable_coefficients(
    phi_m: FeatureNet, datasets: Sequence[SubDataset], targets: Sequence[np.ndarray], gamma
) -> dict[int, np.ndarray]:
    """Step (a): one clipped least-squares a_m per condition, on the pooled flights.

    a_m is fitted to the *current* manageable target y_m (y itself in the first round), the
    quantity DAIML fitted phi_m to, and is one matrix per condition (all flights of a
    condition pooled), because a_m belongs to the labelled condition (Sec. III-A: "a_m is
    computed for each dataset D_m,k")."""
    labels, xs, ys = group_by_condition(datasets, targets)
    return {
        k: fit_coefficients(phi_m.features(x), y, gamma=gamma) for k, x, y in zip(labels, xs, ys)
    }


def latent_coefficients(
    phi_r: FeatureNet, flight: SubDataset, y_r: np.ndarray, window: int, gamma
) -> np.ndarray:
    """Step (c): a_r for every sample, from the window of ``window`` samples centred on it.

    "a_r pertains to each sliding window": each sample gets the a_r of the window of length b
    (SSML's window) *centred* on it, shifted inwards at the ends of a flight. These are offline
    training targets, so nothing forbids using samples after i, and a centred window has no
    lag behind a drifting a_r (a trailing one would). All b samples are used (not c random
    ones): here the fit is an estimate, not a training signal."""
    return rolling_fits(phi_r.features(flight.x), y_r, window, "centred", gamma=gamma)


def latent_residuals(
    phi_m: FeatureNet, flights: Sequence[SubDataset], y_m: Sequence[np.ndarray], gamma_m
) -> list[np.ndarray]:
    """Step (a), the dataset D_r,k: y - phi_m(x) a_m,k per flight, a_m,k fitted per condition to
    the current manageable target ``y_m`` (:func:`manageable_coefficients`)."""
    a_m = manageable_coefficients(phi_m, flights, y_m, gamma_m)
    return [ds.y - phi_m.features(ds.x) @ a_m[ds.condition_index] for ds in flights]


def latent_parts(
    phi_r: FeatureNet,
    flights: Sequence[SubDataset],
    y_r: Sequence[np.ndarray],
    window: int,
    gamma_r,
) -> list[np.ndarray]:
    """Step (c): phi_r(x_i) a_r(i) per flight, a_r(i) fitted to ``y_r`` on the window centred on
    sample i (:func:`latent_coefficients`); the dataset D_m,k is y minus it."""
    return [
        np.einsum(
            "nd,nda->na", phi_r.features(ds.x), latent_coefficients(phi_r, ds, yr, window, gamma_r)
        )
        for ds, yr in zip(flights, y_r)
    ]


def _manageable_targets(result, flights, y_m, config, gamma_m, gamma_r) -> list[np.ndarray]:
    """Steps (a) and (c) on other flights (the validation ones): their new y_m."""
    y_r = latent_residuals(result.phi_m, flights, y_m, gamma_m)
    latent = latent_parts(result.phi_r, flights, y_r, config.ssml.window, gamma_r)
    return [ds.y - part for ds, part in zip(flights, latent)]


def _rms(arrays: Sequence[np.ndarray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate([a.ravel() for a in arrays]) ** 2)))


@dataclass
class HierarchicalTask:
    """One model of :func:`train_hierarchical_lockstep`: :func:`train_hierarchical`'s arguments
    but the config."""

    datasets: Sequence[SubDataset]
    validation: Sequence[SubDataset] | None = None
    seed: int = 0


def train_hierarchical(
    datasets: Sequence[SubDataset],
    config: HierarchicalConfig = HierarchicalConfig(),
    *,
    validation: Sequence[SubDataset] | None = None,
    seed: int = 0,
    progress: bool = True,
) -> HierarchicalResult:
    """Train phi_m (DAIML) and phi_r (SSML) by hierarchical iterative learning (Fig. 3).

    Args:
        datasets: the training flights (condition labels for DAIML, sequences for SSML).
        config: schedule and learner settings.
        validation: flights held out of training that decide each DAIML call's stop.
        seed: one seed for the whole run (each learner call derives its own from it).
        progress: show progress bars with the current losses.

    Step 1 runs DAIML for ``initial_epochs`` ("n epochs, halting when it nears convergence").
    The networks, the discriminator and the W schedule of SSML carry over from round to round;
    each call starts fresh optimiser states (Adam's moments, SGD has none). Validation flights,
    if given, decide every DAIML call's stop (:mod:`hmac_mini.learning.daiml`): step 1 on their
    labels, step (d) on their y_m, made from them by steps (a) and (c) with the current
    networks exactly as for the training flights.
    """
    return _train(
        [HierarchicalTask(datasets, validation, seed)], config, lockstep=False, progress=progress
    )[0]


def train_hierarchical_lockstep(
    tasks: Sequence[HierarchicalTask],
    config: HierarchicalConfig = HierarchicalConfig(),
    progress: bool = False,
) -> list[HierarchicalResult]:
    """:func:`train_hierarchical` for every task, each DAIML and SSML call of the schedule made
    for all tasks at once (:mod:`hmac_mini.learning.lockstep`): the same results, in order.
    The tasks' flights must have the shapes lockstep training needs, DAIML's and SSML's both
    (:func:`~hmac_mini.learning.lockstep.train_daiml_lockstep`,
    :func:`~hmac_mini.learning.lockstep.train_ssml_lockstep`)."""
    return _train(tasks, config, lockstep=True, progress=progress)


def _daiml_calls(
    calls: list[DAIMLTask], config: DAIMLConfig, lockstep: bool, progress: bool
) -> list[DAIMLResult]:
    if lockstep:
        return train_daiml_lockstep(calls, config, progress)
    return [
        train_daiml(
            c.datasets,
            config,
            targets=c.targets,
            phi=c.phi,
            discriminator=c.discriminator,
            validation=c.validation,
            validation_targets=c.validation_targets,
            seed=c.seed,
            progress=progress,
        )
        for c in calls
    ]


def _ssml_calls(
    calls: list[SSMLTask], config: SSMLConfig, lockstep: bool, progress: bool
) -> list[SSMLResult]:
    if lockstep:
        return train_ssml_lockstep(calls, config, progress)
    return [
        train_ssml(
            c.datasets,
            config,
            targets=c.targets,
            phi=c.phi,
            seed=c.seed,
            first_iteration=c.first_iteration,
            progress=progress,
        )
        for c in calls
    ]


def _train(
    tasks: Sequence[HierarchicalTask], config: HierarchicalConfig, lockstep: bool, progress: bool
) -> list[HierarchicalResult]:
    """Fig. 3 for every task; each learner call of a step is made for all tasks together."""
    runs = _daiml_calls(  # step 1
        [DAIMLTask(t.datasets, validation=t.validation, seed=t.seed) for t in tasks],
        replace(config.daiml, epochs=config.initial_epochs),
        lockstep,
        progress,
    )
    results = [
        HierarchicalResult(
            phi_m=run.phi,
            phi_r=FeatureNet(
                t.datasets[0].d_in, config.ssml.phi_hidden, config.ssml.dim_a, seed=t.seed + 1
            ),
            discriminator=run.discriminator,
            config=config,
            initial_daiml=run.history,
            condition_indices=run.condition_indices,
        )
        for t, run in zip(tasks, runs)
    ]
    y_m = [[ds.y for ds in t.datasets] for t in tasks]
    y_m_validation = [
        None if t.validation is None else [ds.y for ds in t.validation] for t in tasks
    ]
    gamma_m = [
        config.daiml.gamma * run.target_scale for run in runs
    ]  # the training clip, in the labels' units
    iteration = 0
    bar = tqdm(range(config.rounds), desc="hierarchical", disable=not progress, leave=False)
    for round_index in bar:
        # (a) D_r,k: subtract the manageable part explained by phi_m.
        y_r = [
            latent_residuals(result.phi_m, t.datasets, ym, gm)
            for t, result, ym, gm in zip(tasks, results, y_m, gamma_m)
        ]
        # (b) SSML on the latent residual.
        ssml_runs = _ssml_calls(
            [
                SSMLTask(
                    t.datasets,
                    targets=yr,
                    phi=result.phi_r,
                    seed=t.seed + 100 * (round_index + 1),
                    first_iteration=iteration,
                )
                for t, result, yr in zip(tasks, results, y_r)
            ],
            replace(config.ssml, passes=config.passes_per_round),
            lockstep,
            progress,
        )
        iteration = ssml_runs[0].iterations
        daiml_calls, latents = [], []
        for i, (t, result, ssml_run) in enumerate(zip(tasks, results, ssml_runs)):
            # (c) D_m,k: subtract the latent part explained by phi_r with its windowed a_r.
            gamma_r = config.ssml.gamma * ssml_run.target_scale
            latent = latent_parts(result.phi_r, t.datasets, y_r[i], config.ssml.window, gamma_r)
            latents.append(latent)
            y_m[i] = [ds.y - part for ds, part in zip(t.datasets, latent)]
            if t.validation is not None:
                y_m_validation[i] = _manageable_targets(
                    result, t.validation, y_m_validation[i], config, gamma_m[i], gamma_r
                )
            # (d) DAIML continues on the manageable target.
            daiml_calls.append(
                DAIMLTask(
                    t.datasets,
                    targets=y_m[i],
                    phi=result.phi_m,
                    discriminator=result.discriminator,
                    validation=t.validation,
                    validation_targets=y_m_validation[i],
                    seed=t.seed + 100 * (round_index + 1) + 1,
                )
            )
        daiml_runs = _daiml_calls(
            daiml_calls, replace(config.daiml, epochs=config.epochs_per_round), lockstep, progress
        )
        for result, yr, latent, ssml_run, daiml_run in zip(
            results, y_r, latents, ssml_runs, daiml_runs
        ):
            before, after = _rms(yr), _rms([r - part for r, part in zip(yr, latent)])
            result.rounds.append(RoundHistory(ssml_run.history, daiml_run.history, before, after))
        first = results[0].rounds[-1]
        bar.set_postfix(
            y_r_rms=f"{first.residual_rms_before:.4f}",
            after_phi_r=f"{first.residual_rms_after:.4f}",
        )
    bar.close()
    return results
