"""What decides a book model's weights, and how one model is trained (chapters 3-4).

The configurations :data:`FULL` and :data:`QUICK` with their reasons, the validation split, the
training of one model by name (:func:`train_model`), the output normalisation
(:func:`normalised`), the configuration stored beside the weights and the digest of the
training data, and the training of several of one model at once (:func:`train_models_lockstep`,
the same weights), and the training histories read back from a model's file
(:func:`read_daiml_history`, :func:`read_round_histories`). Caching and loading the trained
models is :mod:`hmac_mini.studies.book.models`; training many in worker processes,
:mod:`hmac_mini.studies.book.training`.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import hashlib
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np
import torch

from hmac_mini.data.subdataset import SubDataset
from hmac_mini.learning.daiml import DAIMLConfig, DAIMLHistory, train_daiml
from hmac_mini.learning.features import FeatureNet
from hmac_mini.learning.hierarchical import (
    HierarchicalConfig,
    HierarchicalTask,
    RoundHistory,
    train_hierarchical,
    train_hierarchical_lockstep,
)
from hmac_mini.learning.lockstep import DAIMLTask, train_daiml_lockstep
from hmac_mini.learning.ssml import SSMLConfig, SSMLHistory
from hmac_mini.studies.record_fields import read_field, read_fields

MODEL_NAMES = ("NF", "HMAC", "NF5")
"""The models :func:`book_models` trains (see the module docstring)."""

CACHE_VERSION = 2
"""Bumped whenever this module changes what a model file means (part of the hash)."""

SEED = 0
"""One seed for every model: weights, batches, discriminator coins, SSML splits."""

SAMPLE_RATE_HZ = 100.0
"""The book's logging rate (``hmac_mini.world.params.RateParams``: the 100 Hz position loop)."""


@dataclass(frozen=True)
class BookModelsConfig:
    """Everything that decides the trained weights (besides the data).

    Attributes:
        hierarchical: the HMAC schedule, with the DAIML and SSML settings inside it.
        wide_dim: number of features of the "NF5" control model.
        seed: the one seed of all three trainings.
    """

    hierarchical: HierarchicalConfig
    wide_dim: int = 5
    seed: int = SEED

    @property
    def daiml_epochs(self) -> int:
        """DAIML epochs of the hierarchical schedule in total: what DAIML alone gets too."""
        h = self.hierarchical
        return h.initial_epochs + h.rounds * h.epochs_per_round

    @property
    def daiml_alone(self) -> DAIMLConfig:
        """The NF model's DAIML: the same settings, the same total number of epochs."""
        return replace(self.hierarchical.daiml, epochs=self.daiml_epochs)

    @property
    def daiml_wide(self) -> DAIMLConfig:
        """The NF5 model's DAIML: as NF, with ``wide_dim`` features."""
        return replace(self.daiml_alone, dim_a=self.wide_dim)


# --- The configuration, with its reasons ------------------------------------------------------
#
# DAIML (eq. 3): Neural-Fly's training notebook (DAIMLConfig's defaults): alpha = 0.01,
# adaptation batch 32, training batch 256 from disjoint pools per flight, one step per flight
# per epoch, Adam 5e-4 for phi and h, h updated with probability 1/2, gamma = 10, spectral
# norm <= 2; the paper's 30-40-30 phi_m with Neural-Fly's 2 learned features + the constant.
#
# Epochs: chosen by the validation flights (early stop: a check every 5 epochs, stop after 20
# checks without improvement, keep the best check). The cap only bounds the time: Neural-Fly
# trains 1,000 epochs and keeps epoch 200 (about 1,200 steps with six flights); with 9
# training flights our cap of 400 initial epochs is 3,600 steps, three times that.
#
# SSML (Alg. 1) at our 100 Hz (chapter 2's time scales):
#   b = 200 samples (2 s). a_r must be nearly constant within a window: the slowest-moving
#     latent states decorrelate in several seconds (chapter 2), so 2 s is a fraction of the
#     fastest of them; and the window must not follow the wind the vehicle meets (e-folding
#     under a second), which is phi_m's business.
#   c = 100 points (half the window): least squares of 2 coefficients per axis from 100 labels
#     has a standard error of a tenth of the label noise; the other 100 points are the loss.
#   stride 1: the paper's "slide this window by a single data".
#   lr 0.1, movement cost w_max = 0.1 growing by halves, anchored at the previous pass:
#     SSMLConfig's defaults (hmac_mini/learning/ssml.py explains each; chapter 4 measures it).
#     On some windows this plain SGD step is beyond its stability limit (lr times the data
#     term's largest curvature exceeds 2), so a pass stretches any difference between two
#     trainings, down to a last bit of the labels; DAIML's Adam stretches it too, more slowly.
#     The trained networks are a chaotic function of the data (`python -m
#     hmac_mini.studies.book.sensitivity` measures it, call by call): a claim about a trained
#     model rests on the training-seed study, not on one training.
#   20-10-2 phi_r: the paper's, with no constant feature (phi_m holds it).
#
# Hierarchical schedule (Fig. 3; the paper gives no numbers): DAIML (cap 400 epochs), then 3
# rounds of (1 SSML pass, DAIML with cap 50 epochs), every DAIML call stopped on validation.
_SSML_100HZ = SSMLConfig(window=200, adapt_points=100, stride=1)

FULL = BookModelsConfig(
    hierarchical=HierarchicalConfig(
        daiml=DAIMLConfig(),
        ssml=_SSML_100HZ,
        initial_epochs=400,
        rounds=3,
        passes_per_round=1,
        epochs_per_round=50,
    ),
)
"""The book's configuration (full mode)."""

QUICK = BookModelsConfig(
    hierarchical=HierarchicalConfig(
        daiml=DAIMLConfig(),
        ssml=replace(_SSML_100HZ, stride=2),
        initial_epochs=150,
        rounds=2,
        passes_per_round=1,
        epochs_per_round=25,
    ),
)
"""Quick mode (tests): the same learners on the shortened flights, with a shorter schedule
(at most 200 DAIML epochs in all, 2 SSML passes at stride 2). Its numbers are not the book's."""


def validation_split(flights: Sequence[SubDataset]) -> tuple[list[SubDataset], list[SubDataset]]:
    """(training, validation): the last flight of each condition with two or more flights
    is a validation flight; the rest train."""
    last = {}
    for i, ds in enumerate(flights):
        last[ds.condition_index] = i
    counts = {k: sum(ds.condition_index == k for ds in flights) for k in last}
    held = {i for k, i in last.items() if counts[k] >= 2}
    return (
        [ds for i, ds in enumerate(flights) if i not in held],
        [ds for i, ds in enumerate(flights) if i in held],
    )


@contextlib.contextmanager
def single_thread() -> Iterator[None]:
    """Train on one torch thread, then restore the caller's setting.

    The networks are tiny, so more threads only add overhead (``python -m hmac_mini.bench``
    measures it). A fixed thread count also makes the floating-point reductions, hence the
    weights, reproducible bit for bit.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def normalised(net: FeatureNet, x: np.ndarray) -> tuple[FeatureNet, float]:
    """A copy of ``net`` whose learned outputs have RMS 1 on the inputs x (the constant
    feature, if any, is 1 already), and the divisor used."""
    rms = float(np.sqrt(np.mean(net.features(x)[:, : net.n_learned] ** 2)))
    if not np.isfinite(rms) or rms == 0.0:
        raise ValueError(
            "a trained network's outputs are all zero (or not finite) on the training inputs."
        )
    scaled = copy.deepcopy(net)
    with torch.no_grad():
        scaled.layers[-1].weight.div_(rms)
        scaled.layers[-1].bias.div_(rms)
    return scaled.eval(), rms


def _daiml_history(history) -> dict:
    return {
        key: values if not isinstance(values, list) else [float(v) for v in values]
        for key, values in history.as_dict().items()
    }


def _hierarchical_history(run) -> dict:
    return {
        "initial_daiml": _daiml_history(run.initial_daiml),
        "rounds": [
            {
                "ssml": {k: [float(v) for v in vals] for k, vals in r.ssml.as_dict().items()},
                "daiml": _daiml_history(r.daiml),
                "residual_rms_before": float(r.residual_rms_before),
                "residual_rms_after": float(r.residual_rms_after),
            }
            for r in run.rounds
        ],
    }


def read_daiml_history(record: dict) -> DAIMLHistory:
    """A DAIML history read back from its record (what a model's ``history`` keeps under
    ``"daiml"``, and each round under ``"daiml"``); a missing key is a
    :class:`~hmac_mini.studies.record_fields.RecordKeyError` that names it."""
    return DAIMLHistory(**read_fields(record, DAIMLHistory.__dataclass_fields__, "a DAIML history"))


def read_ssml_history(record: dict) -> SSMLHistory:
    """An SSML history read back from its record (a round's ``"ssml"``)."""
    return SSMLHistory(**read_fields(record, SSMLHistory.__dataclass_fields__, "an SSML history"))


def read_round_histories(history: dict) -> list[RoundHistory]:
    """HMAC's rounds read back from its model's ``history`` (:func:`_hierarchical_history`
    wrote it), one :class:`~hmac_mini.learning.hierarchical.RoundHistory` per round."""
    rounds = read_field(history, "rounds", "a hierarchical model's history")
    out = []
    for i, record in enumerate(rounds):
        what = f"round {i + 1} of a hierarchical model's history"
        values = read_fields(record, RoundHistory.__dataclass_fields__, what)
        out.append(
            RoundHistory(
                read_ssml_history(values["ssml"]),
                read_daiml_history(values["daiml"]),
                values["residual_rms_before"],
                values["residual_rms_after"],
            )
        )
    return out


def _daiml_config(name: str, config: BookModelsConfig) -> DAIMLConfig:
    return config.daiml_alone if name == "NF" else config.daiml_wide


def train_model(
    name: str,
    training: Sequence[SubDataset],
    validation: Sequence[SubDataset],
    config: BookModelsConfig,
    progress: bool,
) -> tuple[dict[str, FeatureNet], dict]:
    """Train model ``name``; returns its raw networks and its history."""
    if name == "HMAC":
        run = train_hierarchical(
            training,
            config.hierarchical,
            validation=validation,
            seed=config.seed,
            progress=progress,
        )
        return {"phi_m": run.phi_m, "phi_r": run.phi_r}, _hierarchical_history(run)
    run = train_daiml(
        training,
        _daiml_config(name, config),
        validation=validation,
        seed=config.seed,
        progress=progress,
    )
    return {"phi_m": run.phi}, {"daiml": _daiml_history(run.history)}


def train_models_lockstep(
    name: str,
    trainings: Sequence[Sequence[SubDataset]],
    validations: Sequence[Sequence[SubDataset]],
    configs: Sequence[BookModelsConfig],
    progress: bool = False,
) -> list[tuple[dict[str, FeatureNet], dict]]:
    """:func:`train_model` for several trainings of model ``name`` at once (the same
    configuration but the seed, flights of the same shapes), in lockstep
    (:mod:`hmac_mini.learning.lockstep`): the same networks and histories, in order."""
    if len({replace(c, seed=0) for c in configs}) > 1:
        raise ValueError(
            "lockstep training needs one configuration for all models, the seed aside."
        )
    seeds = [c.seed for c in configs]
    if name == "HMAC":
        tasks = [HierarchicalTask(t, v, s) for t, v, s in zip(trainings, validations, seeds)]
        runs = train_hierarchical_lockstep(tasks, configs[0].hierarchical, progress=progress)
        return [({"phi_m": r.phi_m, "phi_r": r.phi_r}, _hierarchical_history(r)) for r in runs]
    tasks = [DAIMLTask(t, validation=v, seed=s) for t, v, s in zip(trainings, validations, seeds)]
    runs = train_daiml_lockstep(tasks, _daiml_config(name, configs[0]), progress=progress)
    return [({"phi_m": r.phi}, {"daiml": _daiml_history(r.history)}) for r in runs]


def stored_config(name: str, config: BookModelsConfig) -> dict:
    """What decides model ``name``'s weights, as JSON-ready data (stored in the file)."""
    trained_by = (
        config.hierarchical
        if name == "HMAC"
        else config.daiml_alone
        if name == "NF"
        else config.daiml_wide
    )
    return json.loads(
        json.dumps(
            {
                "model": name,
                "trainer": "hierarchical" if name == "HMAC" else "daiml",
                "training_config": dataclasses.asdict(trained_by),
                "seed": config.seed,
                "normalisation": (
                    "last layer divided by the learned outputs' RMS over all training inputs"
                ),
                "validation": "the last flight of each condition, for the early stop only",
                "cache_version": CACHE_VERSION,
            }
        )
    )


def data_digest(training: Sequence[SubDataset]) -> str:
    """SHA-256 (first 16 hex digits) over the inputs, labels and condition indices."""
    digest = hashlib.sha256()
    for ds in training:
        digest.update(f"{ds.condition_index}|{ds.x.shape}|{ds.y.shape}".encode())
        digest.update(np.ascontiguousarray(ds.x, dtype=np.float64).tobytes())
        digest.update(np.ascontiguousarray(ds.y, dtype=np.float64).tobytes())
    return digest.hexdigest()[:16]
