"""Reading a Rerun recording back with Rerun's own reader (`rerun.chunk.RrdReader`), for the tests: how many rows
each entity holds of each archetype, and every column's values, of the recording's store (not the blueprint's)."""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

RERUN = Path(sys.executable).parent / "rerun"


def _chunks(rrd: Path):
    """The chunks of the file's (first) recording store, the blueprint's apart."""
    import rerun.chunk as rc

    return rc.RrdReader(str(rrd)).stream()


def rows_by_archetype(rrd: Path) -> dict[tuple[str, str], int]:
    """``{(entity path, archetype): rows}`` of the file's recording."""
    rows: dict[tuple[str, str], int] = defaultdict(int)
    for chunk in _chunks(rrd):
        for a in {n.split(":")[0] for n in chunk.to_record_batch().schema.names if ":" in n}:
            rows[chunk.entity_path, a] += chunk.num_rows
    return dict(rows)


def entities(rows: dict[tuple[str, str], int]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = defaultdict(set)
    for path, a in rows:
        out[path].add(a)
    return out


def values(rrd: Path) -> dict[str, dict[str, list]]:
    """Every entity's columns read back by Rerun's own Python reader (`rerun.chunk.RrdReader`):
    ``{entity: {"Archetype:field": [(sim seconds or None for static, value), ...]}}`` in time order."""
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in _chunks(rrd):
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "sim" in names:  # a duration in nanoseconds
            import pyarrow as pa

            times = [None if t is None else t / 1e9 for t in batch.column("sim").cast(pa.int64()).to_pylist()]
        else:
            times = [None] * batch.num_rows
        for n in names:
            if ":" not in n:
                continue
            for t, v in zip(times, batch.column(n).to_pylist()):
                out[chunk.entity_path][n].append((t, v))
    for cols in out.values():
        for n in cols:
            cols[n].sort(key=lambda tv: -1.0 if tv[0] is None else tv[0])
    return out
