"""How long the Table I experiment takes (``python -m hmac_mini.experiment``), for the bench.

The figure is the wall time of one whole run, as a reader would start it: every controller
of Table I, every scenario, every seed, the recordings included, with as many worker
processes as the machine has CPUs. The models are loaded (or, the first time, trained)
before the clock starts and timed on their own: training belongs to chapters 3-4. The
experiment's files go to a temporary folder that is removed afterwards.

Quick mode times the quick experiment (3 seeds x 12 s); full mode the book's (20 seeds x
60 s). As everywhere in the bench, compare figures of one run, not of different machines.
"""

from __future__ import annotations

import os
import tempfile
import time

from hmac_mini.paths import output_dir
from hmac_mini.studies.experiment.protocol import BookFeatures, default_config, run_experiment


def run(quick: bool = False) -> dict:
    """The flat figures ``python -m hmac_mini.bench`` prints in its "experiment" section."""
    config = default_config(quick=quick)
    jobs = os.cpu_count() or 1
    features = BookFeatures(config.quick, output_dir())  # the book's cached models
    start = time.perf_counter()
    features.load()  # train (first time only) and cache, outside the experiment's clock
    models_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory(prefix="hmac_bench_experiment_") as folder:
        result = run_experiment(config, features=features, jobs=jobs, out_dir=folder)
    flights = len(result.records)
    simulated = flights * config.duration
    return {
        "mode": "quick" if config.quick else "full",
        "experiment_wall_s": result.wall_s,
        "models_load_or_train_s": models_s,
        "jobs": jobs,
        "flights": flights,
        "seeds": len(config.seeds),
        "flight_duration_s": config.duration,
        "simulated_x_realtime": simulated / result.wall_s,
    }


def main() -> None:
    for key, value in run().items():
        print(f"{key:26s} {value:10.4g}" if isinstance(value, float) else f"{key:26s} {value!s:>10}")


if __name__ == "__main__":
    main()
