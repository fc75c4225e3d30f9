"""Reading a saved recording back, to check what a chapter claims it drew.

rerun 0.41 reads ``.rrd`` files with :class:`rerun.chunk.RrdReader`; each chunk belongs
to one entity (its path has a leading slash) and one entity's rows may be split over
several chunks, so values are concatenated and sorted by time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rerun.chunk import RrdReader


def entity_paths(path: str | Path) -> set[str]:
    """All entity paths in the recording (with leading slash), static or not."""
    return {chunk.entity_path for chunk in RrdReader(str(path)).stream()}


def read_scalars(path: str | Path, entity: str, timeline: str = "sim_time") -> tuple[np.ndarray, np.ndarray]:
    """(times [s], values (N, k)) of the Scalars logged on ``entity`` (e.g. '/plots/error')."""
    if not entity.startswith("/"):
        entity = "/" + entity
    times, values, other_timelines = [], [], set()
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "Scalars:scalars" not in batch.schema.names:
            continue
        if timeline not in batch.schema.names:
            other_timelines |= {n for n in batch.schema.names if ":" not in n and not n.startswith("rerun.")}
            continue
        t = np.asarray(batch.column(timeline).to_numpy(zero_copy_only=False))
        times.append(t.astype("timedelta64[ns]").astype(np.int64) / 1e9 if t.dtype.kind == "m" else t.astype(float))
        values.extend(batch.column("Scalars:scalars").to_pylist())
    if not times:
        hint = f"; it is on the timeline(s) {', '.join(sorted(other_timelines))}" if other_timelines else ""
        raise KeyError(f"no scalar series at {entity!r} on the timeline {timeline!r} in {path}{hint}")
    t = np.concatenate(times)
    v = np.array([np.atleast_1d(x) for x in values], dtype=float)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def read_text(path: str | Path, entity: str) -> str:
    """The text of the TextDocument logged on ``entity`` (e.g. a bar chart's '/plots/probe/labels')."""
    if not entity.startswith("/"):
        entity = "/" + entity
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if "TextDocument:text" in batch.schema.names:
            return str(batch.column("TextDocument:text").to_pylist()[-1][0])
    raise KeyError(f"no text document at {entity!r} in {path}")
