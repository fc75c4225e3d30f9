"""Still figures of a saved recording, rendered by rerun's own viewer, headless; chapter pages.

A chapter calls :func:`figure` where its text makes a claim that a picture checks:

    views.figure(rec.path, view="position error [cm]", caption="...", alt="...")

The recording is opened in a headless rerun viewer (the ``rerun`` binary of rerun-sdk, drawing
on the CPU through Mesa's lavapipe Vulkan driver, Debian's ``mesa-vulkan-drivers``) and one view
of the chapter's own blueprint is captured as a PNG (:func:`render_view`); in a notebook (the
book) the image is shown inline with its caption and a link that opens the interactive viewer
at that recording (:func:`viewer_link`); run as a script, the chapter prints where the PNG went.
If the viewer cannot render here (no Vulkan driver), the first figure says so once and every
figure keeps its caption and viewer link.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import time
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path

from hmac_mini.parallel import release_idle_workers
from hmac_mini.views.captions import drawn_by, figure_html
from hmac_mini.views.headless_viewer import (
    NOTIFICATIONS_S,
    UI_ZOOM,
    StillsUnavailable,
    stop_viewer,
    viewer_client,
    viewer_started_at,
)
from hmac_mini.views.tables import in_notebook

DRAW_ATTEMPTS = 4  # tries at a still whose view shows nothing yet
BLANK_COLOURS = 8  # a screenshot with this few colours shows an empty view
LOAD_TIMEOUT_S = 30.0
_unavailable: str | None = None  # why stills cannot be rendered here, once found out


def _open(client, recording: Path):
    """Open ``recording`` alone in the viewer; returns its state once its views exist."""
    client.close("all")
    client.open(str(recording))
    deadline = time.monotonic() + LOAD_TIMEOUT_S
    while time.monotonic() < deadline:
        state = client.get_state()
        if state.views and state.active_recording and not state.loading:
            break
        time.sleep(0.1)
    else:
        raise StillsUnavailable(
            f"the viewer did not load {recording.name} within {LOAD_TIMEOUT_S:.0f} s"
        )
    # Recordings of one application share the viewer's active blueprint: drop the one an
    # earlier recording (or an earlier still's maximized view) left, and use this file's own.
    before = sorted(v.name for v in state.views)
    client.run_command("recording.reset_blueprint_to_default")
    settle = time.monotonic() + 1.0
    while time.monotonic() < settle:
        state = client.get_state()
        if state.views and sorted(v.name for v in state.views) != before:
            break
        time.sleep(0.1)
    return state


def _end_of_recording(client, state) -> None:
    """Put the time cursor at the end of the recording's current timeline, paused."""
    rec = next((r for r in state.recordings if r.store_id == state.active_recording), None)
    if rec is None:
        return
    timeline = next((t for t in rec.timelines if t.name == rec.current_timeline), None)
    if timeline is None or timeline.end is None:
        return
    if timeline.time_type == "duration":
        client.set_time(timeline.name, duration=timeline.end / 1e9, play_state="paused")
    elif timeline.time_type == "sequence":
        client.set_time(timeline.name, sequence=int(timeline.end), play_state="paused")


def _end_of_time(client, state, series) -> None:
    """Put the time cursor at the end of the timeline the view's series are on (a recording can
    hold several timelines, and the viewer's current one may not be theirs), else at the end of
    the recording's current timeline."""
    timed = [s for s in series if s.timeline and s.t_range]
    if not timed:
        _end_of_recording(client, state)
        return
    name, end = (
        timed[0].timeline,
        max(s.t_range[1] for s in timed if s.timeline == timed[0].timeline),
    )
    if timed[0].duration:
        client.set_time(name, duration=end, play_state="paused")
    else:
        client.set_time(name, sequence=int(end), play_state="paused")


def _maximize(client, view_id, blueprint: dict, hide_legend: bool) -> None:
    """Let the view fill the window (the recording's blueprint, with that view maximized and
    the time panel hidden): a still of one view at the size a page shows it. With
    ``hide_legend`` the plot's own legend (drawn over the data) is left out: the page shows
    it beside the picture instead."""
    blueprint = dict(blueprint)
    viewport = dict(blueprint.get("/viewport", {}).get("ViewportBlueprint", {}))
    viewport["maximized"] = str(view_id)
    blueprint["/viewport"] = {"ViewportBlueprint": viewport}
    time_panel = dict(blueprint.get("/time_panel", {}).get("TimePanelBlueprint", {}))
    time_panel["state"] = "Hidden"
    blueprint["/time_panel"] = {"TimePanelBlueprint": time_panel}
    if hide_legend:
        blueprint[f"/view/{view_id}/PlotLegend"] = {"PlotLegend": {"visible": False}}
    client.set_blueprint(blueprint, of="recording")


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:60] or "view"


@dataclass
class Still:
    """A rendered view: the PNG, what the view is (its class and origin) and what it draws."""

    png: Path
    view: str
    view_class: str
    origin: str
    legend: list[tuple[str, tuple[int, int, int]]] = field(default_factory=list)  # shown beside it
    series: list = field(default_factory=list)  # readback.Series under the view's origin
    bars: str | None = None  # the labelled bars' rows, "name: value" per line


def _overrides(blueprint: dict, view_id) -> dict[str, dict]:
    """The view's SeriesLines overrides (colours, visible columns), by entity path."""
    head = f"/view/{view_id}/ViewContents/overrides"
    found = {}
    for key, value in blueprint.items():
        if key.startswith(head + "/") and "SeriesLines" in value and "/visualizers/" in key:
            entity = key[len(head) :].split("/visualizers/")[0]
            found[entity] = value["SeriesLines"]
    return found


def _hex_rgb(text: str) -> tuple[int, int, int]:
    return tuple(int(text.lstrip("#")[i : i + 2], 16) for i in (0, 2, 4))


def legend_entries(series: list, overrides: dict[str, dict]) -> list[tuple[str, tuple]] | None:
    """(name, colour) of every line a time-series view draws, after the view's overrides; None
    when some line has no colour the recording or the blueprint gives (rerun then picks one,
    and only its own legend can say which)."""
    entries = []
    for s in series:
        override = overrides.get(s.entity, {})
        colors = [_hex_rgb(c) for c in override["colors"]] if "colors" in override else s.colors
        visible = override.get("visible_series", [True] * len(s.names))
        if len(colors) < len(s.names):
            return None
        entries += [(n, c) for n, c, v in zip(s.names, colors, visible) if v]
    return entries


def render_view(recording: str | Path, view: str, out_png: str | Path | None = None) -> Still:
    """Render the view named ``view`` of ``recording`` (a saved .rrd) as a PNG (:class:`Still`).

    A time-series view whose lines all have their colours is drawn without its legend, which
    :class:`Still` carries for the page to show beside the picture. Raises
    :class:`StillsUnavailable` when no headless viewer can run here, ``KeyError`` when the
    recording's blueprint has no view of that name (the message lists the names).

    The viewer's time cursor is put at the end of the view's timeline, and the view (named as
    in ``hmac_mini.views.blueprints``) is captured as a PNG next to the recording
    (``<folder>/figures/<recording>--<view>.png``). The viewer's interface is zoomed to
    :data:`UI_ZOOM`: the PNG is about twice as wide as a page column shows it, so its text is
    sharp and shown a little larger than rerun's own. A plot's legend is left out of the
    picture (it would cover the data) and shown beside it by the page (:mod:`.captions`), with
    the axis titles and the alt text computed from what the recording draws.
    """
    release_idle_workers()  # the viewer needs its memory while it draws, not idle workers
    from hmac_mini.views import readback

    recording = Path(recording)
    if not recording.is_file():
        raise FileNotFoundError(f"no recording at {recording}: save it (close the Recording) first")
    out_png = (
        Path(out_png)
        if out_png is not None
        else recording.parent / "figures" / f"{recording.stem}--{slug(view)}.png"
    )
    client = viewer_client()
    state = _open(client, recording)
    matches = [v for v in state.views if v.name == view]
    if not matches:
        names = ", ".join(repr(v.name) for v in sorted(state.views, key=lambda v: v.name))
        raise KeyError(f"{recording.name} has no view named {view!r}; its views: {names}")
    target = matches[0]
    blueprint = client.get_blueprint().blueprint
    still = Still(out_png, view, target.view_class, target.origin)
    if target.view_class == "TimeSeries":
        still.series = readback.series_under(recording, target.origin)
        still.legend = legend_entries(still.series, _overrides(blueprint, target.view_id)) or []
    elif target.origin.endswith("/labelled"):
        with contextlib.suppress(KeyError):
            still.bars = readback.read_text(recording, f"{target.origin}/summary")
    time.sleep(max(0.0, viewer_started_at() + NOTIFICATIONS_S - time.monotonic()))
    # Under load the viewer can still be settling the recording's own blueprint (or draw an
    # empty frame) when the first still of a recording is taken: a frame of a few colours is
    # taken again, after the layout and the time are set once more.
    for attempt in range(DRAW_ATTEMPTS):
        if attempt:  # the views may have been replaced meanwhile: find this one again
            time.sleep(1.0 + attempt)
            state = client.get_state()
            target = next((v for v in state.views if v.name == view), target)
            blueprint = client.get_blueprint().blueprint
        _maximize(client, target.view_id, blueprint, hide_legend=bool(still.legend))
        _end_of_time(client, state, still.series)
        client.take_screenshot(target.view_id)  # the first frame after a change can lag
        png = client.take_screenshot(target.view_id)
        if _colours(png) > BLANK_COLOURS:
            break
    out_png.parent.mkdir(parents=True, exist_ok=True)
    out_png.write_bytes(png)
    return still


def _colours(png: bytes) -> int:
    from PIL import Image

    with Image.open(io.BytesIO(png)) as image:
        return len(image.convert("RGB").reduce(4).getcolors(maxcolors=1 << 20) or [])


def render_still(recording: str | Path, view: str, out_png: str | Path | None = None) -> Path:
    """Render the view named ``view`` of ``recording`` as a PNG; returns its path
    (:func:`render_view`)."""
    return render_view(recording, view, out_png).png


def viewer_link(recording: str | Path, page_prefix: str = "../") -> str:
    """Relative link from a chapter page (``chapters/NN.html``) to the book's viewer page."""
    key = urllib.parse.quote(Path(recording).name)
    return f"{page_prefix}viewer.html?rrd={key}"


def _relative(path: Path) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    return str(path) if rel.startswith("..") else rel


def figure(
    recording: str | Path, view: str, caption: str, alt: str, world: str | None = None
) -> None:
    """Show one view of a chapter's recording as a still, with ``caption`` and a viewer link.

    ``alt`` says what the picture shows for a reader who cannot see it; the page adds what the
    recording draws there (curves and their spans, or each bar's name and value). ``world``
    names the world the figure's flights come from; the caption then says it, and the build's
    mode. The PNG is kept in ``<recording's folder>/figures/``. When stills cannot be rendered
    here, that is said once per process and the caption and link stay. Returns nothing (a
    notebook cell ending in a figure shows only the figure).
    """
    global _unavailable
    recording = Path(recording)
    still, note = None, ""
    if _unavailable is None:
        try:
            still = render_view(recording, view)
        except (StillsUnavailable, ConnectionError) as why:  # ConnectionError: the viewer died
            _unavailable = (
                str(why)
                if isinstance(why, StillsUnavailable)
                else f"rerun's viewer stopped answering ({why})"
            )
            stop_viewer()
            print(f"Figures are not rendered here: {why}. The book keeps the viewer links.")
    if still is None:
        note = f"(Figure not rendered in this build: {_unavailable}.)"
    if in_notebook():
        from IPython.display import HTML, display

        png = still.png.read_bytes() if still else None
        display(
            HTML(
                figure_html(
                    png,
                    view,
                    caption,
                    alt,
                    viewer_link(recording),
                    note,
                    still=still,
                    world=world,
                    ui_zoom=UI_ZOOM,
                )
            )
        )
    elif still is not None:
        print(f"Figure saved: {_relative(still.png)} ({caption} {drawn_by(world)})")


def render_no_stills(reason: str) -> None:
    """From now on, in this process, :func:`figure` keeps every caption and viewer link but
    renders no still (for runs that check a chapter's numbers, not its pictures), saying
    ``reason`` once."""
    global _unavailable
    _unavailable = reason
    stop_viewer()


def allow_stills() -> None:
    """Undo :func:`render_no_stills`: the next figure tries the viewer again."""
    global _unavailable
    _unavailable = None


def renderer_problem() -> str | None:
    """None if headless stills work here, else why not (used by book/build.py to say it once)."""
    try:
        viewer_client()
    except StillsUnavailable as why:
        return str(why)
    finally:
        stop_viewer()
    return None
