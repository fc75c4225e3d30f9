"""hmac_mini.views.stills (rerun's own headless stills) and hmac_mini.views.tables."""

from __future__ import annotations

import io

import numpy as np
import pytest
import rerun.blueprint as rrb

from hmac_mini.views import blueprints, captions, headless_viewer, stills, tables
from hmac_mini.views.recording import Recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A small recording with a blueprint of two named views."""
    out = tmp_path_factory.mktemp("stills")
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("HMAC_VIEWER", raising=False)
        with Recording("stills_check", out) as rec:
            from hmac_mini import views

            t = np.linspace(0, 5, 500)
            views.log_series(
                rec,
                "wave",
                t,
                np.column_stack([np.sin(3 * t), np.cos(2 * t)]),
                names=["sin", "cos"],
            )
            views.log_series(rec, "ramp", t, t, names=["ramp"])
            views.log_bars(rec, "worlds", [0.5, 1.5], labels=["benign", "crooked-plate"])
            rec.blueprint(
                rrb.Horizontal(
                    rrb.TimeSeriesView(origin="/plots/wave", name="two waves"),
                    rrb.TimeSeriesView(origin="/plots/ramp", name="a ramp"),
                    blueprints.labelled_bars("/plots/worlds", "per world"),
                )
            )
    return rec.path


def test_a_view_of_a_recording_becomes_a_png_with_its_curves(recording, tmp_path):
    from PIL import Image

    png = stills.render_still(recording, "two waves", tmp_path / "waves.png")
    image = Image.open(io.BytesIO(png.read_bytes())).convert("RGB")
    # The view maximized, at twice the width a page column (about 660 px) shows it: sharp text
    # at about 1.2 times rerun's own size (560 points of interface in 660 px).
    assert image.width >= 1000 and image.height >= 500
    assert 1.5 <= headless_viewer.UI_ZOOM and image.width / headless_viewer.UI_ZOOM <= 660
    # Drawn curves: many distinct colours, and more in the wave view than in the ramp's.
    ramp = Image.open(stills.render_still(recording, "a ramp", tmp_path / "ramp.png")).convert(
        "RGB"
    )
    assert len(image.reduce(2).getcolors(maxcolors=1 << 24)) > 50
    assert image.tobytes() != ramp.resize(image.size).tobytes()


def test_an_unknown_view_is_refused_with_the_names(recording):
    with pytest.raises(KeyError, match="'a ramp', 'per world', 'two waves'"):
        stills.render_still(recording, "no such view")


def test_figure_outside_a_notebook_says_where_the_png_went(recording, capsys):
    png = recording.parent / "figures" / f"{recording.stem}--a-ramp.png"
    png.unlink(missing_ok=True)
    assert stills.figure(recording, view="a ramp", caption="A ramp.", alt="a rising line") is None
    assert png.is_file() and png.stat().st_size > 1000
    assert "Figure saved:" in capsys.readouterr().out


def test_a_still_leaves_its_legend_to_the_page_and_says_what_it_draws(recording, tmp_path):
    still = stills.render_view(recording, "two waves", tmp_path / "w.png")
    assert still.view_class == "TimeSeries" and still.origin == "/plots/wave"
    assert [n for n, _ in still.legend] == ["sin", "cos"] and len({c for _, c in still.legend}) == 2
    html = captions.figure_html(
        still.png.read_bytes(),
        "two waves",
        "Waves.",
        "two curves",
        "link",
        still=still,
        world="benign",
    )
    assert (
        'class="hmac-legend"' in html and html.count("hmac-swatch") == 2
    )  # beside, not over the data
    assert '<div class="hmac-xtitle">time t [s]</div>' in html and "hmac-ytitle" in html
    assert "2 curves against time t [s]: sin, cos; x from 0 to 5" in html  # the alt text, computed
    assert "Drawn from the benign world, " in html
    bars = stills.render_view(recording, "per world", tmp_path / "b.png")
    assert bars.bars == "benign: 0.5\ncrooked-plate: 1.5"
    html = captions.figure_html(
        bars.png.read_bytes(), "per world", "Bars.", "two bars", "link", still=bars
    )
    assert "2 bars, each named in the picture: benign: 0.5; crooked-plate: 1.5." in html
    assert 'data-bars="named"' in html


def test_figure_html_has_image_caption_alt_and_viewer_link():
    html = stills.figure_html(
        b"\x89PNG", "view", "Caption <b>.", "alt text", "../viewer.html?rrd=x.rrd"
    )
    assert 'src="data:image/png;base64,' in html and 'alt="alt text"' in html
    assert "Caption &lt;b&gt;." in html and 'href="../viewer.html?rrd=x.rrd"' in html
    assert ("Drawn from quick mode." in html) == (captions.mode() == "quick mode")
    missing = stills.figure_html(None, "view", "Caption.", "alt", "link", note="not rendered here")
    assert "<img" not in missing and "not rendered here" in missing and 'href="link"' in missing


def test_markdown_tables_become_table_blocks():
    blocks = tables.markdown_blocks(
        "Intro\n| a | b |\n|---|:-:|\n| 1 | 2 |\n| 3 | 4 |\nAfter\n| x |"
    )
    assert blocks == [
        ("markdown", "Intro"),
        ("table", (["a", "b"], [["1", "2"], ["3", "4"]])),
        ("markdown", "After\n| x |"),
    ]


def test_headings_in_shown_markdown_become_bold_lines():
    text = "# RMSE [mm], mean\nrow # not a heading\n## Sub ##\n   ### indented"
    assert (
        tables.demote_headings(text)
        == "**RMSE [mm], mean**\nrow # not a heading\n**Sub**\n**indented**"
    )


def test_show_table_as_text_outside_a_notebook(capsys):
    tables.show_table([["NF", 1.23456], ["HMAC", 10.0]], ["controller", "MSE"], floatfmt=".2f")
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["controller", "MSE"] and out[2].split() == ["NF", "1.23"]
    with pytest.raises(ValueError, match="one value per header"):
        tables.show_table([[1]], ["a", "b"])
    assert "<td>&lt;x&gt;</td>" in tables.table_html([["<x>"]], ["h"])


def test_without_a_renderer_the_figure_says_so_once_and_keeps_going(recording, monkeypatch, capsys):
    from pathlib import Path

    headless_viewer.stop_viewer()
    monkeypatch.setattr(headless_viewer, "rerun_executable", lambda: Path("/bin/false"))
    monkeypatch.setattr(stills, "_unavailable", None)
    assert stills.renderer_problem() is not None
    stills.figure(recording, view="a ramp", caption="A ramp.", alt="a rising line")
    stills.figure(recording, view="two waves", caption="Waves.", alt="two waves")
    out = capsys.readouterr().out
    assert out.count("Figures are not rendered here") == 1 and "Figure saved" not in out
