"""Statistics over seeds: a mean with its Student-t interval, and paired ratios.

Every experiment in the book repeats a flight over many seeds, and a seed gives every
controller the same wind, latent realisation and sensor noise (common random numbers).
So two controllers are compared seed by seed: the ratio of their errors per seed,
summarised by its geometric mean, with the t-interval of the mean of the log-ratios mapped
back through exp (a ratio's natural scale is logarithmic: 0.5 and 2 are equally far from 1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def t_interval(values: Sequence[float], level: float = 0.95) -> dict:
    """Mean and the Student-t interval mean +- t_{(1+level)/2, n-1} s / sqrt(n); n = 1 gives no
    interval."""
    x = np.asarray(values, dtype=float)
    n = len(x)
    if n == 0:
        return {"n": 0, "mean": None, "low": None, "high": None, "std": None}
    mean = float(x.mean())
    if n == 1:
        return {"n": 1, "mean": mean, "low": None, "high": None, "std": None}
    std = float(x.std(ddof=1))
    # scipy.stats is imported here, where the quantile is needed: it is slow to import, and
    # every command and worker process imports this module, most of them never for an interval.
    from scipy import stats

    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * std / math.sqrt(n)
    return {"n": n, "mean": mean, "low": mean - half, "high": mean + half, "std": std}


def geometric_mean(values: Sequence[float]) -> float:
    """exp(mean log x): the average of ratios on their natural, logarithmic scale."""
    return float(np.exp(np.mean(np.log(np.asarray(values, dtype=float)))))


def paired_ratio(
    records: Sequence[dict],
    numerator: str,
    denominator: str,
    scenario: str,
    metric: str = "mse_m2",
    level: float = 0.95,
) -> dict:
    """Seed-by-seed ratio numerator/denominator of ``metric``: geometric mean and its interval.

    The interval is the t-interval of the mean of log r_i, mapped through exp. Seeds where
    either controller crashed are left out (and counted).
    """
    by_seed: dict[int, dict[str, float | None]] = {}
    for r in records:
        if r["scenario"] == scenario and r["controller"] in (numerator, denominator):
            by_seed.setdefault(r["seed"], {})[r["controller"]] = r[metric]
    pairs = sorted(
        (seed, v[numerator], v[denominator])
        for seed, v in by_seed.items()
        if v.get(numerator) is not None and v.get(denominator) is not None
    )
    ratios = [a / b for _, a, b in pairs]
    skipped = len(by_seed) - len(pairs)
    out = {
        "numerator": numerator,
        "denominator": denominator,
        "scenario": scenario,
        "metric": metric,
        "n": len(pairs),
        "seeds_skipped_for_crashes": skipped,
        "per_seed": ratios,
        "geometric_mean": None,
        "low": None,
        "high": None,
        "percent_change": None,
        "wins": None,
    }
    if not pairs:
        return out
    log_stats = t_interval(np.log(ratios), level)
    g = math.exp(log_stats["mean"])
    out.update(
        geometric_mean=g, percent_change=100.0 * (g - 1.0), wins=int(sum(r < 1 for r in ratios))
    )
    if log_stats["low"] is not None:
        out.update(low=math.exp(log_stats["low"]), high=math.exp(log_stats["high"]))
    return out
