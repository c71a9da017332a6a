"""Benchmark (issue 35): what a module that never stops opening and closing files costs the controller —
the resident memory of ``twin consumer --system`` after 1,000 and after 100,000 ``Open``/``Write``/``Close``
cycles (and as many ``SocketCreate``/``SocketClose``), read from /proc while the module waits at each mark.
Before issue 35 a closed file stayed held by its task (about 1.2 kB a pair, for ever).

Prints a table and writes JSON (default benchmarks/results/resources.json).

    uv run python benchmarks/bench_resources.py [--pairs 100000]
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MODULE = """MODULE churn
  PROC main()
    VAR iodev f;
    VAR socketdev s;
    FOR i FROM 1 TO {first} DO
      Cycle f, s;
    ENDFOR
    TPWrite "mark {first}";
    WaitTime 2;
    FOR i FROM {first} + 1 TO {pairs} DO
      Cycle f, s;
    ENDFOR
    TPWrite "mark {pairs}";
    WaitTime 600;
  ENDPROC
  PROC Cycle(VAR iodev f, VAR socketdev s)
    Open "HOME:" \\File:="log.txt", f \\Write;
    Write f, "cycle";
    Close f;
    SocketCreate s;
    SocketClose s;
  ENDPROC
ENDMODULE
"""
SYS = ('SYS:CFG_1.0:6:0::\n#\nCAB_TASK_MODULES:\n\n      -File "HOME:/churn.mod" -Task "T_ROB1"\n'
       '#\nCAB_TASKS:\n\n      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n')


def rss_kb(pid: int) -> int:
    m = re.search(r"VmRSS:\s+(\d+) kB", Path(f"/proc/{pid}/status").read_text())
    return int(m.group(1)) if m else -1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=100_000, help="Open/Close pairs in all (default 100000)")
    ap.add_argument("--first", type=int, default=1_000, help="pairs at the first mark (default 1000)")
    ap.add_argument("--json", default="benchmarks/results/resources.json")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d) / "system"
        (folder / "HOME").mkdir(parents=True)
        (folder / "HOME" / "churn.mod").write_text(MODULE.format(first=args.first, pairs=args.pairs))
        (folder / "SYS.cfg").write_text(SYS)
        out = open(Path(d) / "out.txt", "w+")
        proc = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--system", str(folder), "--dir",
                                 str(Path(d) / "run")], stdout=out, stderr=subprocess.DEVNULL, text=True, cwd=ROOT)
        marks: dict[int, tuple[int, float]] = {}
        t0 = time.monotonic()
        try:
            while len(marks) < 2 and proc.poll() is None and time.monotonic() - t0 < 3600:
                text = (Path(d) / "out.txt").read_text()
                for n in (args.first, args.pairs):
                    if n not in marks and f"mark {n}\n" in text:
                        marks[n] = (rss_kb(proc.pid), time.monotonic() - t0)
                time.sleep(0.2)
        finally:
            proc.terminate()
            proc.wait(60)
    if len(marks) < 2:
        print("the module never reached its marks", file=sys.stderr)
        return 1
    (r1, t1), (r2, t2) = marks[args.first], marks[args.pairs]
    print("| pairs | RSS (MB) | s since start |\n|---|---|---|")
    print(f"| {args.first} | {r1 / 1000:.1f} | {t1:.1f} |\n| {args.pairs} | {r2 / 1000:.1f} | {t2:.1f} |")
    print(f"\ngrowth {(r2 - r1) / 1000:.2f} MB over {args.pairs - args.first} more pairs "
          f"({(r2 - r1) * 1000 / max(1, args.pairs - args.first):.1f} bytes a pair)")
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"machine": platform.platform(), "pairs": args.pairs, "first": args.first,
                                "rss_kb": {str(args.first): r1, str(args.pairs): r2},
                                "seconds": {str(args.first): t1, str(args.pairs): t2}}, indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
