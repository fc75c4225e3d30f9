"""What DAIML trains on (:mod:`hmac_mini.learning.daiml`): the sub-datasets checked against
their targets and pooled by condition, each flight's disjoint adaptation and training pools, and
the fixed validation draws every check scores. Chapter 3, 'Three ways to train a
representation'.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from hmac_mini.data.subdataset import SubDataset
from hmac_mini.learning.daiml_config import DAIMLConfig


def checked_targets(datasets: Sequence[SubDataset], targets) -> list[np.ndarray]:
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
        if not (np.all(np.isfinite(ds.x)) and np.all(np.isfinite(y))):
            raise ValueError(
                f"sub-dataset {ds.condition!r} ({ds.meta.get('file', 'no file')}) holds NaN or inf "
                "in its inputs or targets; drop or repair those samples before training."
            )
    return list(targets)


def group_by_condition(
    datasets: Sequence[SubDataset], targets: Sequence[np.ndarray] | None = None
) -> tuple[list[int], list[np.ndarray], list[np.ndarray]]:
    """Pool the flights of each condition: (condition indices, inputs, targets) per condition.

    ``targets`` replaces ``ds.y`` flight by flight (same order and shapes), e.g. the
    hierarchical loop's y_m = y - phi_r a_r; ``None`` uses the labels themselves.
    """
    targets = checked_targets(datasets, targets)
    labels = sorted({ds.condition_index for ds in datasets})
    xs = [np.concatenate([ds.x for ds in datasets if ds.condition_index == k]) for k in labels]
    ys = [
        np.concatenate([y for ds, y in zip(datasets, targets) if ds.condition_index == k])
        for k in labels
    ]
    return labels, xs, ys


def pooled_rms(arrays: Sequence[np.ndarray]) -> float:
    """The root mean square over every entry of ``arrays``: the scale DAIML divides its
    targets by (:attr:`~hmac_mini.learning.daiml_config.DAIMLConfig.normalise_targets`)."""
    total = sum(float(np.sum(np.square(a))) for a in arrays)
    count = sum(a.size for a in arrays)
    rms = np.sqrt(total / count)
    if not np.isfinite(rms) or rms == 0.0:
        raise ValueError("the targets are all zero (or not finite): nothing to learn from them.")
    return float(rms)


def split_pools(n_samples: int, config: DAIMLConfig, rng: np.random.Generator):
    """One flight's disjoint (adaptation pool, training pool) of sample indices.

    The adaptation pool holds the share adapt_batch / (adapt_batch + train_batch) of the
    samples (at least adapt_batch), the training pool the rest (at least train_batch).
    """
    if n_samples < config.samples_per_flight:
        raise ValueError(
            f"a flight has {n_samples} samples, fewer than adapt_batch + train_batch = "
            f"{config.samples_per_flight}; record longer flights or lower the batch sizes in "
            "DAIMLConfig."
        )
    n_adapt = round(n_samples * config.adapt_batch / config.samples_per_flight)
    n_adapt = min(max(n_adapt, config.adapt_batch), n_samples - config.train_batch)
    order = rng.permutation(n_samples)
    return order[:n_adapt], order[n_adapt:]


def fixed_draws(
    datasets: Sequence[SubDataset],
    targets: Sequence[np.ndarray],
    scale: float,
    config: DAIMLConfig,
    seed: int,
) -> list[tuple[torch.Tensor, ...]]:
    """``validation_draws`` (x_adapt, y_adapt, x_train, y_train) per flight, from its pools,
    drawn once (from their own generator) so that every check scores the same samples."""
    rng = np.random.default_rng([seed, 1])
    draws = []
    for ds, y in zip(datasets, targets):
        adapt_pool, train_pool = split_pools(len(ds), config, rng)
        for _ in range(config.validation_draws):
            adapt = rng.choice(adapt_pool, config.adapt_batch, replace=False)
            train = rng.choice(train_pool, config.train_batch, replace=False)
            draws.append(
                tuple(
                    torch.as_tensor(v, dtype=torch.float64)
                    for v in (ds.x[adapt], y[adapt] / scale, ds.x[train], y[train] / scale)
                )
            )
    return draws
