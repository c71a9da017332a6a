"""Reading a Rerun recording back with Rerun's own reader (`rerun rrd print`), for the tests: how many rows each
entity holds of each archetype, store by store (the data's store, ``Recording``, apart from the ``Blueprint``)."""

from __future__ import annotations

import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

RERUN = Path(sys.executable).parent / "rerun"

_CHUNK = re.compile(r"with (\d+) rows .*? - (/\S+) - data columns: \[([^\]]*)\]")
_STORE = re.compile(r"StoreId\(\s*(\w+),")


def rows_by_archetype(rrd: Path, store: str = "Recording") -> dict[tuple[str, str], int]:
    """``{(entity path, archetype): rows}`` of one store of the file."""
    out = subprocess.run([str(RERUN), "rrd", "print", str(rrd)], capture_output=True, text=True, check=True,
                         timeout=120).stdout
    rows: dict[tuple[str, str], int] = defaultdict(int)
    kind = None
    marks = sorted([(m.start(), "store", m.group(1)) for m in _STORE.finditer(out)]
                   + [(m.start(), "chunk", m) for m in _CHUNK.finditer(out)], key=lambda x: x[0])
    for _, what, m in marks:
        if what == "store":
            kind = m
            continue
        if kind != store:
            continue
        n, path, cols = m.groups()
        for a in {c.split(":")[0] for c in cols.split()}:
            rows[path, a] += int(n)
    return dict(rows)


def entities(rows: dict[tuple[str, str], int]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = defaultdict(set)
    for path, a in rows:
        out[path].add(a)
    return out


def print_text(rrd: Path) -> str:
    """The whole `rerun rrd print --verbose` text (values included)."""
    return subprocess.run([str(RERUN), "rrd", "print", "--verbose", str(rrd)], capture_output=True, text=True,
                          check=True, timeout=120).stdout


def values(rrd: Path) -> dict[str, dict[str, list]]:
    """Every entity's columns read back by Rerun's own Python reader (`rerun.chunk.RrdReader`):
    ``{entity: {"Archetype:field": [(sim seconds or None for static, value), ...]}}`` in time order."""
    import rerun.chunk as rc

    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    for chunk in rc.RrdReader(str(rrd)).stream():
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
