"""Benchmark (issue 35): the suite's fuzzing properties (`tests/fuzz/properties.py`) run for longer, with fresh
seeds — RAPID modules from the grammar (valid and broken), CFG folders, socket/file frames, EGM datagrams.

For each property: the examples run, how they ended (load error, done, RAPID error, time limit, taken, refused),
and the failures found, each with its smallest example as hypothesis shrank it. Prints a table and writes JSON
(default benchmarks/results/fuzz.json). ``--minutes`` is the whole run's time, shared by the properties.

    uv run python benchmarks/fuzz.py --minutes 10
"""

from __future__ import annotations

import argparse
import collections
import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tests.fuzz import properties as P  # noqa: E402 - the suite's properties are the oracle


def _properties(egm):
    return {
        "rapid module": (P.rapid_modules(), P.check_rapid_module),
        "broken module": (P.rapid_modules(broken=True), P.check_rapid_module),
        "cfg folder": (P.cfg_folders(), P.check_cfg_folder),
        "frame bytes": (P.FRAME_BYTES, P.check_frame),
        "egm datagrams": (st.lists(P.egm_datagrams(), min_size=1, max_size=5), lambda d: egm.check(d) or "read"),
    }


def run(name, strategy, check, seconds: float, batch: int) -> dict:
    outcomes: collections.Counter = collections.Counter()
    failures: list[str] = []
    t_end = time.monotonic() + seconds
    rounds = 0
    while time.monotonic() < t_end:
        rounds += 1

        @settings(max_examples=batch, deadline=None, database=None, derandomize=False,
                  suppress_health_check=list(HealthCheck))
        @given(strategy)
        def prop(x):
            outcomes[check(x)] += 1

        try:
            prop()
        except Exception as exc:  # noqa: BLE001 - a property's failure is what this counts and reports
            failures.append(f"{type(exc).__name__}: {str(exc)[:400]}")
    return {"examples": sum(outcomes.values()), "outcomes": dict(outcomes), "failures": failures, "rounds": rounds}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=1.0, help="the whole run's time, shared by the properties (default 1)")
    ap.add_argument("--batch", type=int, default=100, help="examples per round of a property (default 100)")
    ap.add_argument("--only", default=None, help="one property by name (default: all)")
    ap.add_argument("--out", default="benchmarks/results/fuzz.json")
    args = ap.parse_args(argv)
    egm = P.EgmTarget()
    props = _properties(egm)
    if args.only:
        props = {k: v for k, v in props.items() if k == args.only}
    share = args.minutes * 60.0 / max(1, len(props))
    results = {}
    try:
        for name, (strategy, check) in props.items():
            results[name] = run(name, strategy, check, share, args.batch)
            r = results[name]
            print(f"  {name:16s} {r['examples']:7d} examples  {len(r['failures'])} failure(s)  "
                  f"{', '.join(f'{k} {v}' for k, v in sorted(r['outcomes'].items()))}", flush=True)
    finally:
        egm.close()
    print()
    print(f"| property | examples | failures | outcomes |\n|---|---|---|---|")
    for name, r in results.items():
        print(f"| {name} | {r['examples']} | {len(r['failures'])} | "
              f"{', '.join(f'{k} {v}' for k, v in sorted(r['outcomes'].items()))} |")
    for name, r in results.items():
        for f in r["failures"][:3]:
            print(f"\n{name}: {f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "processor": platform.processor(),
                               "minutes": args.minutes, "results": results}, indent=2))
    print(f"\nwrote {out}")
    return 1 if any(r["failures"] for r in results.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
