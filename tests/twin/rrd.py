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
