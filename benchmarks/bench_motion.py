"""Benchmark: planning cost per MoveJ (ruckig + zone entry), inverse kinematics, and sampling the reference.

Prints a table and writes JSON (default benchmarks/results/motion.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from controller.kinematics import Kinematics
from controller.motion import MotionPlanner
from controller.rapid import speed, zone

Q_HOME = np.array([-1.0511856959, 0.0372526128, 0.1363677781, 0.0001622365, 1.3960249144, 0.9375421358])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=500, help="moves to time (default 500)")
    ap.add_argument("--json", default="benchmarks/results/motion.json", help="where to write the figures")
    args = ap.parse_args(argv)
    kin = Kinematics()
    rng = np.random.default_rng(0)
    T0 = kin.forward(Q_HOME)
    targets = [pin.SE3(T0.rotation, np.array(T0.translation) + rng.uniform(-0.08, 0.08, 3)) for _ in range(args.moves)]
    ik, plan_fine, plan_z5, sample = [], [], [], []
    for T in targets:
        t0 = time.perf_counter()
        q = kin.solve(T, Q_HOME).q
        t1 = time.perf_counter()
        MotionPlanner(kin, Q_HOME).submit("joint", T, q, speed("v100"), zone("fine"), 0.0)
        t2 = time.perf_counter()
        pl = MotionPlanner(kin, Q_HOME)
        pl.submit("joint", T, q, speed("v100"), zone("z5"), 0.0)
        t3 = time.perf_counter()
        for k in range(100):
            pl.sample(0.001 * k)
        t4 = time.perf_counter()
        ik.append((t1 - t0) * 1e6)
        plan_fine.append((t2 - t1) * 1e6)
        plan_z5.append((t3 - t2) * 1e6)
        sample.append((t4 - t3) * 1e4)
    rows = {"inverse kinematics (all solutions + selection)": ik, "plan MoveJ fine (ruckig)": plan_fine,
            "plan MoveJ z5 (ruckig + zone entry)": plan_z5, "sample q_ref(t)": sample}
    print(f"motion planning, {args.moves} MoveJ of up to 80 mm around pHome, machine: {platform.node()} "
          f"({os.cpu_count()} cpus)")
    print(f"{'step':>48}  {'median us':>10}  {'p95 us':>8}")
    out_rows = {}
    for name, v in rows.items():
        out_rows[name] = {"median_us": statistics.median(v), "p95_us": float(np.percentile(v, 95))}
        print(f"{name:>48}  {statistics.median(v):10.1f}  {np.percentile(v, 95):8.1f}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"benchmark": "motion", "machine": platform.node(), "rows": out_rows}, indent=2))
    print(f"written {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
