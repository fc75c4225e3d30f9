"""What the Table I experiment returns, read by name: one flight's outcome
(:class:`FlightOutcome`) and the whole run (:class:`ExperimentResult`: Table I's numbers,
the paired ratios, the showcase flights and the files written). The experiment itself is
:func:`hmac_mini.studies.experiment.protocol.run_experiment`; chapter 7, 'The protocol'.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hmac_mini.flight.records import FlightLog
from hmac_mini.studies.experiment.scenarios import ADAPTIVE


@dataclass
class FlightOutcome:
    """One flight's outcome: its record, and its log for the showcase seed's flights only."""

    record: dict
    log: FlightLog | None = None

    @property
    def estimate(self) -> np.ndarray | None:
        """Phi a^ per tick (N, 2) [N], the force an adaptive controller cancelled (from the log);
        None for the other controllers and for flights that kept no log."""
        if self.log is None or self.record["controller"] not in ADAPTIVE:
            return None
        return self.log.estimate


@dataclass
class ExperimentResult:
    """What :func:`~hmac_mini.studies.experiment.protocol.run_experiment` returns: the JSON
    content, the showcase flights, the files."""

    results: dict
    showcase: dict[str, dict[str, FlightOutcome]]
    table: str
    paths: dict[str, Path] = field(default_factory=dict)
    wall_s: float = float("nan")
    model_s: float = float("nan")

    @property
    def records(self) -> list[dict]:
        return self.results["records"]

    @property
    def summary(self) -> dict:
        return self.results["summary"]

    def mean(self, controller: str, scenario: str, metric: str = "mse_m2") -> float:
        """The mean over flight seeds of one metric of a cell (:mod:`.metrics`): the position
        MSE [m^2] by default (Table I's number), or e.g. ``rmse_x_m``, ``rmse_z_m``,
        ``estimate_error_effect_m``."""
        return self.summary["cells"][controller][scenario][metric]["mean"]

    def mse(self, controller: str, scenario: str) -> float:
        """Table I's number: the mean position MSE [m^2] of a controller in a scenario."""
        return self.mean(controller, scenario)

    def crashes(self, controller: str, scenario: str) -> int:
        """How many of a cell's flights crashed."""
        return self.summary["cells"][controller][scenario]["crashes"]

    def ratios(self, pair: str) -> dict[str, dict]:
        """The paired MSE ratio ``pair`` ("HMAC/NF") per scenario: its geometric mean, 95 %
        interval (``low``, ``high``), wins and per-seed values (:mod:`.metrics`)."""
        return self.summary["ratios"][pair]

    @property
    def pairs(self) -> list[str]:
        """The ratios the summary holds ("HMAC/NF", ...)."""
        return list(self.summary["ratios"])
