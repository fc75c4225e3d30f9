"""Each chapter's rerun layout (blueprint), kept here and out of the chapters' way."""

from __future__ import annotations

import rerun.blueprint as rrb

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
