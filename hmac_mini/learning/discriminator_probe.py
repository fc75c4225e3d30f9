"""Can a discriminator learn the conditions from frozen features at all? A fresh h trained as
DAIML's loop trains it, with phi frozen and alpha = 0 (chapter 3, "The discriminator")."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from hmac_mini.data.subdataset import SubDataset
from hmac_mini.learning.daiml_config import DAIMLConfig
from hmac_mini.learning.daiml_data import checked_targets, split_pools
from hmac_mini.learning.features import FeatureNet


def discriminator_on_frozen_features(
    phi: FeatureNet,
    datasets: Sequence[SubDataset],
    config: DAIMLConfig = DAIMLConfig(),
    *,
    epochs: int | None = None,
    seed: int = 0,
) -> list[float]:
    """Train a fresh h exactly as DAIML's loop does (same batches, schedule and Adam), on the
    features of a *frozen* phi and with alpha = 0: can h learn the classes at all?

    Returns h's accuracy on each epoch's training batches (mean over the epoch's steps),
    measured before each step as in :func:`hmac_mini.learning.daiml.train_daiml`.
    """
    checked_targets(datasets, None)
    if config.classes == "condition":
        labels = sorted({ds.condition_index for ds in datasets})
        flight_class = [labels.index(ds.condition_index) for ds in datasets]
    else:
        labels, flight_class = list(range(len(datasets))), list(range(len(datasets)))
    rng = np.random.default_rng(seed)
    pools = [split_pools(len(ds), config, rng) for ds in datasets]
    features = [torch.as_tensor(phi.features(ds.x)) for ds in datasets]
    h = FeatureNet(phi.dim_a, config.discriminator_hidden, len(labels), seed=seed + 1)
    opt_h = torch.optim.Adam(h.parameters(), lr=config.lr_h)
    accuracy = []
    for _ in range(config.epochs if epochs is None else epochs):
        hits = []
        for f in rng.permutation(len(datasets)):
            rng.choice(pools[f][0], config.adapt_batch, replace=False)  # keep DAIML's draws
            train = torch.as_tensor(rng.choice(pools[f][1], config.train_batch, replace=False))
            target_class = torch.full((len(train),), flight_class[f], dtype=torch.long)
            logits = h(features[f][train])
            hits.append(float((logits.argmax(dim=1) == target_class).double().mean()))
            if rng.random() < config.h_update_probability:
                opt_h.zero_grad()
                torch.nn.functional.cross_entropy(logits, target_class).backward()
                opt_h.step()
        accuracy.append(float(np.mean(hits)))
    return accuracy
