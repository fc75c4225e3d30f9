"""Domain Adversarial Invariant Meta-Learning (DAIML), paper eq. (3), as Neural-Fly runs it.

    max_h  min_{phi_m, a_m,1..K}  sum_k sum_i ( ||y_m,k^(i) - phi_m(x_k^(i)) a_m,k||^2
                                               - alpha * CE(h(phi_m(x_k^(i))), k) )      eq. (3)

The inner minimisation over a_m is not a free variable in the code: for every step it is the
clipped least-squares fit a*(phi_m) on a small *adaptation batch* of one flight (Alg. 1 lines
11-13 in :mod:`hmac_mini.learning.lstsq`), and phi_m is trained so that this fitted a predicts
a separate *training batch* of the same flight well. The discriminator h tries to tell the
condition k from the features phi_m(x); phi_m is rewarded (the minus sign) when h fails, so
phi_m keeps no trace of the condition and everything condition-specific goes into a_m.
:func:`train_daiml` runs the loop of :func:`daiml_step` with early stopping on
:func:`meta_loss`; :class:`DAIMLConfig` lists the differences from Neural-Fly's code, each on
purpose. Derived in chapter 3, 'Three ways to train a representation'.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm  # the text bar: a widget bar would be lost in the static book

from hmac_mini.data.subdataset import SubDataset
from hmac_mini.learning.daiml_config import DAIMLConfig
from hmac_mini.learning.daiml_data import (
    checked_targets,
    fixed_draws,
    pooled_rms,
    split_pools,
)
from hmac_mini.learning.features import FeatureNet, project_spectral_norm_
from hmac_mini.learning.lstsq import fit_coefficients_torch
from hmac_mini.learning.model_io import save_networks


@dataclass
class DAIMLHistory:
    """Per-epoch means over the epoch's steps, and the validation checks."""

    loss_f: list[float] = field(default_factory=list)  # MSE on the training batches
    discriminator_ce: list[float] = field(default_factory=list)  # CE(h(phi(x)), k)
    discriminator_accuracy: list[float] = field(default_factory=list)  # h's hit rate
    check_epochs: list[int] = field(default_factory=list)  # epochs done at each check
    train_check_loss: list[float] = field(default_factory=list)  # meta_loss on the training flights
    validation_loss: list[float] = field(default_factory=list)  # the same on validation flights
    best_epoch: int | None = None  # the epoch whose weights were kept (None: the last)

    def as_dict(self) -> dict:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


@dataclass
class DAIMLResult:
    """What :func:`train_daiml` returns.

    Attributes:
        phi: the trained feature network phi_m (the best validation check's, if validated).
        discriminator: the discriminator h (features -> class logits).
        config: the configuration it was trained with.
        history: per-epoch losses and the discriminator's accuracy, and the checks.
        condition_indices: the class labels, in the order of the discriminator's outputs.
        target_scale: the RMS the targets were divided by during training (1.0 if not).
    """

    phi: FeatureNet
    discriminator: FeatureNet
    config: DAIMLConfig
    history: DAIMLHistory
    condition_indices: list[int]
    target_scale: float

    def save(self, path, *, overwrite: bool = False):
        """Write phi_m with the config (:func:`hmac_mini.learning.model_io.save_networks`); read
        back with ``load_networks(path, expect_networks=("phi_m",))``."""
        return save_networks(
            path,
            {"phi_m": self.phi},
            config=self.config,
            metadata={"trained_by": "daiml", "condition_indices": self.condition_indices},
            overwrite=overwrite,
        )


@torch.no_grad()
def meta_loss(phi: FeatureNet, draws, config: DAIMLConfig) -> float:
    """The loop's force loss with phi frozen, averaged over fixed draws
    (:func:`~hmac_mini.learning.daiml_data.fixed_draws`): a fitted on each adaptation batch
    (clipped), the mean square error on its training batch."""
    losses = [
        torch.mean(
            (phi(x_t) @ fit_coefficients_torch(phi(x_a), y_a, config.ridge, config.gamma) - y_t)
            ** 2
        ).item()
        for x_a, y_a, x_t, y_t in draws
    ]
    return float(np.mean(losses))


def daiml_step(phi: FeatureNet, discriminator: FeatureNet, opt_phi, opt_h,
               x: torch.Tensor, y: torch.Tensor, adapt: torch.Tensor, train: torch.Tensor,
               target_class: torch.Tensor, config: DAIMLConfig, update_h: bool,
               ) -> tuple[float, float, float]:  # fmt: skip
    """One step of eq. 3 on one flight's batches, as Neural-Fly's loop takes it (chapter 3):
    fit a on the adaptation batch, step phi on the force loss minus alpha times h's loss,
    step h (when ``update_h``) on the features of the phi just updated, project phi's layers.
    Returns (force loss, h's cross-entropy, h's accuracy) on the training batch."""
    # eq. (3), inner min over a_m: clipped least squares on the adaptation batch (Alg. 1, 11-13).
    a = fit_coefficients_torch(phi(x[adapt]), y[adapt], config.ridge, config.gamma)
    features = phi(x[train])
    loss_f = torch.mean((features @ a - y[train]) ** 2)
    logits = discriminator(features)
    loss_c = torch.nn.functional.cross_entropy(logits, target_class)
    # eq. (3), min over phi_m: fit the force, and maximise the discriminator's loss.
    opt_phi.zero_grad()
    (loss_f - config.alpha * loss_c).backward()
    opt_phi.step()
    # eq. (3), max over h: h learns to recognise the class from the features of the new phi.
    if update_h:
        with torch.no_grad():
            new_features = phi(x[train])
        opt_h.zero_grad()
        torch.nn.functional.cross_entropy(discriminator(new_features), target_class).backward()
        opt_h.step()
    project_spectral_norm_(phi, config.spectral_bound)  # Sec. III-B: spectral norm <= bound
    accuracy = (logits.argmax(dim=1) == target_class).double().mean()
    return loss_f.item(), loss_c.item(), accuracy.item()


@dataclass
class DAIMLStart:
    """What a DAIML run derives from its arguments before its first step (:func:`start_daiml`).

    Attributes:
        phi, discriminator: the networks to train (given or new), phi projected onto the
            spectral-norm bound.
        labels: the classes of h, in the order of its outputs; flight_class: each flight's.
        rng: the run's generator, after the pools were drawn from it (flight order, batches
            and the discriminator's coin come next).
        pools: per flight, its (adaptation pool, training pool) of sample indices.
        scale: the RMS the targets are divided by (1.0 if not normalised).
        xs_t, ys_t: per flight, the inputs and the scaled targets as float64 tensors.
        validation_draws, training_draws: the fixed draws of the checks (None: no validation).
    """

    phi: FeatureNet
    discriminator: FeatureNet
    labels: list[int]
    flight_class: list[int]
    rng: np.random.Generator
    pools: list[tuple[np.ndarray, np.ndarray]]
    scale: float
    xs_t: list[torch.Tensor]
    ys_t: list[torch.Tensor]
    validation_draws: list | None
    training_draws: list | None


def start_daiml(
    datasets: Sequence[SubDataset],
    config: DAIMLConfig,
    *,
    targets: Sequence[np.ndarray] | None = None,
    phi: FeatureNet | None = None,
    discriminator: FeatureNet | None = None,
    validation: Sequence[SubDataset] | None = None,
    validation_targets: Sequence[np.ndarray] | None = None,
    seed: int = 0,
) -> DAIMLStart:
    """The start of :func:`train_daiml`'s run (same arguments): checks, classes, pools, scale,
    tensors, validation draws and networks, drawn from the seed in the run's order."""
    targets = checked_targets(datasets, targets)
    if config.classes == "condition":
        labels = sorted({ds.condition_index for ds in datasets})
        flight_class = [labels.index(ds.condition_index) for ds in datasets]
    else:
        labels = list(range(len(datasets)))
        flight_class = labels
    rng = np.random.default_rng(seed)
    pools = [split_pools(len(ds), config, rng) for ds in datasets]
    scale = pooled_rms(targets) if config.normalise_targets else 1.0
    xs_t = [torch.as_tensor(ds.x, dtype=torch.float64) for ds in datasets]
    ys_t = [torch.as_tensor(y / scale, dtype=torch.float64) for y in targets]
    validation_draws = training_draws = None
    if validation is not None:
        validation_targets = checked_targets(validation, validation_targets)
        validation_draws = fixed_draws(validation, validation_targets, scale, config, seed)
        training_draws = fixed_draws(datasets, targets, scale, config, seed)

    d_in = datasets[0].d_in
    if phi is None:
        phi = FeatureNet(
            d_in,
            config.phi_hidden,
            config.dim_a,
            seed=seed,
            constant_feature=config.constant_feature,
        )
    if discriminator is None:
        discriminator = FeatureNet(
            phi.dim_a, config.discriminator_hidden, len(labels), seed=seed + 1
        )
    if phi.d_in != d_in or discriminator.d_in != phi.dim_a or discriminator.dim_a != len(labels):
        raise ValueError(
            f"networks do not fit the data: phi {phi.architecture()}, discriminator "
            f"{discriminator.architecture()}, data d_in={d_in}, {len(labels)} classes."
        )
    project_spectral_norm_(phi, config.spectral_bound)  # the constraint holds from the start
    return DAIMLStart(
        phi,
        discriminator,
        labels,
        flight_class,
        rng,
        pools,
        scale,
        xs_t,
        ys_t,
        validation_draws,
        training_draws,
    )


def train_daiml(
    datasets: Sequence[SubDataset],
    config: DAIMLConfig = DAIMLConfig(),
    *,
    targets: Sequence[np.ndarray] | None = None,
    phi: FeatureNet | None = None,
    discriminator: FeatureNet | None = None,
    validation: Sequence[SubDataset] | None = None,
    validation_targets: Sequence[np.ndarray] | None = None,
    seed: int = 0,
    progress: bool = True,
) -> DAIMLResult:
    """Train phi_m with DAIML (eq. 3) on labelled flights.

    Before training, every flight is split once, at random, into two disjoint pools
    (:func:`~hmac_mini.learning.daiml_data.split_pools`): an adaptation pool and a training
    pool. An epoch visits the flights in a random order and takes one :func:`daiml_step` on
    each (Neural-Fly's ``training-and-validation.ipynb`` loop): a batch from each pool, a
    fitted on the adaptation batch, one step of phi_m, one of h with probability
    ``h_update_probability``, the spectral projection. The loss backpropagates through
    a*(phi_m) as in Neural-Fly. The class k of h is the flight's condition
    (``classes="condition"``, eq. 3's k) or the flight itself (``classes="flight"``).

    **Validation and early stopping.** Given validation flights (never the test flights),
    every ``validate_every`` epochs the loop's own loss is measured on them with phi_m frozen
    (:func:`meta_loss`): for ``validation_draws`` fixed pairs of batches per flight, drawn once
    from its two pools (:func:`~hmac_mini.learning.daiml_data.fixed_draws`), a fitted on the
    adaptation batch (clipped as in training) and the error on the training batch, relative to
    the training targets' mean square. The same measure on the training flights gives the
    training curve. The run keeps the weights of the best check and stops after ``patience``
    checks without improvement; ``epochs`` is the upper limit.

    Args:
        datasets: the training flights; ``condition_index`` is the discriminator's label
            (or the flight's position, with ``config.classes == "flight"``).
        config: hyperparameters (:class:`DAIMLConfig`).
        targets: per-flight targets replacing ``ds.y`` (the hierarchical loop's y_m).
        phi, discriminator: networks to continue training (fresh Adam states); new ones
            with the config's sizes if ``None``.
        validation, validation_targets: flights held out of training (and their targets,
            default their labels) for the checks and the early stop; ``None``: no checks,
            the last epoch's weights are kept.
        seed: seeds the initial weights, the pools, the flight order, the batches and the
            coin that decides each discriminator update; same seed, same result.
        progress: show a tqdm bar with the current losses.

    Returns:
        a :class:`DAIMLResult`.
    """
    start = start_daiml(
        datasets,
        config,
        targets=targets,
        phi=phi,
        discriminator=discriminator,
        validation=validation,
        validation_targets=validation_targets,
        seed=seed,
    )
    phi, discriminator, labels, flight_class = (
        start.phi,
        start.discriminator,
        start.labels,
        start.flight_class,
    )
    rng, pools, scale, xs_t, ys_t = start.rng, start.pools, start.scale, start.xs_t, start.ys_t
    validation_draws, training_draws = start.validation_draws, start.training_draws
    opt_phi = torch.optim.Adam(phi.parameters(), lr=config.lr_phi)
    opt_h = torch.optim.Adam(discriminator.parameters(), lr=config.lr_h)
    history = DAIMLHistory()
    best = (np.inf, None, None)  # (validation loss, phi state, h state)
    checks_without_gain = 0

    bar = tqdm(range(config.epochs), desc="DAIML", disable=not progress, leave=False)
    for epoch in bar:
        sums = np.zeros(3)
        for f in rng.permutation(len(datasets)):
            x_all, y_all = xs_t[f], ys_t[f]
            adapt_pool, train_pool = pools[f]
            adapt = torch.as_tensor(rng.choice(adapt_pool, config.adapt_batch, replace=False))
            train = torch.as_tensor(rng.choice(train_pool, config.train_batch, replace=False))
            target_class = torch.full((len(train),), flight_class[f], dtype=torch.long)
            update_h = bool(rng.random() < config.h_update_probability)  # h's own schedule
            sums += daiml_step(
                phi,
                discriminator,
                opt_phi,
                opt_h,
                x_all,
                y_all,
                adapt,
                train,
                target_class,
                config,
                update_h,
            )
        means = sums / len(datasets)
        history.loss_f.append(float(means[0]))
        history.discriminator_ce.append(float(means[1]))
        history.discriminator_accuracy.append(float(means[2]))
        bar.set_postfix(loss_f=f"{means[0]:.4f}", ce=f"{means[1]:.3f}", acc=f"{means[2]:.2f}")

        if validation is not None and (
            (epoch + 1) % config.validate_every == 0 or epoch + 1 == config.epochs
        ):
            loss_v = meta_loss(phi, validation_draws, config)
            history.check_epochs.append(epoch + 1)
            history.validation_loss.append(loss_v)
            history.train_check_loss.append(meta_loss(phi, training_draws, config))
            if loss_v < best[0]:
                best = (
                    loss_v,
                    copy.deepcopy(phi.state_dict()),
                    copy.deepcopy(discriminator.state_dict()),
                )
                history.best_epoch = epoch + 1
                checks_without_gain = 0
            else:
                checks_without_gain += 1
                if config.patience is not None and checks_without_gain >= config.patience:
                    break
    bar.close()
    if best[1] is not None:
        phi.load_state_dict(best[1])
        discriminator.load_state_dict(best[2])
    return DAIMLResult(phi, discriminator, config, history, labels, scale)
