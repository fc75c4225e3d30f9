"""The training-seed study's results (:mod:`hmac_mini.studies.experiment.training_seeds` flies
it): what it compares (:data:`CONTROLLERS` on :data:`PATHS` in :data:`WORLD_NAMES`), each
ratio with its two intervals (:func:`summarise`), the file read by name
(:class:`TrainingSeedStudy`, :class:`SeedSummary`, :class:`RepresentationTables`) and what a
text can quote of it (:func:`findings`). Chapter 7, 'Training seeds: one network is one draw'.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hmac_mini.studies.record_fields import read_field
from hmac_mini.studies.seed_statistics import paired_ratio, t_interval

FORMAT = "hmac_mini.training_seeds"
PATHS = ("figure8", "wave")
CONTROLLERS = ("NF", "NF5", "HMAC")
WORLD_NAMES = ("benign", "crooked-plate")
LEARNED_RATIOS = (("HMAC", "NF"), ("NF5", "NF"), ("HMAC", "NF5"))
IDEAL = "ideal"
"""The training-seed entry of the ideal features' flights."""


def _ratio_over_training_seeds(
    records: list[dict],
    numerator: tuple,
    denominator: tuple,
    path: str,
    training_seeds: Sequence[int],
) -> dict:
    """Per training seed, the geometric mean over flight seeds of the paired ratio; then their
    t-interval on logs. ``numerator``/``denominator``: (controller, training seed or None = the
    same as the loop's, or IDEAL)."""
    per_seed = []
    for s in training_seeds:
        rows = []
        for (controller, fixed), tag in ((numerator, "a"), (denominator, "b")):
            seed = s if fixed is None else fixed
            rows += [
                {**r, "controller": tag}
                for r in records
                if r["controller"] == controller and r["training_seed"] == seed
            ]
        ratio = paired_ratio(rows, "a", "b", path)
        if ratio["geometric_mean"] is not None:
            per_seed.append(ratio["geometric_mean"])
    stats = t_interval(np.log(per_seed))
    out = {
        "per_training_seed": per_seed,
        "n": stats["n"],
        "geometric_mean": None,
        "low": None,
        "high": None,
        "wins": int(sum(r < 1 for r in per_seed)),
    }
    if stats["mean"] is not None:
        out["geometric_mean"] = math.exp(stats["mean"])
    if stats["low"] is not None:
        out.update(low=math.exp(stats["low"]), high=math.exp(stats["high"]))
    return out


def summarise(records: list[dict], training_seeds: Sequence[int]) -> dict:
    """Per path: the learned ratios with both intervals, and learned over ideal.

    Two intervals for one ratio, e.g. HMAC/NF on a path:

    * *flight seeds only*: the book's models (training seed 0), the t-interval of the
      per-flight-seed log-ratios (:func:`hmac_mini.studies.seed_statistics.paired_ratio`), as
      Table I has it;
    * *training seeds*: per training seed, the geometric mean of the paired ratio over the
      flight seeds; then the t-interval of those logs over the training seeds. It holds the
      spread of training, which the first does not.

    Learned against ideal (HMAC/HMAC-ideal, NF/NF-ideal, NF5/NF5-ideal) pairs each training
    seed's flights with the ideal flights of the same flight seed, summarised the second way.
    """
    out = {}
    for path in PATHS:
        entry = {}
        for a, b in LEARNED_RATIOS:
            book = [r for r in records if r["training_seed"] == training_seeds[0]]
            flight_only = paired_ratio(book, a, b, path)
            entry[f"{a}/{b}"] = {
                "training_seeds": _ratio_over_training_seeds(
                    records, (a, None), (b, None), path, training_seeds
                ),
                "flight_seeds_book_model": {
                    k: flight_only[k] for k in ("geometric_mean", "low", "high", "n", "wins")
                },
            }
        for c in CONTROLLERS:
            entry[f"{c}/{c}-ideal"] = {
                "training_seeds": _ratio_over_training_seeds(
                    records, (c, None), (c, IDEAL), path, training_seeds
                )
            }
        ideal = [r for r in records if r["training_seed"] == IDEAL]
        for a, b in LEARNED_RATIOS:
            r = paired_ratio(ideal, a, b, path)
            entry[f"{a}-ideal/{b}-ideal"] = {
                k: r[k] for k in ("geometric_mean", "low", "high", "n", "wins")
            }
        out[path] = entry
    return out


@dataclass(frozen=True)
class SeedSummary:
    """One world's :func:`summarise` (per path, every ratio), read by name. ``record``: the
    JSON as written (what :func:`hmac_mini.studies.regime.regime_map.learned_headroom` reads)."""

    record: dict

    @property
    def paths(self) -> list[str]:
        """The paths it has ("figure8", "wave")."""
        return list(self.record)

    def _ratio(self, path: str, pair: str) -> dict:
        entry = read_field(self.record, path, "the training-seed summary")
        return read_field(entry, pair, f"the training-seed summary of {path!r}")

    def over_training_seeds(self, path: str, pair: str) -> dict:
        """A learned ratio ("HMAC/NF", "NF/NF-ideal", ...) over the training seeds: its geometric
        mean and interval, ``wins``, ``n`` and ``per_training_seed`` (the geometric mean over
        flight seeds of each training seed's ratio)."""
        return read_field(self._ratio(path, pair), "training_seeds", f"the ratio {pair}")

    def book_model(self, path: str, pair: str) -> dict:
        """A learned ratio ("HMAC/NF", "NF5/NF", "HMAC/NF5") of the book's models (training seed
        0) alone, with its interval over flight seeds, as Table I has it."""
        return read_field(self._ratio(path, pair), "flight_seeds_book_model", f"the ratio {pair}")

    def ideal(self, path: str, pair: str) -> dict:
        """A ratio of the ideal structures ("HMAC-ideal/NF-ideal", ...), over flight seeds."""
        return self._ratio(path, pair)


@dataclass(frozen=True)
class RepresentationTables:
    """One world's representation check (``representation`` of the study's file), read by name: the
    whole-flight R² of the true forces by each learned feature set, per training seed, and by
    the ideal features."""

    record: dict

    def _tables(self, key: str) -> dict:
        return read_field(self.record, key, "the representation check")

    @property
    def learned_names(self) -> list[str]:
        """The learned feature sets ("NF phi_m", ..., "HMAC phi_r", ...)."""
        return list(next(iter(self._tables("per_training_seed").values())))

    @property
    def ideal_names(self) -> list[str]:
        """The ideal feature sets ("phi_m*", "phi_r*", "[phi_m*, phi_r*]")."""
        return list(self._tables("ideal"))

    @staticmethod
    def _flight(table: dict, name: str, force: str) -> float:
        row = read_field(read_field(table, name, "a representation table"), "flight", name)
        return read_field(row, force, f"the whole-flight R² of {name}")

    def learned_r2(self, name: str, force: str) -> list[float]:
        """Per training seed, a learned feature set's whole-flight R² of the true ``force``
        ("manageable" or "latent")."""
        tables = self._tables("per_training_seed").values()
        return [self._flight(table, name, force) for table in tables]

    def ideal_r2(self, name: str, force: str) -> float:
        """An ideal feature set's whole-flight R² of the true ``force``."""
        return self._flight(self._tables("ideal"), name, force)


@dataclass(frozen=True)
class TrainingSeedStudy:
    """What :func:`~hmac_mini.studies.experiment.training_seeds.training_seed_study` returns
    (and chapter 7 writes as ``training_seeds.json``), read by name."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> TrainingSeedStudy:
        """The study as
        :func:`~hmac_mini.studies.experiment.training_seeds.training_seed_study` returned it,
        or as its file holds it."""
        return cls(record)

    def _get(self, key: str):
        return read_field(self.record, key, "the training-seed study")

    @property
    def worlds(self) -> list[str]:
        """The worlds it flew in."""
        return self._get("worlds")

    @property
    def training_seeds(self) -> list[int]:
        """The training seeds (0: the book's models)."""
        return self._get("training_seeds")

    @property
    def flight_seeds(self) -> list[int]:
        """The flight seeds every trained set flew."""
        return self._get("flight_seeds")

    @property
    def duration_s(self) -> float:
        """Each flight's duration [s]."""
        return self._get("duration_s")

    @property
    def machine(self) -> dict:
        """The machine it ran on (:func:`hmac_mini.machine.machine_record`)."""
        return self._get("machine")

    def summary(self, world_name: str) -> SeedSummary:
        """One world's ratios per path."""
        return SeedSummary(read_field(self._get("summary"), world_name, "the study's summary"))

    def representation(self, world_name: str) -> RepresentationTables:
        """One world's representation check."""
        tables = read_field(self._get("representation"), world_name, "the representation")
        return RepresentationTables(tables)


def findings(results: dict) -> dict:
    """What the study's summary says, as numbers a text can quote (chapter 7 does): per ratio,
    over every world and path, the range of its geometric means, how many of its intervals lie
    wholly above 1 and wholly below 1, and per cell how many training seeds the numerator won;
    the book model's (training seed 0) HMAC/NF per cell; and how much wider the interval over
    training seeds is than the book model's over flight seeds."""
    cells = [(w, path, results["summary"][w][path]) for w in results["worlds"] for path in PATHS]

    def over(key: str, field: str | None = "training_seeds") -> dict:
        rows = [entry[key][field] if field else entry[key] for _, _, entry in cells]
        means = [r["geometric_mean"] for r in rows if r["geometric_mean"] is not None]
        return {
            "low": min(means) if means else None,
            "high": max(means) if means else None,
            "above_1": sum(r["low"] is not None and r["low"] > 1.0 for r in rows),
            "below_1": sum(r["high"] is not None and r["high"] < 1.0 for r in rows),
            "wins": [r.get("wins") for r in rows],
            "n": [r.get("n") for r in rows],
        }

    out = {
        "training_seeds": len(results["training_seeds"]),
        "cells": len(cells),
        "cell_names": [(w, path) for w, path, _ in cells],
    }
    for a, b in LEARNED_RATIOS:
        out[f"{a}/{b}"] = over(f"{a}/{b}")
    for c in CONTROLLERS:
        out[f"{c}/{c}-ideal"] = over(f"{c}/{c}-ideal")
    for b in ("NF", "NF5"):
        out[f"HMAC-ideal/{b}-ideal"] = over(f"HMAC-ideal/{b}-ideal", None)
    out["book_model_HMAC/NF"] = [
        entry["HMAC/NF"]["training_seeds"]["per_training_seed"][0] for _, _, entry in cells
    ]
    widths = []
    for _, _, entry in cells:
        seeds, book = (
            entry["HMAC/NF"]["training_seeds"],
            entry["HMAC/NF"]["flight_seeds_book_model"],
        )
        if None not in (seeds["low"], book["low"]) and book["high"] > book["low"]:
            widths.append(
                math.log(seeds["high"] / seeds["low"]) / math.log(book["high"] / book["low"])
            )
    out["width_over_flight_seeds"] = (min(widths), max(widths)) if widths else None
    return out
