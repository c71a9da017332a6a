"""The restructuring's guard (issue 11): two frozen runs reproduced bit for bit.

``tests/data/frozen/*.toml`` write out every default a later issue may change; the metrics they gave
before the restructuring are kept beside them. Regenerate (only when a change of behaviour is intended,
and say so in the commit): ``uv run python -m tests.twin.test_frozen``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

FROZEN = Path(__file__).resolve().parents[1] / "data" / "frozen"
CASES = ("thesis-demo", "figure-eight-kalman-absolute")


def _metrics(case: str, out: Path) -> dict:
    from twin.experiment.loop import run
    from twin.experiment.scenario import load_toml

    m = run(load_toml(FROZEN / f"{case}.toml"), out, record=False, make_plots=False)
    m.pop("timing", None)
    return json.loads(json.dumps(m, sort_keys=True))  # the same types as the file


@pytest.mark.parametrize("case", CASES)
def test_frozen_metrics_reproduced(case, tmp_path):
    want = json.loads((FROZEN / f"metrics-{case}.json").read_text())
    got = _metrics(case, tmp_path)
    want.pop("version", None)
    got.pop("version", None)
    assert _restricted(got, want) == want, "a frozen figure changed"


def _restricted(got, want):
    """``got`` restricted to the keys ``want`` has (a metric added later is not a change of behaviour)."""
    if isinstance(want, dict) and isinstance(got, dict):
        return {k: _restricted(got[k], v) if k in got else None for k, v in want.items()}
    return got


if __name__ == "__main__":
    import tempfile

    for c in CASES:
        with tempfile.TemporaryDirectory() as d:
            m = _metrics(c, Path(d))
        (FROZEN / f"metrics-{c}.json").write_text(json.dumps(m, indent=2, sort_keys=True) + "\n")
        print("wrote", c)
