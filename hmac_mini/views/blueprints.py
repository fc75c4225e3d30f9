"""Each chapter's rerun layout (blueprint), kept here and out of the chapters' way."""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

from hmac_mini.views.labelled_bars import BOUNDS

ROOM = rrb.VisualBounds2D(x_range=[-2.1, 1.9], y_range=[-2.5, 0.0])  # view y is -z after the flip


def world_view(name: str = "room (x-z, z up)") -> rrb.Spatial2DView:
    # The view's origin is the root, so that /world's flip transform applies to its contents
    # (a view's origin defines its reference frame: its own transform would be ignored).
    return rrb.Spatial2DView(origin="/", contents=["/world/**"], name=name, visual_bounds=ROOM)


def chapter1() -> rrb.Container:
    return rrb.Horizontal(
        world_view(),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/plots/error", name="position error [cm]"),
            rrb.TimeSeriesView(origin="/plots/force", name="disturbance force, wind3 [N]"),
            rrb.TimeSeriesView(origin="/plots/theta", name="pitch [deg]"),
        ),
        column_shares=[3, 2],
    )


def chapter2() -> rrb.Container:
    return rrb.Horizontal(
        world_view("training flights"),
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/plots/label", name="label y vs true force, x [N]"),
            rrb.TimeSeriesView(origin="/plots/split", name="manageable vs latent force [N]"),
            rrb.TimeSeriesView(origin="/plots/latent", name="latent state: kappa, draft"),
            rrb.TimeSeriesView(origin="/plots/fit", name="per-condition fit residual [N]"),
        ),
        column_shares=[2, 3],
    )


def chapter2_worlds() -> rrb.Container:
    """The latent force of one flight in the benign and the crooked-plate world, one axis
    per view."""
    return rrb.Vertical(
        rrb.TimeSeriesView(origin="/plots/worlds/x", name="latent force f_r,x in both worlds [N]"),
        rrb.TimeSeriesView(origin="/plots/worlds/z", name="latent force f_r,z in both worlds [N]"),
    )


# Chapter 5's force entities under /plots/force (each with an x and a z column) and their colours,
# the same in the x and the z view: true force grey, estimate green, its two blocks blue and orange.
FORCE_SERIES = {
    "true": (220, 220, 220),
    "estimate": (77, 175, 74),
    "manageable_part": (55, 126, 184),
    "latent_part": (230, 85, 13),
}


def axis_view(
    origin: str, name: str, column: int, colors: dict, legend: bool = True
) -> rrb.TimeSeriesView:
    """A time-series view of one column (0: x, 1: z) of the two-column series <origin>/<entity>,
    each entity in its colour from ``colors``: the other column is hidden through the view's
    SeriesLines override (visible_series). The legend (top left) lists both columns."""
    visible = [column == 0, column == 1]
    overrides = {
        f"{origin}/{e}": rr.SeriesLines(visible_series=visible, colors=[c, c])
        for e, c in colors.items()
    }
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        overrides=overrides,
        plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop, visible=legend),
    )


def chapter5() -> rrb.Container:
    """Online adaptation: a^_m and a^_r in time and their spectra, the gain P, the forces."""
    return rrb.Horizontal(
        rrb.Vertical(
            world_view("HMAC on the figure-8"),
            # One axis per view (the x and z curves would fill one view, with no room for its
            # legend); the force grows over the flight, so its legend sits in the empty top left.
            axis_view(
                "/plots/force", "force: true vs Phi a^ and its two blocks [N]", 0, FORCE_SERIES
            ),
            axis_view(
                "/plots/force",
                "force z: true vs Phi a^ and its two blocks [N] (colours as above)",
                1,
                FORCE_SERIES,
                legend=False,
            ),
            row_shares=[4, 2, 2],
        ),
        rrb.Vertical(
            # One gain setting per tab: each coefficient view holds one block's few curves.
            rrb.Tabs(
                rrb.Vertical(
                    rrb.TimeSeriesView(
                        origin="/plots/a_m/book_gains", name="a^_m: manageable coefficients"
                    ),
                    rrb.TimeSeriesView(
                        origin="/plots/a_r/book_gains", name="a^_r: latent coefficients"
                    ),
                    name="the book's gains",
                ),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin="/plots/a_m/equal_gains", name="a^_m, equal gains"),
                    rrb.TimeSeriesView(origin="/plots/a_r/equal_gains", name="a^_r, equal gains"),
                    name="equal gains",
                ),
            ),
            rrb.TimeSeriesView(
                origin="/plots/psd", name="power spectral density (x: frequency [Hz], log10)"
            ),
            rrb.TimeSeriesView(origin="/plots/gain", name="P: adaptation gain over time"),
            row_shares=[2, 1, 1],
        ),
        column_shares=[2, 3],
    )


def chapter5_headroom() -> rrb.Container:
    """Ideal features: the frozen headroom per world as bars (figure-8 and wave side by side, the
    intervals in the label tables) and the three structures' errors along one flight."""
    return rrb.Horizontal(
        labelled_bars(
            "/plots/headroom",
            "headroom per world: figure-8 (orange), wave (green)",
            ["/plots/headroom/figure8/labels", "/plots/headroom/wave/labels"],
        ),
        rrb.TimeSeriesView(
            origin="/plots/error", name="position error of NF-ideal, NF5-ideal, HMAC-ideal [mm]"
        ),
        column_shares=[1, 1],
    )


def chapter6() -> rrb.Container:
    """The stability argument: V and its envelopes per plate, rates, bad gains, Kalman, linear part.

    The log10 views get fixed y ranges, so that V, its envelope (6.14) and the a priori bound
    (6.20), orders of magnitude apart, are all in sight."""

    def log_view(origin: str, name: str, y_range: tuple[float, float]) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=origin, name=name, axis_y=rrb.ScalarAxis(range=y_range))

    return rrb.Horizontal(
        rrb.Vertical(
            world_view("HMAC flights and the two bad-gain flights"),
            rrb.TimeSeriesView(origin="/plots/closed_loop", name="what eq. 6.3 leaves over, x [N]"),
            row_shares=[3, 2],
        ),
        rrb.Tabs(
            rrb.Vertical(
                log_view(
                    "/plots/V/type1",
                    "HMAC, plate type 1: log10 V, E^2 (6.14), a priori (6.20)",
                    (-1.0, 16.0),
                ),
                log_view(
                    "/plots/V/type2",
                    "HMAC, plate type 2: log10 V, E^2 (6.14), a priori (6.20)",
                    (-1.0, 16.0),
                ),
                log_view("/plots/V_nfc", "NF-C: log10 V and its envelope E^2", (-3.0, 3.0)),
                log_view("/plots/parts", "the two parts of V (log10)", (-8.0, 3.0)),
                name="V along flights",
            ),
            rrb.Vertical(
                log_view(
                    "/plots/start", "from a confident wrong estimate: log10 V, E^2", (-1.0, 5.0)
                ),
                log_view(
                    "/plots/rate",
                    "log10 realized rate vs log10 alpha from the gains [1/s]",
                    (-3.0, 1.0),
                ),
                log_view(
                    "/plots/bad", "bad gains: log10 s^T M s [J] and log10 |q~| [m]", (-8.0, 2.0)
                ),
                name="rates and broken conditions",
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    origin="/plots/kalman", name="filterpy vs hmac_mini; the tracking term [N]"
                ),
                rrb.TimeSeriesView(
                    origin="/plots/linear/step", name="linear part: step response [mm]"
                ),
                rrb.TimeSeriesView(
                    origin="/plots/linear/free", name="linear part: |x(t)| and the certificate"
                ),
                rrb.TimeSeriesView(
                    origin="/plots/linear/frozen", name="frozen a^: flown vs predicted [mm]"
                ),
                name="Kalman filter and linear part",
            ),
        ),
        column_shares=[2, 3],
    )


def labelled_bars(
    origin: str, name: str, label_tables: list[str] | None = None, legend: bool = False
) -> rrb.Spatial2DView:
    """A bar chart with its categories named: the labelled bars that
    :func:`hmac_mini.views.log_bars` draws at <origin>/labelled (rerun's own bar chart has no
    category names), in a 2-D view that fits them. ``label_tables`` and ``legend`` are kept
    for callers of the former layout (a chart beside tables naming its bars): the names are
    now in the chart itself."""
    del label_tables, legend
    (x0, x1), (y0, y1) = BOUNDS
    return rrb.Spatial2DView(
        origin=f"{origin}/labelled",
        name=name,
        visual_bounds=rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1]),
    )


def chapter3() -> rrb.Container:
    # Time series here run on the "epoch" timeline (training curves); bar charts are static.
    return rrb.Vertical(
        rrb.Horizontal(
            rrb.TimeSeriesView(
                origin="/plots/synthetic", name="synthetic: discriminator accuracy per epoch"
            ),
            rrb.TimeSeriesView(
                origin="/plots/daiml", name="book data: DAIML loss and discriminator"
            ),
            rrb.TimeSeriesView(
                origin="/plots/learning",
                name="NF model: adapt-then-predict loss, training vs validation flights, per epoch",
            ),
        ),
        rrb.Horizontal(
            labelled_bars("/plots/probe", "condition read from the features: probe accuracy"),
            labelled_bars(
                "/plots/errors/train", "held-out RMSE vs true force, train conditions [mN]"
            ),
            labelled_bars("/plots/errors/wind3", "held-out RMSE vs true force, wind3 [mN]"),
        ),
        row_shares=[2, 3],
    )


CHAPTER4_LATENT_R2 = (
    "whole-flight R² of the true latent force: benign (orange) / crooked-plate (green)"
)
"""The name of chapter 4's representation view of the latent force (the chapter's figure
shows it)."""


def chapter4() -> rrb.Container:
    # Time series here run on the "ssml_step" timeline (SSML training); bar charts are static.
    # Paired bars (before/after, W = 0/schedule) stand side by side: orange first, green second.
    return rrb.Vertical(
        rrb.Horizontal(
            rrb.BarChartView(
                origin="/plots/residual/x",
                name=(
                    "residual x [N]: log10(1 + count) per bin, before (orange) / after (green) SSML"
                ),
                plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop),
            ),
            rrb.BarChartView(
                origin="/plots/residual/z",
                name=(
                    "residual z [N]: log10(1 + count) per bin, before (orange) / after (green) SSML"
                ),
                plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.LeftTop),
            ),
        ),
        rrb.Horizontal(
            rrb.TimeSeriesView(
                origin="/plots/ssml", name="SSML data loss per step: W = 0 vs schedule"
            ),
            labelled_bars(
                "/plots/forgetting",
                "windowed loss after training, by flight segment",
                ["/plots/forgetting/W0/labels", "/plots/forgetting/schedule/labels"],
                legend=True,
            ),
        ),
        rrb.Horizontal(
            labelled_bars(
                "/plots/errors/train", "held-out RMSE vs true force, train conditions [mN]"
            ),
            labelled_bars("/plots/errors/wind3", "held-out RMSE vs true force, wind3 [mN]"),
        ),
        rrb.Horizontal(
            labelled_bars(
                "/plots/representation/latent",
                CHAPTER4_LATENT_R2,
                [
                    "/plots/representation/latent/benign/labels",
                    "/plots/representation/latent/crooked_plate/labels",
                ],
                legend=True,
            ),
            labelled_bars(
                "/plots/representation/manageable",
                "whole-flight R² of the true manageable force: benign (orange) / crooked-plate "
                "(green)",
                [
                    "/plots/representation/manageable/benign/labels",
                    "/plots/representation/manageable/crooked_plate/labels",
                ],
                legend=True,
            ),
        ),
        row_shares=[2, 3, 3, 3],
    )


def demo(
    controllers: list[str], show_latent: bool = False, stepping_fans: bool = False
) -> rrb.Container:
    """A lecture demo (hmac_mini.demo): the room with every flight, then each flight's error,
    the force estimates against the true force, and a^ per adaptive controller."""
    legend = rrb.PlotLegend(corner=rrb.components.Corner2D.LeftTop)
    plots = [
        rrb.TimeSeriesView(
            origin="/plots/error", name="position error ||p - p_d|| [mm]", plot_legend=legend
        ),
        rrb.TimeSeriesView(
            origin="/plots/force", name="force x: true vs each Phi a^ [N]", plot_legend=legend
        ),
    ]
    if show_latent:
        plots += [
            rrb.TimeSeriesView(
                origin="/plots/latent", name="manageable f_m vs latent f_r [N]", plot_legend=legend
            ),
            rrb.TimeSeriesView(
                origin="/plots/latent_state",
                name="latent state: battery kappa, draft",
                plot_legend=legend,
            ),
        ]
        if stepping_fans:
            plots.insert(
                2,
                rrb.TimeSeriesView(
                    origin="/plots/fans",
                    name="the fans' speeds: the manageable wind steps [m/s]",
                    plot_legend=legend,
                ),
            )
    adaptive = [c for c in controllers if c in ("NF-C", "NF", "HMAC")]
    a_views = [
        rrb.TimeSeriesView(
            origin=f"/plots/a_hat/{c}",
            name=f"{c}: a^ over time",
            plot_legend=rrb.PlotLegend(visible=False),
        )
        for c in adaptive
    ]
    right = rrb.Vertical(*plots, *a_views)
    return rrb.Horizontal(
        world_view(f"{', '.join(controllers)} in the room"), right, column_shares=[2, 3]
    )
