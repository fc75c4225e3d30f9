"""Timings of the learning side, for ``python -m hmac_mini.bench`` (which prints them).

Each function runs its measurement once, on synthetic data of the planar simulator's size
(d_in = 6, two axes, 50 Hz flights from :mod:`hmac_mini.data.synthetic`), and returns a flat dict
of numbers whose keys carry their units. Wall-clock times depend on the machine and on
``torch.get_num_threads()`` (the caller's choice; on 2 cores, 1 thread is usually fastest for
networks this small), which is returned with the figures. :func:`run` measures on one thread,
as the book trains (:func:`hmac_mini.studies.book.models.single_thread`): on a shared machine
a second thread waits for cores that other processes hold, and the figures would time that.

What "per 1,000 samples·epoch" means:

* DAIML: an epoch is K steps on fixed-size batches (32 + 256 samples per condition), so its
  cost does not grow with the dataset. We report the time per step and per epoch, and the
  time per 1,000 *processed* samples (adaptation + training batches).
* SSML: a pass (epoch) slides the window over every sample of every flight at stride 1, so its
  cost is proportional to the data: seconds per pass divided by (total samples / 1,000).
"""

from __future__ import annotations

import time

import numpy as np
import torch

from hmac_mini.learning.daiml import DAIMLConfig, train_daiml
from hmac_mini.learning.features import NumpyFeatures, make_phi_m, make_phi_r
from hmac_mini.learning.ssml import SSMLConfig, train_ssml
from hmac_mini.studies.book.models import single_thread
from hmac_mini.data.synthetic import TwoSourceSpec, two_source_flights

PLANAR = TwoSourceSpec(n_conditions=3, flights_per_condition=2, d_in=6, n_axes=2)


def time_daiml(epochs: int = 50, seed: int = 0) -> dict:
    """DAIML training speed on 3 planar conditions x 2 flights x 20 s."""
    flights = two_source_flights(TwoSourceSpec(duration_s=20.0), seed=seed)
    config = DAIMLConfig(epochs=epochs)
    train_daiml(flights, DAIMLConfig(epochs=2), seed=seed, progress=False)  # warm-up
    start = time.perf_counter()
    train_daiml(flights, config, seed=seed, progress=False)
    wall = time.perf_counter() - start
    steps = epochs * PLANAR.n_conditions
    processed = steps * (config.adapt_batch + config.train_batch)
    return {
        "daiml_ms_per_step": 1e3 * wall / steps,
        "daiml_ms_per_epoch_3_conditions": 1e3 * wall / epochs,
        "daiml_s_per_1000_processed_samples": wall / (processed / 1000),
        "torch_threads": torch.get_num_threads(),
    }


def time_ssml(duration_s: float = 10.0, seed: int = 0) -> dict:
    """SSML training speed (one pass at stride 1) on 6 planar flights of ``duration_s``."""
    flights = two_source_flights(TwoSourceSpec(duration_s=duration_s), seed=seed)
    config = SSMLConfig(passes=1, stride=1)
    train_ssml(flights, SSMLConfig(passes=1, stride=50), seed=seed, progress=False)  # warm-up
    start = time.perf_counter()
    result = train_ssml(flights, config, seed=seed, progress=False)
    wall = time.perf_counter() - start
    samples = sum(len(f) for f in flights)
    return {
        "ssml_ms_per_step": 1e3 * wall / len(result.history.step_loss),
        "ssml_s_per_1000_samples_epoch": wall / (samples / 1000),
        "ssml_flights": len(flights),
        "torch_threads": torch.get_num_threads(),
    }


def _call_times_us(fn, x, repeats: int) -> np.ndarray:
    for _ in range(50):  # warm-up
        fn(x)
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter_ns()
        fn(x)
        times[i] = time.perf_counter_ns() - start
    return times / 1e3


def time_feature_forward(repeats: int = 5000, seed: int = 0) -> dict:
    """Per-control-step cost of phi(x) for one input vector: numpy path against torch.

    numpy: :meth:`NumpyFeatures.evaluate_into` (no allocation); torch: what a controller
    would otherwise do per tick, ``net(torch.from_numpy(x)).numpy()`` under ``no_grad``.
    """
    x = np.random.default_rng(seed).normal(size=PLANAR.d_in)
    out = {}
    for name, net in (("phi_m", make_phi_m(PLANAR.d_in, seed)), ("phi_r", make_phi_r(PLANAR.d_in, seed))):
        fast = NumpyFeatures(net)
        buffer = np.empty(net.dim_a)
        numpy_us = _call_times_us(lambda v: fast.evaluate_into(v, buffer), x, repeats)

        def torch_call(v, net=net):
            with torch.no_grad():
                return net(torch.from_numpy(v)).numpy()

        torch_us = _call_times_us(torch_call, x, repeats)
        for path, times in (("numpy", numpy_us), ("torch", torch_us)):
            out[f"{name}_{path}_median_us"] = float(np.median(times))
            out[f"{name}_{path}_p95_us"] = float(np.percentile(times, 95))
    out["torch_threads"] = torch.get_num_threads()
    return out


def run(quick: bool = False) -> dict:
    """All learning figures in one flat dict (what ``python -m hmac_mini.bench`` prints)."""
    figures = {}
    with single_thread():
        figures.update(time_daiml(epochs=10 if quick else 50))
        figures.update(time_ssml(duration_s=4.0 if quick else 10.0))
        figures.update(time_feature_forward(repeats=1000 if quick else 5000))
    return figures
