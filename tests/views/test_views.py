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
    with pytest.raises(KeyError, match="on the timeline 'sim_time'.*it is on the timeline\\(s\\) epoch"):
        views.read_scalars(rec.path, "/plots/training/loss")


def test_bar_chart_with_category_labels(tmp_path):
    with views.open_recording("bars", tmp_path) as rec:
        views.log_bars(rec, "errors", [12.5, 3.25], labels=["PID", "HMAC"])
        views.log_bars(rec, "histogram", [1.0, 2.0, 0.5], abscissa=[-1.0, 0.0, 1.0], widths=[1.0, 1.0, 1.0])
        with pytest.raises(ValueError, match="one label per bar"):
            views.log_bars(rec, "bad", [1.0, 2.0], labels=["only one"])
    paths = views.entity_paths(rec.path)
    assert {"/plots/errors", "/plots/errors/labels", "/plots/histogram"} <= paths
    assert "/plots/histogram/labels" not in paths
    table = views.read_text(rec.path, "/plots/errors/labels").splitlines()
    assert table[2:] == ["| 0 | PID | 12.5 |", "| 1 | HMAC | 3.25 |"]


def test_path_from_an_array(tmp_path):
    with views.open_recording("paths", tmp_path) as rec:
        views.log_path(rec, "magnified", np.column_stack([np.linspace(0, 1, 5), np.zeros(5)]), group="magnified_50x")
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
    batch = next(c for c in RrdReader(str(rec.path)).stream() if c.entity_path == "/plots/errors").to_record_batch()
    left = np.array(batch.column("BarChart:abscissa").to_pylist()[0][0]["buffer"])  # a tensor: shape, buffer
    width = np.array(batch.column("BarChart:widths").to_pylist()[0])
    np.testing.assert_allclose(left + width / 2, [0.0, 1.0, 2.0], atol=1e-6)  # widths are float32


def test_chapter_layouts_show_what_the_chapters_now_write():
    from hmac_mini.views import blueprints

    # Chapter 3: the learning curves, and a table beside every labelled bar chart.
    ch3 = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter3())}
    assert ("TimeSeries", "/plots/learning") in ch3
    for bars in ("/plots/probe", "/plots/errors/train", "/plots/errors/wind3"):
        assert ("BarChart", bars) in ch3 and ("TextDocument", f"{bars}/labels") in ch3
    # Chapter 4: both tables of the paired forgetting bars, and of the labelled error bars.
    ch4 = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter4())}
    for table in ("/plots/forgetting/W0/labels", "/plots/forgetting/schedule/labels",
                  "/plots/errors/train/labels", "/plots/errors/wind3/labels",
                  "/plots/representation/latent/benign/labels",
                  "/plots/representation/latent/crooked_plate/labels",
                  "/plots/representation/manageable/benign/labels",
                  "/plots/representation/manageable/crooked_plate/labels"):
        assert ("TextDocument", table) in ch4
    assert ("BarChart", "/plots/representation/latent") in ch4
    # Chapter 5: the force in two views over the same entities (x, then z).
    ch5 = [v for v in _views_of(blueprints.chapter5()) if v.origin == "/plots/force"]
    assert len(ch5) == 2


def test_legend_room_keeps_the_data_below_the_legend():
    from hmac_mini.views.blueprints import legend_room

    lo, hi = legend_room([np.array([1.0, 2.0]), np.array([3.0])], legend_rows=8)
    data_top = (3.0 - lo) / (hi - lo)  # where the highest value sits, as a share of the height
    assert lo < 1.0 and data_top <= 1 - 0.06 * 9 + 1e-9


def test_second_world_and_headroom_layouts_show_what_chapters_2_and_5_write():
    from hmac_mini.views import blueprints

    worlds = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter2_worlds())}
    assert worlds == {("TimeSeries", "/plots/worlds/x"), ("TimeSeries", "/plots/worlds/z")}
    head = {(v.class_identifier, v.origin) for v in _views_of(blueprints.chapter5_headroom())}
    assert ("BarChart", "/plots/headroom") in head and ("TimeSeries", "/plots/error") in head
    for table in ("/plots/headroom/figure8/labels", "/plots/headroom/wave/labels"):
        assert ("TextDocument", table) in head


def test_training_seed_layout_shows_what_chapter_7_writes():
    from hmac_mini.views import blueprints

    views = _views_of(blueprints.training_seeds(["benign", "crooked-plate"]))
    shown = {(v.class_identifier, v.origin) for v in views}
    for w in ("benign", "crooked-plate"):
        for other in ("NF", "NF5"):
            assert ("BarChart", f"/plots/seeds/{w}/HMAC_{other}") in shown
            assert ("TextDocument", f"/plots/seeds/{w}/HMAC_{other}/labels") in shown
    assert blueprints.training_seeds_view("crooked-plate", "NF") in {str(v.name) for v in views}
