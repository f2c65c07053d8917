"""Read a Rerun recording back with Rerun's own reader (``rerun.chunk.RrdReader``).

:func:`read_recording` flattens every chunk of the recording store into rows per entity, so a
test can compare what was logged with what was published: ``rows[entity]`` is a list of
``(ros_time_ns or None for static, {component: value})`` in file order, sorted by time.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from dataclasses import dataclass, field

TIMELINE = "ros_time"


@dataclass
class Recording:
    rows: dict = field(default_factory=lambda: defaultdict(list))
    static: dict = field(default_factory=lambda: defaultdict(dict))
    timeline_type: str = ""
    application_id: str = ""
    blueprints: int = 0
    has_footer: bool = False

    def series(self, entity: str, component: str):
        """``(times_ns, values)`` of one component, sorted by time."""
        pairs = sorted(
            (t, comps[component]) for t, comps in self.rows[entity] if component in comps
        )
        return [t for t, _ in pairs], [v for _, v in pairs]


def read_recording(path) -> Recording:
    import pyarrow as pa
    import rerun as rr

    with warnings.catch_warnings():
        # files written by a receiving `rerun --save` have no footer: read them anyway
        warnings.filterwarnings("ignore", message="RRD file has no footer")
        reader = rr.chunk.RrdReader(path)
    recordings = reader.recordings()
    assert len(recordings) == 1, f"expected one recording in {path}, got {recordings}"
    out = Recording(
        application_id=recordings[0].application_id, blueprints=len(reader.blueprints())
    )
    try:
        reader.store(store=recordings[0])  # needs the footer/manifest: a complete file
        out.has_footer = True
    except Exception:
        out.has_footer = False
    for chunk in reader.stream(store=recordings[0]):
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        names = batch.schema.names
        components = [
            n
            for n in names
            if batch.schema.field(n).metadata
            and batch.schema.field(n).metadata.get(b"rerun:kind") == b"data"
        ]
        data = {n: batch.column(n).to_pylist() for n in components}
        if chunk.is_static:
            for n in components:
                out.static[entity][n] = data[n][-1]
            continue
        if TIMELINE not in names:
            continue
        column = batch.column(TIMELINE)
        out.timeline_type = str(column.type)
        times = column.cast(pa.int64()).to_pylist()
        for row, t in enumerate(times):
            out.rows[entity].append(
                (t, {n: data[n][row] for n in components if data[n][row] is not None})
            )
    for entity in out.rows:
        out.rows[entity].sort(key=lambda item: item[0])
    return out
