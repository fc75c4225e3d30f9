"""Series and bar charts at ``/plots/...`` in a :class:`~hmac_mini.views.recording.Recording`.

A series is logged in bulk with ``send_columns`` (thousands of rows in milliseconds) on one
timeline: the simulation time ``sim_time`` (seconds) for anything that happens during a
flight, or a sequence timeline named for what it counts (``epoch``, ``ssml_step``,
``seed``, ...) for training curves, per-seed results and sweeps. rerun's bar chart has no
category labels, so :func:`log_bars` also writes the labels, with the values, as a small
markdown table beside the chart.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

SIM_TIME = "sim_time"
"""The timeline of everything that happens during a flight [s]."""


def _columns(values) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    return values[:, None] if values.ndim == 1 else values


def _style(rec, path: str, names, colors) -> None:
    style = {}
    if names is not None:
        style["names"] = list(names)
    if colors is not None:
        style["colors"] = list(colors)
    if style:
        rec.stream.log(path, rr.SeriesLines(**style), static=True)


def log_series(rec, entity: str, t: np.ndarray, values: np.ndarray, names=None, colors=None,
               timeline: str = SIM_TIME) -> None:
    """A series (N,) or (N, k) at /plots/<entity> against times ``t`` [s] on a duration timeline
    (default ``sim_time``), with optional line names and colours."""
    path = f"plots/{entity}"
    rec.stream.send_columns(path, indexes=[rr.TimeColumn(timeline, duration=np.asarray(t, dtype=float))],
                            columns=rr.Scalars.columns(scalars=_columns(values)))
    _style(rec, path, names, colors)


def log_sequence(rec, entity: str, values: np.ndarray, timeline: str, steps=None, names=None,
                 colors=None) -> None:
    """A series (N,) or (N, k) at /plots/<entity> on the sequence timeline ``timeline`` (named for
    what it counts: "epoch", "ssml_step", "seed"), at ``steps`` (integers; default 0 .. N-1)."""
    values = _columns(values)
    steps = np.arange(len(values)) if steps is None else np.asarray(steps)
    if steps.shape != (len(values),) or not np.array_equal(steps, np.round(steps)):
        raise ValueError(f"a sequence timeline counts in integers, one per row; got steps {steps!r}")
    path = f"plots/{entity}"
    rec.stream.send_columns(path, indexes=[rr.TimeColumn(timeline, sequence=steps.astype(np.int64))],
                            columns=rr.Scalars.columns(scalars=values))
    _style(rec, path, names, colors)


def log_bars(rec, entity: str, values, labels=None, abscissa=None, widths=None, color=None,
             value_format: str = "{:.4g}") -> None:
    """A static bar chart at /plots/<entity>, one bar per value; with ``labels`` (one per bar)
    also a markdown table bar | label | value at /plots/<entity>/labels.

    ``abscissa`` and ``widths`` place the bars: rerun draws bar i from abscissa[i] to
    abscissa[i] + widths[i] (e.g. a histogram's left bin edges and bin widths). By default bar
    i is centred on x = i, the number the labels table gives it.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 1:
        raise ValueError(f"a bar chart takes one value per bar, got shape {values.shape}")
    if abscissa is None:
        abscissa = np.arange(len(values)) - 0.4
        widths = np.full(len(values), 0.8) if widths is None else widths
    options = {"abscissa": np.asarray(abscissa, dtype=float)}
    if widths is not None:
        options["widths"] = np.asarray(widths, dtype=float)
    if color is not None:
        options["color"] = color
    rec.stream.log(f"plots/{entity}", rr.BarChart(values, **options), static=True)
    if labels is not None:
        labels = [str(label) for label in labels]
        if len(labels) != len(values):
            raise ValueError(f"{len(labels)} labels for {len(values)} bars at {entity!r}; give one label per bar")
        rows = [f"| {i} | {label} | {value_format.format(v)} |" for i, (label, v) in enumerate(zip(labels, values))]
        table = "\n".join(["| bar | label | value |", "|---|---|---|", *rows])
        rec.stream.log(f"plots/{entity}/labels", rr.TextDocument(table, media_type=rr.MediaType.MARKDOWN),
                       static=True)
