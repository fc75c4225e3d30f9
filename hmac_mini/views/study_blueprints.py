"""The rerun layouts (blueprints) of the studies' recordings: Table I's experiment and chapter 7,
the training-seed study, and the regime maps of chapter 8. The chapters' own layouts are in
:mod:`hmac_mini.views.blueprints`.
"""

from __future__ import annotations

import numpy as np
import rerun.blueprint as rrb

from hmac_mini.views.blueprints import ROOM, labelled_bars


def experiment(magnified_group: str = "magnified_50x") -> rrb.Container:
    """One Table I scenario: every controller's flight of one seed, side by side.

    Two room views: the paths at true scale (millimetre errors on a metre-sized path look
    alike), and the same paths with their errors drawn larger (/world/<magnified_group>).
    """
    return rrb.Horizontal(
        rrb.Vertical(
            rrb.Spatial2DView(
                origin="/",
                contents=["/world/**", f"- /world/{magnified_group}/**"],
                name="paths of every controller (one seed)",
                visual_bounds=ROOM,
            ),
            # No fixed bounds: the view fits its contents, so that the magnified loops stay in
            # the panel.
            rrb.Spatial2DView(
                origin="/",
                contents=["/world/fans", "/world/reference/**", f"/world/{magnified_group}/**"],
                name=f"errors drawn {magnified_group.split('_')[-1]} larger",
            ),
        ),
        rrb.Vertical(
            # The full legend (every controller) where there is room for it; the per-axis views
            # use the same colours, so theirs would only cover the curves.
            rrb.TimeSeriesView(
                origin="/plots/error",
                name="position error ||p - p_d|| [mm]",
                plot_legend=rrb.PlotLegend(corner=rrb.components.Corner2D.RightTop),
            ),
            rrb.TimeSeriesView(
                origin="/plots/error_x",
                name="error x [mm] (colours as above)",
                plot_legend=rrb.PlotLegend(visible=False),
            ),
            rrb.TimeSeriesView(
                origin="/plots/error_z",
                name="error z [mm] (colours as above)",
                plot_legend=rrb.PlotLegend(visible=False),
            ),
            rrb.TimeSeriesView(
                origin="/plots/force_x",
                name="force x: true vs estimates [N]",
                plot_legend=rrb.PlotLegend(corner=rrb.components.Corner2D.RightTop),
            ),
            rrb.TimeSeriesView(
                origin="/plots/force_z",
                name="force z: true vs estimates [N] (colours as above)",
                plot_legend=rrb.PlotLegend(visible=False),
            ),
            row_shares=[3, 1, 1, 2, 1],
        ),
        column_shares=[2, 3],
    )


def legend_room(values, legend_rows: int) -> tuple[float, float]:
    """A y range for a plot of ``values`` that leaves the plot's top free for a legend of
    ``legend_rows`` rows (a plot shows each legend row in about 6 % of its height)."""
    values = np.concatenate([np.ravel(v) for v in values])
    lo, hi = float(np.min(values)), float(np.max(values))
    span = hi - lo if hi > lo else max(abs(hi), 1.0) * 1e-3
    legend = min(0.6, 0.06 * (legend_rows + 1))
    bottom = lo - 0.05 * span
    return bottom, bottom + 1.1 * span / (1.0 - legend)


def chapter7(
    mse_range: tuple[float, float] | None = None, ratio_range: tuple[float, float] | None = None
) -> rrb.Container:
    """Table I over seeds: each flight's MSE per controller and the paired HMAC/NF ratio per
    seed (on the sequence timeline "seed"; hmac_mini.views.Recording.blueprint starts the viewer
    on it), and the sensor-noise study as bars, one group at each noise factor.

    ``mse_range`` (the same for the four scenarios) and ``ratio_range`` fix the y axes, e.g.
    from :func:`legend_room`, so that the legends sit above the curves."""

    def per_seed(origin: str, name: str, y_range, legend: bool = False) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(
            origin=origin,
            name=name,
            axis_y=rrb.ScalarAxis(range=y_range),
            plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=legend),
        )

    return rrb.Horizontal(
        rrb.Grid(
            per_seed(
                "/plots/mse/figure8",
                "Figure 8: log10 MSE [mm^2] per seed (x: seed)",
                mse_range,
                legend=True,
            ),
            per_seed(
                "/plots/mse/wave",
                "Wave: log10 MSE [mm^2] per seed (colours as in Figure 8)",
                mse_range,
            ),
            per_seed(
                "/plots/mse/figure8-transfer",
                "Figure8-transfer: log10 MSE [mm^2] per seed (colours as in Figure 8)",
                mse_range,
            ),
            per_seed(
                "/plots/mse/wave-transfer",
                "Wave-transfer: log10 MSE [mm^2] per seed (colours as in Figure 8)",
                mse_range,
            ),
        ),
        rrb.Vertical(
            per_seed("/plots/ratio", "HMAC / NF MSE per seed (x: seed)", ratio_range, legend=True),
            # Each group of bars stands at its noise factor on the x axis; the legend names
            # the bars.
            labelled_bars("/plots/noise", "figure-8 log10 MSE [mm^2] vs velocity-noise factor"),
            row_shares=[2, 3],
        ),
        column_shares=[3, 2],
    )


REGIME_AXIS_NAMES = {
    "time_scale": "time scale",
    "theory_dimension": "number of latent shapes (theory)",
    "flights_dimension": "number of latent shapes (flights)",
}
"""How a regime-map axis reads in its plot's title (the others read as they are named)."""


def regime_view_name(axis: str, values: list[float]) -> str:
    """The name of the regime map's plot of one axis (a still picks its view by name)."""
    name = REGIME_AXIS_NAMES.get(axis, axis)
    points = ", ".join(f"#{i}: {v:g}" for i, v in enumerate(values))
    return f"MSE ratio along the {name} (x: point #i, {points})"


def regime_map(
    axis_values: dict[str, list[float]],
    y_range: tuple[float, float] | None = None,
    learned: bool = False,
) -> rrb.Container:
    """Chapter 7's regime map (:mod:`hmac_mini.studies.regime.picture`): one plot per axis, the
    headroom on both paths with its interval and the theory's ratios against the point's index
    (the axis's values are in the plot's name), on a common y range; with ``learned`` the
    learned controllers' bars beside them."""

    def axis_view(axis: str, values: list[float], legend: bool) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(
            origin=f"/plots/regime/{axis}",
            name=regime_view_name(axis, values),
            axis_y=rrb.ScalarAxis(range=y_range),
            plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop, visible=legend),
        )

    grid = rrb.Grid(
        *(axis_view(axis, values, i == 0) for i, (axis, values) in enumerate(axis_values.items()))
    )
    if not learned:
        return grid
    bars = labelled_bars(
        "/plots/regime/learned",
        "learned points: per-cent change, ideal (blue) vs learned (green)",
        ["/plots/regime/learned/ideal/labels", "/plots/regime/learned/learned/labels"],
    )
    return rrb.Horizontal(grid, bars, column_shares=[3, 2])


def training_seeds_view(world: str, other: str) -> str:
    """The name of chapter 7's bar chart of HMAC/<other> per training seed in one world."""
    return f"{world}: HMAC / {other} per training seed, change in MSE [%]"


def training_seeds(worlds: list[str]) -> rrb.Container:
    """Chapter 7's training-seed study: per world, HMAC/NF and HMAC/NF5 of every training seed on
    both paths as per-cent changes (bars, each with the table naming them)."""
    return rrb.Horizontal(
        *(
            rrb.Vertical(
                labelled_bars(f"/plots/seeds/{w}/HMAC_NF", training_seeds_view(w, "NF")),
                labelled_bars(f"/plots/seeds/{w}/HMAC_NF5", training_seeds_view(w, "NF5")),
            )
            for w in worlds
        )
    )
