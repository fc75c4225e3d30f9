"""A world's headroom results: what the study flies (:data:`STRUCTURES` on :data:`PATHS`), its
summary per path (:func:`summarise`, read by name through :class:`HeadroomSummary` and
:class:`HeadroomResults`) and the frozen files every chapter reads (:func:`frozen_results`,
checked against :func:`hmac_mini.studies.headroom.fingerprint.world_fingerprint`). The study
itself flies in :mod:`hmac_mini.studies.headroom.headroom`. Chapter 8, 'Ideal features: what
the hierarchy could buy'.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmac_mini.studies.headroom.fingerprint import world_fingerprint
from hmac_mini.studies.record_fields import read_field
from hmac_mini.studies.seed_statistics import paired_ratio

STRUCTURES = ("NF-ideal", "NF5-ideal", "HMAC-ideal")
"""The three controllers on the ideal features, with the world's gains
(:func:`hmac_mini.control.gains.adaptive_gains`), all on the composite adaptation law of paper
eqs. 6-8 (:class:`hmac_mini.control.adaptive_controller.CompositeAdaptiveController`):

    ============ ==================================================================
    NF-ideal     phi_m* in one fast block (the manageable gains)
    NF5-ideal    [phi_m*, phi_r*] in one fast block: the right shapes, no hierarchy
    HMAC-ideal   phi_m* fast, phi_r* slow: block-diagonal lambda and Q (eqs. 7-8)
    ============ ==================================================================
"""
PATHS = ("figure8", "wave")
FORMAT = "hmac_mini.headroom"


# --- the frozen headroom ---------------------------------------------------------------------
FROZEN = Path(__file__).resolve().parent / "frozen_headroom"
"""The worlds' frozen headroom files, ``headroom_<world>.json`` (README.md there)."""


class FrozenHeadroomError(ValueError):
    """A frozen headroom file that is missing or no longer belongs to today's world and gains."""


def frozen_results(world_name: str, folder: Path = FROZEN) -> dict:
    """A world's frozen headroom results (the file :func:`headroom` wrote when it was frozen),
    checked to belong to today's world and gains: a :class:`FrozenHeadroomError` that says what
    to do when its fingerprint is not :func:`world_fingerprint` ``(world_name)``.

    Every world's headroom was flown once, before any learned controller flew there, and
    frozen in ``frozen_headroom/`` (its README lists them) with the fingerprint of the world,
    force laws, ideal features and gains it was flown with; this is the one reader of those
    files."""
    path = Path(folder) / f"headroom_{world_name}.json"
    if not path.is_file():
        raise FrozenHeadroomError(
            f"no frozen headroom for world {world_name!r}: {path} does not exist "
            f"(frozen worlds: {', '.join(sorted(frozen_worlds(folder))) or 'none'})"
        )
    results = json.loads(path.read_text())
    today = world_fingerprint(world_name)
    if results.get("world_fingerprint") != today:
        raise FrozenHeadroomError(
            f"{path} was flown in world {world_name!r} with fingerprint "
            f"{results.get('world_fingerprint')}, but today's world and gains give {today}: the "
            "world, its air plates, its gains, the force laws or the ideal features changed "
            "after the headroom was frozen. Undo that change, or, if it is meant, fly the "
            "headroom again and freeze it (python -m hmac_mini.studies.headroom --world "
            f"{world_name} --seeds 10 --out {path.parent} --overwrite) and update the table in "
            "README.md there"
        )
    return results


def frozen_worlds(folder: Path = FROZEN) -> list[str]:
    """The worlds with a frozen headroom file in ``folder``."""
    return sorted(p.stem.removeprefix("headroom_") for p in Path(folder).glob("headroom_*.json"))


def geometric_mean_mse(records: list[dict], structure: str, path: str) -> float | None:
    values = [
        r["mse_m2"] for r in records if r["controller"] == structure and r["scenario"] == path
    ]
    if not values or any(v is None for v in values):
        return None  # a crash: this structure cannot be the better one
    return float(np.exp(np.mean(np.log(values))))


def summarise(records: list[dict]) -> dict:
    """Per path: each structure's geometric-mean MSE, the pairwise ratios and the headroom.

    The **headroom** on a path is HMAC-ideal's MSE over that of the better of NF-ideal and
    NF5-ideal (the one with the smaller geometric-mean MSE over the seeds), paired by flight
    seed: the geometric mean of the per-seed ratios with the t-interval of their logs
    (:func:`hmac_mini.studies.seed_statistics.paired_ratio`). Below 1 the hierarchy's
    structure alone pays; about 1, no learning of phi_r could make HMAC beat Neural-Fly there.
    """
    out = {}
    for path in PATHS:
        means = {s: geometric_mean_mse(records, s, path) for s in STRUCTURES}
        one_block = [s for s in ("NF-ideal", "NF5-ideal") if means[s] is not None]
        better = min(one_block, key=lambda s: means[s]) if one_block else None
        ratios = {
            f"{a}/{b}": paired_ratio(records, a, b, path)
            for a, b in (
                ("HMAC-ideal", "NF-ideal"),
                ("HMAC-ideal", "NF5-ideal"),
                ("NF5-ideal", "NF-ideal"),
            )
        }
        head = ratios[f"HMAC-ideal/{better}"] if better else None
        out[path] = {
            "geometric_mean_mse_m2": means,
            "better_one_block": better,
            "ratios": ratios,
            "headroom": None
            if head is None
            else {k: head[k] for k in ("geometric_mean", "low", "high", "n", "wins")},
        }
    return out


@dataclass(frozen=True)
class HeadroomSummary:
    """:func:`summarise`'s per-path summary, read by name: the headroom, the better one-block
    structure, each structure's geometric-mean MSE and the pairwise ratios. ``record`` is the
    JSON as written (a world's file, a regime point's ``summary``)."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> HeadroomSummary:
        """The summary of a headroom file or a regime point (its ``summary``)."""
        return cls(record)

    @property
    def paths(self) -> list[str]:
        """The paths it has ("figure8", "wave")."""
        return list(self.record)

    def _path(self, path: str) -> dict:
        return read_field(self.record, path, "the headroom summary")

    def headroom(self, path: str) -> dict | None:
        """The headroom on ``path``: HMAC-ideal's MSE over the better one-block structure's, as
        a paired ratio (``geometric_mean``, ``low``, ``high``, ``n``, ``wins``); None where the
        one-block structures both crashed."""
        return read_field(self._path(path), "headroom", f"the headroom summary of {path!r}")

    def better_one_block(self, path: str) -> str | None:
        """The one-block structure with the smaller geometric-mean MSE on ``path``
        ("NF-ideal" or "NF5-ideal"); None where both crashed."""
        return read_field(self._path(path), "better_one_block", f"the headroom summary of {path!r}")

    def mses(self, path: str) -> dict[str, float | None]:
        """Each structure's geometric-mean position MSE [m^2] over the seeds on ``path``, by
        structure; None after a crash."""
        return read_field(self._path(path), "geometric_mean_mse_m2", f"the summary of {path!r}")

    def mse(self, path: str, structure: str) -> float | None:
        """One structure's geometric-mean position MSE [m^2] on ``path`` (:meth:`mses`)."""
        return read_field(self.mses(path), structure, f"the geometric-mean MSEs on {path!r}")

    def ratio(self, path: str, pair: str) -> dict:
        """The paired ratio ``pair`` ("HMAC-ideal/NF-ideal", ...) on ``path``."""
        ratios = read_field(self._path(path), "ratios", f"the headroom summary of {path!r}")
        return read_field(ratios, pair, f"the ratios on {path!r}")


@dataclass(frozen=True)
class HeadroomResults:
    """What :func:`headroom` returns and writes (``headroom_<world>.json``), read by name."""

    record: dict

    @classmethod
    def from_record(cls, record: dict) -> HeadroomResults:
        """A world's headroom results, as :func:`headroom` wrote them."""
        return cls(record)

    @classmethod
    def frozen(cls, world_name: str, folder: Path = FROZEN) -> HeadroomResults:
        """A world's frozen headroom (:func:`frozen_results`, which checks its fingerprint)."""
        return cls(frozen_results(world_name, folder))

    def _get(self, key: str):
        return read_field(self.record, key, "the headroom results")

    @property
    def summary(self) -> HeadroomSummary:
        """The headroom per path (:func:`summarise`)."""
        return HeadroomSummary(self._get("summary"))

    @property
    def records(self) -> list[dict]:
        """One record per flight (:func:`flight_record`)."""
        return self._get("records")

    @property
    def duration_s(self) -> float:
        """Each flight's duration [s]."""
        return self._get("duration_s")

    @property
    def transient_s(self) -> float:
        """The start-up transient left out of every MSE [s]."""
        return self._get("transient_s")
