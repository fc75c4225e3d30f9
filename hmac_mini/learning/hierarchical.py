"""Hierarchical iterative learning (paper Sec. III-A, Fig. 3): phi_m and phi_r, trained in turn.

The residual is modelled as the sum of two parts (eq. 2),

    y ≈ phi_m(x) a_m(condition)  +  phi_r(x) a_r(t),

and each network is trained on the labels *minus the other network's current explanation*:

    1. DAIML (eq. 3) trains phi_m on y for ``initial_epochs`` epochs ("n epochs, halting when
       it nears convergence").
    2. Then, for ``rounds`` rounds:
       a. a_m,k = clipped least squares of the current y_m on phi_m, pooled over condition k;
          y_r = y - phi_m a_m,k                                      (the dataset D_r,k)
       b. SSML (Alg. 1) trains phi_r on y_r for ``passes_per_round`` passes.
       c. a_r(i) = least squares of y_r on phi_r over the window of b samples centred on
          sample i; y_m = y - phi_r a_r(i)                            (the dataset D_m,k)
       d. DAIML trains phi_m on y_m for ``epochs_per_round`` epochs.

Choices the paper leaves open:

* In step (a) a_m is fitted to the *current* manageable target y_m (y itself in the first
  round), the quantity DAIML fitted phi_m to, and is one matrix per condition (all flights
  of a condition pooled), because a_m belongs to the labelled condition (Sec. III-A: "a_m is
  computed for each dataset D_m,k").
* In step (c), "a_r pertains to each sliding window": each sample gets the a_r of the window
  of length b (SSML's window) *centred* on it, shifted inwards at the ends of a flight. These
  are offline training targets, so nothing forbids using samples after i, and a centred
  window has no lag behind a drifting a_r (a trailing one would). All b samples are used
  (not c random ones): here the fit is an estimate, not a training signal.
* The networks, the discriminator and the W schedule of SSML carry over from round to round;
  each call starts fresh optimiser states (Adam's moments, SGD has none).
* Validation flights (held out of training), if given, decide every DAIML call's stop
  (:mod:`hmac_mini.learning.daiml`): step 1 on their labels, step (d) on their y_m, made from
  them by steps (a) and (c) with the current networks exactly as for the training flights.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from tqdm import tqdm  # the text bar: a widget bar would be lost in the static book

from hmac_mini.learning.daiml import DAIMLConfig, DAIMLHistory, group_by_condition, train_daiml
from hmac_mini.learning.features import FeatureNet
from hmac_mini.learning.lstsq import fit_coefficients, rolling_fits
from hmac_mini.learning.model_io import save_networks
from hmac_mini.learning.ssml import SSMLConfig, SSMLHistory, train_ssml
from hmac_mini.data.subdataset import SubDataset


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
        """Write phi_m and phi_r with the config (:func:`hmac_mini.learning.model_io.save_networks`);
        read back with ``load_networks(path, expect_networks=("phi_m", "phi_r"))``."""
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
    """Step (a): one clipped least-squares a_m per condition, on the pooled flights."""
    labels, xs, ys = group_by_condition(datasets, targets)
    return {
        k: fit_coefficients(phi_m.features(x), y, gamma=gamma) for k, x, y in zip(labels, xs, ys)
    }


def latent_coefficients(
    phi_r: FeatureNet, flight: SubDataset, y_r: np.ndarray, window: int, gamma
) -> np.ndarray:
    """Step (c): a_r for every sample, from the window of ``window`` samples centred on it."""
    return rolling_fits(phi_r.features(flight.x), y_r, window, "centred", gamma=gamma)


def _manageable_targets(result, flights, y_m, config, gamma_m, gamma_r) -> list[np.ndarray]:
    """Steps (a) and (c) on other flights (the validation ones): their new y_m."""
    a_m = manageable_coefficients(result.phi_m, flights, y_m, gamma_m)
    out = []
    for ds in flights:
        y_r = ds.y - result.phi_m.features(ds.x) @ a_m[ds.condition_index]
        a_r = latent_coefficients(result.phi_r, ds, y_r, config.ssml.window, gamma_r)
        out.append(ds.y - np.einsum("nd,nda->na", result.phi_r.features(ds.x), a_r))
    return out


def _rms(arrays: Sequence[np.ndarray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate([a.ravel() for a in arrays]) ** 2)))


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
    """
    run = train_daiml(  # step 1
        datasets, replace(config.daiml, epochs=config.initial_epochs), validation=validation,
        seed=seed, progress=progress
    )
    result = HierarchicalResult(
        phi_m=run.phi,
        phi_r=FeatureNet(
            datasets[0].d_in, config.ssml.phi_hidden, config.ssml.dim_a, seed=seed + 1
        ),
        discriminator=run.discriminator,
        config=config,
        initial_daiml=run.history,
        condition_indices=run.condition_indices,
    )
    y_m = [ds.y for ds in datasets]
    y_m_validation = None if validation is None else [ds.y for ds in validation]
    gamma_m = config.daiml.gamma * run.target_scale  # the training clip, in the labels' units
    iteration = 0
    bar = tqdm(range(config.rounds), desc="hierarchical", disable=not progress, leave=False)
    for round_index in bar:
        # (a) D_r,k: subtract the manageable part explained by phi_m.
        a_m = manageable_coefficients(result.phi_m, datasets, y_m, gamma_m)
        y_r = [ds.y - result.phi_m.features(ds.x) @ a_m[ds.condition_index] for ds in datasets]
        # (b) SSML on the latent residual.
        ssml_run = train_ssml(
            datasets,
            replace(config.ssml, passes=config.passes_per_round),
            targets=y_r,
            phi=result.phi_r,
            seed=seed + 100 * (round_index + 1),
            first_iteration=iteration,
            progress=progress,
        )
        iteration = ssml_run.iterations
        # (c) D_m,k: subtract the latent part explained by phi_r with its windowed a_r.
        gamma_r = config.ssml.gamma * ssml_run.target_scale
        latent = []
        for ds, yr in zip(datasets, y_r):
            a_r = latent_coefficients(result.phi_r, ds, yr, config.ssml.window, gamma_r)
            latent.append(np.einsum("nd,nda->na", result.phi_r.features(ds.x), a_r))
        y_m = [ds.y - part for ds, part in zip(datasets, latent)]
        if validation is not None:
            y_m_validation = _manageable_targets(result, validation, y_m_validation, config,
                                                 gamma_m, gamma_r)
        # (d) DAIML continues on the manageable target.
        daiml_run = train_daiml(
            datasets,
            replace(config.daiml, epochs=config.epochs_per_round),
            targets=y_m,
            phi=result.phi_m,
            discriminator=result.discriminator,
            validation=validation,
            validation_targets=y_m_validation,
            seed=seed + 100 * (round_index + 1) + 1,
            progress=progress,
        )
        before, after = _rms(y_r), _rms([yr - part for yr, part in zip(y_r, latent)])
        result.rounds.append(RoundHistory(ssml_run.history, daiml_run.history, before, after))
        bar.set_postfix(y_r_rms=f"{before:.4f}", after_phi_r=f"{after:.4f}")
    bar.close()
    return result
