"""Training the book's models in worker processes (:func:`hmac_mini.studies.book.models.trained_sets`; one model: :mod:`.recipe`).

One request is one model to train and cache. :func:`train_missing` trains the requests whose
cache file is missing, alone or in fresh worker interpreters that receive their requests on
stdin (``python -m hmac_mini.studies.book.training``); the weights do not depend on which.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hmac_mini.data.subdataset import SubDataset
from hmac_mini.learning.model_io import save_networks
from hmac_mini.studies.book.recipe import (BookModelsConfig, data_digest, normalised, single_thread, stored_config,
                                           train_model, validation_split)


@dataclass(frozen=True)
class TrainingRequest:
    """One model to train and cache: everything a worker process needs."""

    name: str
    path: Path
    config: BookModelsConfig
    training: tuple[SubDataset, ...]
    progress: bool


def train_and_save(request: TrainingRequest) -> None:
    """Train one model on one torch thread, normalise it and save it under its cache name."""
    training = list(request.training)
    digest = data_digest(training)
    fit, validation = validation_split(training)
    x_train = np.concatenate([ds.x for ds in fit])
    with single_thread():
        raw, history = train_model(request.name, fit, validation, request.config, request.progress)
    networks, rms = {}, {}
    for key, net in raw.items():
        networks[key], rms[key] = normalised(net, x_train)
    try:
        save_networks(request.path, networks, config=stored_config(request.name, request.config),
                      metadata={"data_digest": digest, "output_rms": rms, "history": history,
                                "condition_indices": sorted({d.condition_index for d in training})})
    except FileExistsError:
        pass  # another process saved it meanwhile: the caller's check decides


def train_missing(requests: Sequence[TrainingRequest], jobs: int) -> None:
    """Train every request whose cache file is missing, in up to ``jobs`` worker processes.

    Each model is trained alone on one thread from its own seed, so its weights do not depend
    on ``jobs`` or on what else trains beside it. The workers are fresh interpreters
    (``python -m hmac_mini.studies.book.training``, handed their requests on stdin), not forks:
    a process forked after torch has run a parallel region inherits OpenMP's thread pool in a
    state that can deadlock the child's first matrix product. The slowest (HMAC) start first,
    dealt out in turn so that every worker gets a like share."""
    todo = sorted((r for r in requests if not r.path.exists()), key=lambda r: r.name != "HMAC")
    if jobs <= 1 or len(todo) <= 1:
        for request in todo:
            train_and_save(request)
        return
    shares = [todo[i::jobs] for i in range(min(jobs, len(todo)))]
    workers = []
    for share in shares:
        log = tempfile.TemporaryFile()
        worker = subprocess.Popen([sys.executable, "-m", "hmac_mini.studies.book.training"],
                                  stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=log)
        worker.stdin.write(pickle.dumps([replace(r, progress=False) for r in share]))
        worker.stdin.close()
        workers.append((worker, log))
    failures = []
    for worker, log in workers:
        worker.wait()
        log.seek(0)
        if worker.returncode != 0:
            failures.append(log.read().decode(errors="replace")[-3000:])
        log.close()
    if failures:
        raise RuntimeError(f"training in a worker process failed:\n{failures[0]}")


if __name__ == "__main__":  # a worker of train_missing: its requests arrive on stdin
    for _request in pickle.loads(sys.stdin.buffer.read()):
        train_and_save(_request)
