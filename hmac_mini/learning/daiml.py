"""Domain Adversarial Invariant Meta-Learning (DAIML), paper eq. (3), as Neural-Fly runs it.

    max_h  min_{phi_m, a_m,1..K}  sum_k sum_i ( ||y_m,k^(i) - phi_m(x_k^(i)) a_m,k||^2
                                               - alpha * CE(h(phi_m(x_k^(i))), k) )      eq. (3)

The inner minimisation over a_m,k is not a free variable in the code: for every step it is the
clipped least-squares fit a*(phi_m) on a small *adaptation batch* of condition k (Alg. 1 lines
11-13 in :mod:`hmac_mini.learning.lstsq`), and phi_m is trained so that this fitted a predicts a
separate *training batch* of the same condition well. The discriminator h tries to tell the
condition k from the features phi_m(x); phi_m is rewarded (the minus sign) when h fails, so
phi_m keeps no trace of the condition and everything condition-specific goes into a_m,k.

One epoch (Neural-Fly's ``training-and-validation.ipynb`` loop):

    for each condition k, in a random order:
        draw an adaptation batch (32) and a training batch (256) of condition k
        a = a*(phi_m) on the adaptation batch, clipped to ||a||_F <= gamma       eq. (3) inner min
        step phi_m (Adam) on  MSE(phi_m(x) a, y) - alpha * CE(h(phi_m(x)), k)   eq. (3) min phi
        with probability 1/2: step h (Adam) on CE(h(phi_m(x)), k)               eq. (3) max h
        project every phi_m weight matrix to spectral norm <= 2

so an epoch makes K steps of phi_m. The loss backpropagates through a*(phi_m) as in
Neural-Fly. Two deliberate differences, both stated in :class:`DAIMLConfig`: the two batches
are drawn disjoint (Neural-Fly draws them independently, so they may share samples), and the
targets are divided by their RMS so that alpha and gamma do not depend on the force units.

All flights (sub-datasets) with the same ``condition_index`` are pooled into one condition;
the class label of the discriminator is the condition, not the flight.

Reading eq. (3): it sums over all N_k samples of every condition; the loop above is its
stochastic version (one condition, one batch per step), and the "min over a_m,k" is replaced
by the closed-form fit on a separate batch, which is what makes the learned phi_m useful for
*adapting* to a new condition from a few samples rather than just fitting the training ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm  # the text bar: a widget bar would be lost in the static book

from hmac_mini.learning.features import (
    PHI_M_DIM,
    PHI_M_HIDDEN,
    SPECTRAL_BOUND,
    FeatureNet,
    project_spectral_norm_,
)
from hmac_mini.learning.lstsq import DEFAULT_RIDGE, fit_coefficients_torch
from hmac_mini.learning.model_io import save_networks
from hmac_mini.data.subdataset import SubDataset


@dataclass(frozen=True)
class DAIMLConfig:
    """DAIML's hyperparameters, with where each one comes from.

    NF = Neural-Fly's training notebook and ``mlmodel.py``; paper = HMAC paper Sec. IV-C.
    """

    epochs: int = 200  # NF: the released model is the epoch-200 checkpoint
    adapt_batch: int = 32  # NF: K-shot adaptation batch
    train_batch: int = 256  # NF: training batch
    alpha: float = 0.01  # NF: weight of the discriminator loss in eq. (3)
    gamma: float = 10.0  # NF: Frobenius-norm clip of a (Alg. 1 lines 12-13)
    spectral_bound: float = SPECTRAL_BOUND  # NF: SN = 2
    lr_phi: float = 5e-4  # NF: Adam
    lr_h: float = 5e-4  # NF: Adam
    h_update_probability: float = 0.5  # NF: frequency_h = 2
    discriminator_hidden: tuple[int, ...] = (20,)  # NF: H_Net_CrossEntropy dim_a -> 20 -> K
    phi_hidden: tuple[int, ...] = PHI_M_HIDDEN  # paper: 30-40-30
    dim_a: int = PHI_M_DIM  # paper: 3
    ridge: float = DEFAULT_RIDGE  # ours: relative ridge of the LS fit (lstsq docstring)
    normalise_targets: bool = True  # ours: loss and clip on y / RMS(y) (NF: raw newtons)

    def __post_init__(self) -> None:
        if self.epochs < 0 or self.adapt_batch < 1 or self.train_batch < 1:
            raise ValueError(
                f"DAIMLConfig needs epochs >= 0 and batch sizes >= 1; got epochs={self.epochs}, "
                f"adapt_batch={self.adapt_batch}, train_batch={self.train_batch}."
            )
        if not 0.0 <= self.h_update_probability <= 1.0:
            raise ValueError("h_update_probability is a probability: choose it in [0, 1].")


@dataclass
class DAIMLHistory:
    """Per-epoch means over the epoch's K steps (one entry per epoch)."""

    loss_f: list[float] = field(default_factory=list)  # MSE on the training batches
    discriminator_ce: list[float] = field(default_factory=list)  # CE(h(phi(x)), k)
    discriminator_accuracy: list[float] = field(default_factory=list)  # h's hit rate

    def as_dict(self) -> dict:
        return {
            "loss_f": self.loss_f,
            "discriminator_ce": self.discriminator_ce,
            "discriminator_accuracy": self.discriminator_accuracy,
        }


@dataclass
class DAIMLResult:
    """What :func:`train_daiml` returns.

    Attributes:
        phi: the trained feature network phi_m.
        discriminator: the discriminator h (features -> condition logits).
        config: the configuration it was trained with.
        history: per-epoch losses and discriminator accuracy.
        condition_indices: the condition indices, in the order of h's outputs.
        target_scale: the RMS the targets were divided by during training (1.0 if not).
    """

    phi: FeatureNet
    discriminator: FeatureNet
    config: DAIMLConfig
    history: DAIMLHistory
    condition_indices: list[int]
    target_scale: float

    def save(self, path, *, overwrite: bool = False):
        """Write phi_m with the config (:func:`hmac_mini.learning.model_io.save_networks`); read back
        with ``load_networks(path, expect_networks=("phi_m",))``."""
        return save_networks(
            path,
            {"phi_m": self.phi},
            config=self.config,
            metadata={"trained_by": "daiml", "condition_indices": self.condition_indices},
            overwrite=overwrite,
        )


def group_by_condition(
    datasets: Sequence[SubDataset], targets: Sequence[np.ndarray] | None = None
) -> tuple[list[int], list[np.ndarray], list[np.ndarray]]:
    """Pool the flights of each condition: (condition indices, inputs, targets) per condition.

    ``targets`` replaces ``ds.y`` flight by flight (same order and shapes), e.g. the
    hierarchical loop's y_m = y - phi_r a_r; ``None`` uses the labels themselves.
    """
    if len(datasets) == 0:
        raise ValueError("no sub-datasets given: pass a non-empty list of SubDataset.")
    if targets is None:
        targets = [ds.y for ds in datasets]
    if len(targets) != len(datasets):
        raise ValueError(
            f"targets must give one array per sub-dataset: got {len(targets)} for "
            f"{len(datasets)} sub-datasets."
        )
    d_in, n_axes = datasets[0].d_in, datasets[0].n_axes
    for ds, y in zip(datasets, targets):
        if ds.d_in != d_in or np.shape(y) != (len(ds), n_axes):
            raise ValueError(
                f"sub-dataset {ds.condition!r}: inputs have {ds.d_in} columns and targets shape "
                f"{np.shape(y)}; every flight needs {d_in} input columns and targets "
                f"({len(ds)}, {n_axes})."
            )
    labels = sorted({ds.condition_index for ds in datasets})
    xs = [np.concatenate([ds.x for ds in datasets if ds.condition_index == k]) for k in labels]
    ys = [
        np.concatenate([y for ds, y in zip(datasets, targets) if ds.condition_index == k])
        for k in labels
    ]
    return labels, xs, ys


def _pooled_rms(arrays: Sequence[np.ndarray]) -> float:
    total = sum(float(np.sum(np.square(a))) for a in arrays)
    count = sum(a.size for a in arrays)
    rms = np.sqrt(total / count)
    if not np.isfinite(rms) or rms == 0.0:
        raise ValueError("the targets are all zero (or not finite): nothing to learn from them.")
    return float(rms)


def train_daiml(
    datasets: Sequence[SubDataset],
    config: DAIMLConfig = DAIMLConfig(),
    *,
    targets: Sequence[np.ndarray] | None = None,
    phi: FeatureNet | None = None,
    discriminator: FeatureNet | None = None,
    seed: int = 0,
    progress: bool = True,
) -> DAIMLResult:
    """Train phi_m with DAIML (eq. 3) on labelled flights.

    Args:
        datasets: the training flights; ``condition_index`` is the discriminator's label.
        config: hyperparameters (:class:`DAIMLConfig`).
        targets: per-flight targets replacing ``ds.y`` (the hierarchical loop's y_m).
        phi, discriminator: networks to continue training (fresh Adam states); new ones
            with the config's sizes if ``None``.
        seed: seeds the initial weights, the condition order, the batches and the coin
            that decides each discriminator update; same seed, same result.
        progress: show a tqdm bar with the current losses.

    Returns:
        a :class:`DAIMLResult`.
    """
    labels, xs, ys = group_by_condition(datasets, targets)
    n_needed = config.adapt_batch + config.train_batch
    for k, x in zip(labels, xs):
        if len(x) < n_needed:
            raise ValueError(
                f"condition {k} has {len(x)} samples, fewer than adapt_batch + train_batch = "
                f"{n_needed}; record longer flights or lower the batch sizes in DAIMLConfig."
            )
    scale = _pooled_rms(ys) if config.normalise_targets else 1.0
    xs_t = [torch.as_tensor(x, dtype=torch.float64) for x in xs]
    ys_t = [torch.as_tensor(y / scale, dtype=torch.float64) for y in ys]

    d_in = xs[0].shape[1]
    if phi is None:
        phi = FeatureNet(d_in, config.phi_hidden, config.dim_a, seed=seed)
    if discriminator is None:
        discriminator = FeatureNet(
            phi.dim_a, config.discriminator_hidden, len(labels), seed=seed + 1
        )
    if phi.d_in != d_in or discriminator.d_in != phi.dim_a or discriminator.dim_a != len(labels):
        raise ValueError(
            f"networks do not fit the data: phi {phi.architecture()}, discriminator "
            f"{discriminator.architecture()}, data d_in={d_in}, {len(labels)} conditions."
        )
    project_spectral_norm_(phi, config.spectral_bound)  # the constraint holds from the start
    opt_phi = torch.optim.Adam(phi.parameters(), lr=config.lr_phi)
    opt_h = torch.optim.Adam(discriminator.parameters(), lr=config.lr_h)
    rng = np.random.default_rng(seed)
    history = DAIMLHistory()

    bar = tqdm(range(config.epochs), desc="DAIML", disable=not progress, leave=False)
    for _ in bar:
        sums = np.zeros(3)
        for c in rng.permutation(len(labels)):
            x_all, y_all = xs_t[c], ys_t[c]
            # Disjoint adaptation and training batches of condition c.
            idx = torch.as_tensor(rng.choice(len(x_all), n_needed, replace=False))
            adapt, train = idx[: config.adapt_batch], idx[config.adapt_batch :]
            target_class = torch.full((len(train),), int(c), dtype=torch.long)

            # eq. (3), inner min over a_m,c: clipped least squares on the adaptation batch.
            a = fit_coefficients_torch(phi(x_all[adapt]), y_all[adapt], config.ridge, config.gamma)
            features = phi(x_all[train])
            loss_f = torch.mean((features @ a - y_all[train]) ** 2)
            logits = discriminator(features)
            loss_c = torch.nn.functional.cross_entropy(logits, target_class)
            # eq. (3), min over phi_m: fit the force, and maximise the discriminator's loss.
            opt_phi.zero_grad()
            (loss_f - config.alpha * loss_c).backward()
            opt_phi.step()

            # eq. (3), max over h: h learns to recognise the condition, on its own schedule,
            # from the features of the phi just updated (as Neural-Fly does).
            if rng.random() < config.h_update_probability:
                with torch.no_grad():
                    new_features = phi(x_all[train])
                opt_h.zero_grad()
                ce = torch.nn.functional.cross_entropy(discriminator(new_features), target_class)
                ce.backward()
                opt_h.step()

            project_spectral_norm_(phi, config.spectral_bound)
            accuracy = (logits.argmax(dim=1) == target_class).double().mean()
            sums += [loss_f.item(), loss_c.item(), accuracy.item()]
        means = sums / len(labels)
        history.loss_f.append(float(means[0]))
        history.discriminator_ce.append(float(means[1]))
        history.discriminator_accuracy.append(float(means[2]))
        bar.set_postfix(loss_f=f"{means[0]:.4f}", ce=f"{means[1]:.3f}", acc=f"{means[2]:.2f}")
    bar.close()
    return DAIMLResult(phi, discriminator, config, history, labels, scale)
