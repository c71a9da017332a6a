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


def _other_cpu_env() -> dict:
    """The environment of another x86-64 CPU's numerical kernels: OpenBLAS told to use another core type's
    kernels (Haswell's AVX2 on a machine with AVX-512, Sandy Bridge's AVX elsewhere) and numpy's SIMD targets
    above the baseline turned off — the differences in the last bits that made a stop point flip on an AMD EPYC
    without AVX-512 (issue 24), reproduced here on one machine."""
    import os

    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    env = dict(os.environ)
    env["OPENBLAS_CORETYPE"] = "Haswell" if __cpu_features__.get("AVX512F") else "Sandybridge"
    off = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    if off:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(off)
    else:
        env.pop("NPY_DISABLE_CPU_FEATURES", None)
    return env


def test_frozen_metrics_are_the_same_with_another_cpus_kernels(tmp_path):
    """metrics.json is identical on any x86-64 machine: the figure-eight run, whose stop points flipped on another
    CPU, again with that CPU's BLAS and SIMD kernels (in a process of its own), equals the frozen file."""
    import subprocess
    import sys

    case = "figure-eight-kalman-absolute"
    out = tmp_path / "m.json"
    code = ("import json, sys; from pathlib import Path; from tests.twin.test_frozen import _metrics; "
            f"Path(sys.argv[1]).write_text(json.dumps(_metrics({case!r}, Path(sys.argv[2]))))")
    r = subprocess.run([sys.executable, "-c", code, str(out), str(tmp_path / "run")], capture_output=True, text=True,
                       cwd=Path(__file__).resolve().parents[2], env=_other_cpu_env(), timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    want = json.loads((FROZEN / f"metrics-{case}.json").read_text())
    got = json.loads(out.read_text())
    want.pop("version", None)
    got.pop("version", None)
    assert _restricted(got, want) == want, "a figure differs with another CPU's kernels"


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
