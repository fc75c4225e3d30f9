"""The Table I experiment's recordings: per scenario, every controller's flight of the
showcase seed side by side (the paper's Fig. 7), true to scale and with the errors magnified."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from hmac_mini import views
from hmac_mini.flight.trajectories import make_trajectory
from hmac_mini.studies.experiment.scenarios import ExperimentConfig, ExperimentScenario
from hmac_mini.views import study_blueprints
from hmac_mini.world.wind import wind_condition

MAGNIFY = 50
"""The recordings also draw p_d + MAGNIFY (p - p_d): the error, magnified, around the path."""
MAGNIFIED_GROUP = (
    f"magnified_{MAGNIFY}x"  # their entity group: /world/magnified_50x/<controller>/path
)


def recording_name(prefix: str, scenario: str) -> str:
    return f"{prefix}_{scenario.replace('-', '_')}"


def write_recording(
    folder: Path, name: str, spec: ExperimentScenario, flights: Mapping, config: ExperimentConfig
) -> Path:
    """One scenario, every controller's flight of the showcase seed, side by side.

    ``flights``: controller -> :class:`hmac_mini.studies.experiment.result.FlightOutcome` with its
    log; an adaptive controller's estimate is the log's (``log.estimate``, the force it cancelled).

    Entities: ``/world/reference/<trajectory>``, ``/world/flights/<controller>/path`` and
    ``.../vehicle`` (animated), ``/world/magnified_50x/<controller>/path`` (the error
    drawn 50 times larger around the reference, in a view of its own), ``/plots/error/<controller>``
    (||p - p_d|| [mm]), ``/plots/error_x/<controller>``, ``/plots/error_z/<controller>`` [mm], and
    for the adaptive controllers ``/plots/force_x/<controller>``, ``/plots/force_z/<controller>``
    (their estimate Phi a^ [N]) next to ``/plots/force_x/true``, ``/plots/force_z/true`` (the
    simulator's force during the HMAC flight, or the first flight drawn).
    """
    with views.open_recording(name, folder) as rec:
        condition = wind_condition(spec.condition)
        views.log_fans(rec, condition)
        views.log_wind_field(rec, condition)
        trajectory = make_trajectory(spec.trajectory)
        views.log_reference(
            rec, spec.trajectory, trajectory.sample(np.linspace(0.0, config.duration, 3000))
        )
        truth_from = "HMAC" if "HMAC" in flights else next(iter(flights))
        for i, (controller, flight) in enumerate(flights.items()):
            log = flight.log
            color = views.flight_colors(controller, i)
            views.log_flight_path(rec, controller, log, color=color)
            views.log_vehicle_animation(rec, controller, log, every=10, color=color)
            # The errors are millimetres on a metre-sized path: draw them magnified as well.
            magnified = log.p_d + MAGNIFY * (log.p - log.p_d)
            views.log_path(rec, controller, magnified, color=color, group=MAGNIFIED_GROUP)
            error_mm = 1e3 * (log.p - log.p_d)
            views.log_series(
                rec,
                f"error/{controller}",
                log.t,
                np.linalg.norm(error_mm, axis=1),
                names=[controller],
                colors=[color],
            )
            views.log_series(
                rec,
                f"error_x/{controller}",
                log.t,
                error_mm[:, 0],
                names=[controller],
                colors=[color],
            )
            views.log_series(
                rec,
                f"error_z/{controller}",
                log.t,
                error_mm[:, 1],
                names=[controller],
                colors=[color],
            )
            if flight.estimate is not None:
                views.log_series(
                    rec,
                    f"force_x/{controller}",
                    log.t,
                    flight.estimate[:, 0],
                    names=[controller],
                    colors=[color],
                )
                views.log_series(
                    rec,
                    f"force_z/{controller}",
                    log.t,
                    flight.estimate[:, 1],
                    names=[controller],
                    colors=[color],
                )
        truth = flights[truth_from].log
        grey = views.flight_colors("reference")
        views.log_series(
            rec,
            "force_x/true",
            truth.t,
            truth.f_true[:, 0],
            names=[f"true ({truth_from} flight)"],
            colors=[grey],
        )
        views.log_series(
            rec,
            "force_z/true",
            truth.t,
            truth.f_true[:, 1],
            names=[f"true ({truth_from} flight)"],
            colors=[grey],
        )
        rec.blueprint(study_blueprints.experiment(MAGNIFIED_GROUP))
    return rec.path
