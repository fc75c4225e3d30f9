"""The picture layer: recordings written where they are told, series on any timeline,
labelled bar charts and paths from arrays, each read back from the saved file."""

from __future__ import annotations

import numpy as np
import pytest

from hmac_mini import views


def test_recording_goes_to_the_folder_it_is_given(tmp_path):
    folder = tmp_path / "new" / "folder"
    with views.open_recording("probe", folder) as rec:
        pass
    assert rec.path == folder / "probe.rrd" and rec.path.stat().st_size > 0
    (tmp_path / "a_file").write_text("")
    with pytest.raises(NotADirectoryError, match="is a file, not a folder"):
        views.open_recording("probe", tmp_path / "a_file")
    with pytest.raises(ValueError, match="plain file stem"):
        views.open_recording("../escape", tmp_path)


def test_series_on_a_time_and_on_a_sequence_timeline(tmp_path):
    t = np.linspace(0.0, 2.0, 21)
    with views.open_recording("series", tmp_path) as rec:
        views.log_series(rec, "flight/x", t, np.sin(t), names=["x"])
        views.log_sequence(rec, "training/loss", [3.0, 2.0, 1.5], "epoch", names=["loss"])
        views.log_sequence(rec, "per_seed/mse", [0.2, 0.1], "seed", steps=[4, 7])
        with pytest.raises(ValueError, match="integers"):
            views.log_sequence(rec, "bad", [1.0, 2.0], "seed", steps=[0.5, 1.0])
    times, x = views.read_scalars(rec.path, "/plots/flight/x")
    np.testing.assert_allclose(times, t, atol=1e-9)
    np.testing.assert_allclose(x[:, 0], np.sin(t))
    epochs, loss = views.read_scalars(rec.path, "/plots/training/loss", timeline="epoch")
    assert epochs.tolist() == [0, 1, 2] and loss[:, 0].tolist() == [3.0, 2.0, 1.5]
    seeds, mse = views.read_scalars(rec.path, "/plots/per_seed/mse", timeline="seed")
    assert seeds.tolist() == [4, 7] and mse[:, 0].tolist() == [0.2, 0.1]
    with pytest.raises(
        KeyError, match="on the timeline 'sim_time'.*it is on the timeline\\(s\\) epoch"
    ):
        views.read_scalars(rec.path, "/plots/training/loss")


def test_bar_chart_with_category_labels(tmp_path):
    with views.open_recording("bars", tmp_path) as rec:
        views.log_bars(rec, "errors", [12.5, 3.25], labels=["PID", "HMAC"])
        views.log_bars(
            rec, "histogram", [1.0, 2.0, 0.5], abscissa=[-1.0, 0.0, 1.0], widths=[1.0, 1.0, 1.0]
        )
        with pytest.raises(ValueError, match="one label per bar"):
            views.log_bars(rec, "bad", [1.0, 2.0], labels=["only one"])
    paths = views.entity_paths(rec.path)
    assert {"/plots/errors", "/plots/errors/labels", "/plots/histogram"} <= paths
    assert "/plots/histogram/labels" not in paths
    table = views.read_text(rec.path, "/plots/errors/labels").splitlines()
    assert table[2:] == ["| 0 | PID | 12.5 |", "| 1 | HMAC | 3.25 |"]


def test_path_from_an_array(tmp_path):
    with views.open_recording("paths", tmp_path) as rec:
        views.log_path(
            rec,
            "magnified",
            np.column_stack([np.linspace(0, 1, 5), np.zeros(5)]),
            group="magnified_50x",
        )
        with pytest.raises(ValueError, match=r"\(N, 2\)"):
            views.log_path(rec, "bad", np.zeros(5))
    assert "/world/magnified_50x/magnified/path" in views.entity_paths(rec.path)


def _views_of(layout):
    """Every view in a blueprint layout (containers walked depth first)."""
    if hasattr(layout, "class_identifier"):
        return [layout]
    return [v for part in layout.contents for v in _views_of(part)]


def test_bars_are_centred_on_the_number_their_table_gives_them(tmp_path):
    from rerun.chunk import RrdReader

    with views.open_recording("centred", tmp_path) as rec:
        views.log_bars(rec, "errors", [12.5, 3.25, 7.0], labels=["PID", "NF", "HMAC"])
    batch = next(
        c for c in RrdReader(str(rec.path)).stream() if c.entity_path == "/plots/errors"
    ).to_record_batch()
    left = np.array(
        batch.column("BarChart:abscissa").to_pylist()[0][0]["buffer"]
    )  # a tensor: shape, buffer
    width = np.array(batch.column("BarChart:widths").to_pylist()[0])
    np.testing.assert_allclose(left + width / 2, [0.0, 1.0, 2.0], atol=1e-6)  # widths are float32


def test_chapter_layouts_show_what_the_chapters_now_write():
    from hmac_mini.views import blueprints, study_blueprints

    # Chapter 3: the learning curves, and every categorical bar chart drawn with its names.
    ch3 = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter3())}
    assert ("TimeSeries", "/plots/learning") in ch3
    for bars in ("/plots/probe", "/plots/errors/train", "/plots/errors/wind3"):
        assert ("2D", f"{bars}/labelled") in ch3
    # Chapter 4: the paired bars in one named chart each; the histograms stay rerun bar charts.
    ch4 = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter4())}
    for chart in (
        "/plots/forgetting",
        "/plots/errors/train",
        "/plots/errors/wind3",
        "/plots/representation/latent",
        "/plots/representation/manageable",
    ):
        assert ("2D", f"{chart}/labelled") in ch4
    assert ("BarChart", "/plots/residual/x") in ch4
    # Chapter 5: the force in two views over the same entities (x, then z).
    ch5 = [v for v in _views_of(blueprints.chapter5()) if v.origin == "/plots/force"]
    assert len(ch5) == 2
    # No categorical chart is left as a bare rerun bar chart (its x axis counts 0, 1, 2, ...).
    for layout in (
        blueprints.chapter3(),
        blueprints.chapter5_headroom(),
        study_blueprints.chapter7(),
        study_blueprints.training_seeds(["benign"]),
        study_blueprints.regime_map({"size": [1.0]}, learned=True),
    ):
        assert not [v.origin for v in _views_of(layout) if v.class_identifier == "BarChart"]


def test_legend_room_keeps_the_data_below_the_legend():
    from hmac_mini.views.study_blueprints import legend_room

    lo, hi = legend_room([np.array([1.0, 2.0]), np.array([3.0])], legend_rows=8)
    data_top = (3.0 - lo) / (hi - lo)  # where the highest value sits, as a share of the height
    assert lo < 1.0 and data_top <= 1 - 0.06 * 9 + 1e-9


def test_second_world_and_headroom_layouts_show_what_chapters_2_and_5_write():
    from hmac_mini.views import blueprints

    worlds = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter2_worlds())}
    assert worlds == {("TimeSeries", "/plots/worlds/x"), ("TimeSeries", "/plots/worlds/z")}
    head = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter5_headroom())}
    assert ("2D", "/plots/headroom/labelled") in head and ("TimeSeries", "/plots/error") in head


def test_training_seed_layout_shows_what_chapter_7_writes():
    from hmac_mini.views import study_blueprints

    views = _views_of(study_blueprints.training_seeds(["benign", "crooked-plate"]))
    shown = {(v.class_identifier, v.origin) for v in views}
    for w in ("benign", "crooked-plate"):
        for other in ("NF", "NF5"):
            assert ("2D", f"/plots/seeds/{w}/HMAC_{other}/labelled") in shown
    assert study_blueprints.training_seeds_view("crooked-plate", "NF") in {
        str(v.name) for v in views
    }


def _labels(path, entity):
    from rerun.chunk import RrdReader

    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            return [str(x) for x in batch.column("Points2D:labels").to_pylist()[-1]]
    raise KeyError(entity)


def test_labelled_bars_name_every_bar_in_the_picture_in_the_order_of_their_places(tmp_path):
    with views.open_recording("named", tmp_path) as rec:
        # Two groups placed side by side by the caller: one chart, bars ordered by position.
        views.log_bars(
            rec,
            "headroom/figure8",
            [0.9, 1.1],
            labels=["benign", "crooked"],
            abscissa=[-0.4, 0.6],
            widths=[0.4, 0.4],
        )
        views.log_bars(
            rec,
            "headroom/wave",
            [0.95, -0.5],
            labels=["benign", "crooked"],
            abscissa=[0.0, 1.0],
            widths=[0.4, 0.4],
            value_format="{:+.2f}",
        )
        views.log_bars(rec, "alone", [3.0], labels=["only bar"])
    names = _labels(rec.path, "/plots/headroom/labelled/names")
    assert names == ["benign: 0.9", "benign: +0.95", "crooked: 1.1", "crooked: -0.50"]
    assert views.read_text(rec.path, "/plots/headroom/labelled/summary").splitlines() == names
    assert _labels(rec.path, "/plots/alone/labelled/names") == ["only bar: 3"]
    ticks = [float(t) for t in _labels(rec.path, "/plots/headroom/labelled/axis/ticks")]
    assert min(ticks) <= -0.5 and max(ticks) >= 1.0 and 0.0 in ticks  # the axis covers every bar


def test_series_get_names_and_colours_distinct_within_a_plot(tmp_path):
    from hmac_mini.views import palette, readback

    t = np.linspace(0.0, 1.0, 11)
    with views.open_recording("colours", tmp_path) as rec:
        views.log_series(rec, "synthetic/alpha_0", t, t, names=["h accuracy, alpha=0"])
        views.log_series(rec, "synthetic/alpha_0.1", t, t, names=["h accuracy, alpha=0.1"])
        views.log_series(rec, "synthetic/chance", t, t)
        views.log_series(rec, "error/NF-ideal", t, t, names=["NF-ideal |p - p_d| [mm]"])
        views.log_series(rec, "error/HMAC", t, np.column_stack([t, t]))
    synthetic = readback.series_under(rec.path, "/plots/synthetic")
    colours = [c for s in synthetic for c in s.colors]
    assert len(colours) == 3 and len(set(colours)) == 3
    assert [n for s in synthetic for n in s.names] == [
        "h accuracy, alpha=0",
        "h accuracy, alpha=0.1",
        "chance",
    ]
    errors = {s.entity: s for s in readback.series_under(rec.path, "/plots/error")}
    assert errors["/plots/error/NF-ideal"].colors == [palette.CONTROLLERS["NF"]]
    hmac = errors["/plots/error/HMAC"]
    assert hmac.colors[0] == palette.CONTROLLERS["HMAC"] and len(set(hmac.colors)) == 2
    assert hmac.names == ["HMAC [0]", "HMAC [1]"] and hmac.t_range == (0.0, 1.0)


def test_the_palette_keeps_controllers_apart():
    from hmac_mini.views import palette

    colours = list(palette.CONTROLLERS.values()) + list(palette.SERIES) + [palette.TRUE_FORCE]
    for i, a in enumerate(colours):
        for b in colours[i + 1 :]:
            assert sum(abs(x - y) for x, y in zip(a, b)) > 60, (a, b)
    assert palette.controller_color("NF5-ideal |p - p_d| [mm]") == palette.CONTROLLERS["NF5"]
    assert palette.controller_color("HMAC, streaming") == palette.CONTROLLERS["HMAC"]
    assert palette.controller_color("chance") is None


def test_a_line_keeps_its_colour_in_every_view_of_the_recording(tmp_path):
    from hmac_mini.views import readback

    t = np.linspace(0.0, 1.0, 5)
    with views.open_recording("same", tmp_path) as rec:
        views.log_series(
            rec, "a_m/book_gains", t, np.column_stack([t, t]), names=["a_m,x1", "a_m,x2"]
        )
        views.log_series(
            rec,
            "a_m/equal_gains",
            t,
            np.column_stack([t, t]),
            names=["a_m,x1 (equal gains)", "a_m,x2 (equal gains)"],
        )
    book, equal = readback.series_under(rec.path, "/plots/a_m")
    assert book.colors == equal.colors and len(set(book.colors)) == 2


def test_bars_set_side_by_side_share_one_line_of_names(tmp_path):
    from rerun.chunk import RrdReader

    with views.open_recording("pairs", tmp_path) as rec:
        for side, world in enumerate(("benign", "crooked")):
            views.log_bars(
                rec,
                f"r2/{world}",
                [0.5, -0.1, 0.2],
                labels=[f"{world}: set {k}" for k in range(3)],
                abscissa=np.arange(3) - 0.4 + 0.4 * side,
                widths=np.full(3, 0.4),
            )
    chunk = next(
        c for c in RrdReader(str(rec.path)).stream() if c.entity_path == "/plots/r2/labelled/names"
    )
    anchors = np.array(chunk.to_record_batch().column("Points2D:positions").to_pylist()[-1])
    assert _labels(rec.path, "/plots/r2/labelled/names")[:2] == [
        "benign: set 0: 0.5",
        "crooked: set 0: 0.5",
    ]
    rows = np.round(anchors[:, 1], 6)
    assert len(set(rows)) == 3 and rows[0] == rows[1] and anchors[0, 0] < anchors[1, 0]
    assert "-0" not in _labels(rec.path, "/plots/r2/labelled/axis/ticks")
