"""The regime map as a picture: the headroom along each axis, the theory beside it (chapter 8).

:func:`log_regime_map` draws, per axis of :mod:`hmac_mini.studies.regime.regime_map` (size, beta,
time_scale, noise), one plot on the sequence timeline :data:`TIMELINE`, whose step is the
point's index along that axis: the headroom on each path with its interval, the theory's ratio
at the same point (:mod:`hmac_mini.studies.regime.theory`) and the line at 1, and with
``learned`` the learned controllers at the two worlds' points. :func:`log_dimension_map` draws
chapter 8's map along the latent dimension the same way. Shown in chapter 8, 'Where the
hierarchy pays: the regime map' and 'The map along the latent dimension, in flights'.
"""

from __future__ import annotations

import math

import numpy as np

from hmac_mini import views
from hmac_mini.studies.headroom.results import PATHS
from hmac_mini.studies.regime.regime_map import axes_of
from hmac_mini.views import palette

TIMELINE = "axis_point"
"""The sequence timeline of the map's plots: a point's index along its axis."""
THEORY_COLORS = [palette.SERIES[2], palette.SERIES[3]]  # position, force
ONE_COLOR = palette.SERIES[7]  # the line at 1: near white, apart from every series
IDEAL_COLOR, LEARNED_COLOR = palette.group_color(0), palette.group_color(2)


def _number(value) -> float:
    return math.nan if value is None else float(value)


def _lighter(color, amount: float = 0.5) -> tuple[int, int, int]:
    return tuple(int(round(c + (255 - c) * amount)) for c in color)


def axis_values(results: dict) -> dict[str, list[float]]:
    """Per axis, the values of its points, in the order they are drawn."""
    return {
        axis: [results["points"][i]["point"][axis] for i in idx]
        for axis, idx in axes_of(results).items()
    }


def _log_theory(rec, axis: str, rows: list[dict]) -> np.ndarray:
    steps = np.arange(len(rows))
    ratios = np.array([[row["position"], row["force"]] for row in rows])
    views.log_sequence(
        rec,
        f"regime/{axis}/theory",
        ratios,
        TIMELINE,
        steps=steps,
        names=["theory: position MS ratio", "theory: force MS ratio"],
        colors=THEORY_COLORS,
    )
    views.log_sequence(
        rec,
        f"regime/{axis}/one",
        np.ones(len(rows)),
        TIMELINE,
        steps=steps,
        names=["1: no headroom"],
        colors=[ONE_COLOR],
    )
    return ratios


def log_regime_map(
    rec,
    results: dict,
    theory: list[dict],
    learned: dict | None = None,
    theory_only: dict[str, list[dict]] | None = None,
) -> dict[str, np.ndarray]:
    """Log the map from :func:`hmac_mini.studies.regime.regime_map.regime_map`'s
    ``results`` and :func:`hmac_mini.studies.regime.theory.theory_beside`'s rows for the same
    points (same order). ``learned``: {world: {"ideal": frozen_headroom(world),
    "learned": learned_headroom(summary)}} of :mod:`hmac_mini.studies.regime.regime_map`.
    ``theory_only``: {axis: theory rows in its order} for an axis the theory has and the map not
    (e.g. omega, :func:`hmac_mini.studies.regime.theory.omega_sweep`): its theory and the line at 1.
    Returns every finite value drawn per axis (for the plots' ranges); a crashed point is a gap.

    Per axis, on :data:`TIMELINE` (a sequence timeline counts in integers; the axis's values
    are in the plot's name, :func:`hmac_mini.views.study_blueprints.regime_map`):

    * ``/plots/regime/<axis>/<path>``: the headroom on the path (HMAC-ideal over the better of
      NF-ideal and NF5-ideal, MSE) and its 95 % interval's ends, three lines;
    * ``/plots/regime/<axis>/theory``: the linear-Gaussian theory's ratio at the same point
      (:mod:`hmac_mini.studies.regime.theory`), of the position and of the force-estimate
      error;
    * ``/plots/regime/<axis>/one``: the line at 1, where the hierarchy neither pays nor costs.

    An axis of the theory alone (the shape's frequency omega) gets the last two only. With
    ``learned`` also the learned controllers at the two worlds' points, as bars of the per-cent
    change 100 (ratio - 1) at ``/plots/regime/learned/ideal`` (the world's frozen ideal
    headroom) and ``/plots/regime/learned/learned`` (learned HMAC over the better learned
    one-block network), each with its labels table."""
    if len(theory) != len(results["points"]):
        raise ValueError(
            f"{len(theory)} theory rows for {len(results['points'])} map points; "
            "compute the theory at every point of the map"
        )
    drawn = {}
    for axis, idx in axes_of(results).items():
        steps = np.arange(len(idx))
        values = []
        for j, path in enumerate(PATHS):
            heads = [results["points"][i]["summary"][path]["headroom"] or {} for i in idx]
            columns = np.array(
                [[_number(h.get(k)) for k in ("geometric_mean", "low", "high")] for h in heads]
            )
            color = views.flight_colors(path, j)
            views.log_sequence(
                rec,
                f"regime/{axis}/{path}",
                columns,
                TIMELINE,
                steps=steps,
                names=[f"{path} headroom", f"{path} 95 % low", f"{path} 95 % high"],
                colors=[color, _lighter(color), _lighter(color)],
            )
            values.append(columns)
        ratios = _log_theory(rec, axis, [theory[i] for i in idx])
        every = np.concatenate([np.ravel(v) for v in values] + [np.ravel(ratios), [1.0]])
        drawn[axis] = every[np.isfinite(every)]
    for axis, rows in (theory_only or {}).items():
        drawn[axis] = np.append(np.ravel(_log_theory(rec, axis, rows)), 1.0)
    if learned:
        labels = [f"{world}, {path}" for world in learned for path in PATHS]
        for kind, offset, color in (("ideal", -0.4, IDEAL_COLOR), ("learned", 0.0, LEARNED_COLOR)):
            change = [
                100.0 * (_number(learned[w][kind][p]["geometric_mean"]) - 1.0)
                for w in learned
                for p in PATHS
            ]
            views.log_bars(
                rec,
                f"regime/learned/{kind}",
                change,
                abscissa=np.arange(len(change)) + offset,
                widths=np.full(len(change), 0.4),
                color=color,
                labels=[f"{label}: {kind}" for label in labels],
                value_format="{:+.1f} %",
            )
    return drawn


# Hues of the palette's series (never a controller's colour), bright on the viewer's background.
DRIFT_COLORS = {
    "constant": palette.SERIES[0],
    "walk": palette.SERIES[5],
    "jumps": palette.SERIES[4],
}
SIZE_COLORS = [palette.SERIES[i] for i in (0, 5, 4, 6)]


def log_dimension_map(
    rec, theory_rows: list[dict], dimension_map: dict, noise: float = 1.0
) -> dict[str, np.ndarray]:
    """Chapter 8's picture along the latent dimension, on :data:`TIMELINE` (a point's index
    along the dimension; the dimensions are in the plot's name):

    * ``/plots/regime/theory_dimension/size_<mN>``: the theory's position ratio per number of
      shapes, one line per total size (:func:`hmac_mini.studies.regime.theory.dimension_sweep`'s
      rows), and ``.../one``, the line at 1;
    * ``/plots/regime/flights_dimension/<drift>``: the flights' headroom and its interval's ends
      per number of shapes at the map's own size and ``noise``, one plot per drift, with the
      theory at the same points (``.../theory_<drift>``) and the line at 1.

    Returns every finite value drawn per plot (for the plots' ranges)."""
    drawn = {}
    sizes = sorted({row["theory_point"]["sigma_r"] for row in theory_rows})
    values = [np.ones(1)]
    for size, color in zip(sizes, SIZE_COLORS[-len(sizes) :]):
        ratios = np.array(
            [row["position"] for row in theory_rows if row["theory_point"]["sigma_r"] == size]
        )
        views.log_sequence(
            rec,
            f"regime/theory_dimension/size_{1e3 * size:g}",
            ratios,
            TIMELINE,
            names=[f"theory, {1e3 * size:g} mN"],
            colors=[color],
        )
        values.append(ratios)
    views.log_sequence(
        rec,
        "regime/theory_dimension/one",
        np.ones(len(values[-1])),
        TIMELINE,
        names=["1: no headroom"],
        colors=[ONE_COLOR],
    )
    drawn["theory_dimension"] = np.concatenate(values)
    sizes_flown = [e["point"]["size"] for e in dimension_map["points"]]
    book_size = min(sizes_flown)
    values = [np.ones(1)]
    for drift, color in DRIFT_COLORS.items():
        on = sorted(
            (
                e
                for e in dimension_map["points"]
                if e["point"]["drift"] == drift
                and e["point"]["size"] == book_size
                and e["point"]["noise"] == noise
            ),
            key=lambda e: e["point"]["dim"],
        )
        if not on:
            continue
        columns = np.array(
            [
                [_number(e["summary"]["headroom"][k]) for k in ("geometric_mean", "low", "high")]
                for e in on
            ]
        )
        views.log_sequence(
            rec,
            f"regime/flights_dimension/{drift}",
            columns,
            TIMELINE,
            names=[f"{drift}: headroom", f"{drift}: 95 % low", f"{drift}: 95 % high"],
            colors=[color, _lighter(color), _lighter(color)],
        )
        theory = np.array([e["theory"]["position"] for e in on])
        views.log_sequence(
            rec,
            f"regime/flights_dimension/theory_{drift}",
            theory,
            TIMELINE,
            names=[f"{drift}: theory"],
            colors=[_lighter(color, 0.25)],
        )
        values += [np.ravel(columns), theory]
        steps = len(on)
    views.log_sequence(
        rec,
        "regime/flights_dimension/one",
        np.ones(steps),
        TIMELINE,
        names=["1: no headroom"],
        colors=[ONE_COLOR],
    )
    every = np.concatenate(values)
    drawn["flights_dimension"] = every[np.isfinite(every)]
    return drawn
