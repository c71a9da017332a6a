"""Benchmark: the transport matrix — files, socket and EGM, each in simulated time (`twin run --transport`) and on the
wall clock (`twin producer` rendering the station's cameras in real time against `twin consumer`, two processes on
the loopback, both recording the session; `twin.experiment.wall_record.join` measures it as `twin run` does).

Per cell: the tracking error on displacements (RMS, p95, lag), the frames sent and their rate; on the wall clock also
the latency from the left exposure to the controller's read (files and socket: the frame's stages matched across the
two processes). Prints a table and writes JSON (default benchmarks/results/transports.json).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

from controller.transport.registry import TRANSPORTS


def _free(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def simulated(transport: str, scenario: str, seconds: float, calibration: str) -> dict:
    with tempfile.TemporaryDirectory() as d:
        p = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--scenario", scenario, "--transport", transport,
                            "--seconds", str(seconds), "--calibration", calibration, "--no-record", "--out", d],
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(f"twin run --transport {transport}: {p.stderr.strip()}")
        m = json.loads((Path(d) / "metrics.json").read_text())
    return {"tracking_mm": m.get("tracking_mm"), "frames": m["frames"]["sent"], "rate_hz": m["frames"]["rate_hz"]}


def wall(transport: str, scenario: str, seconds: float, calibration: str) -> dict:
    from twin.experiment.wall_record import join

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        session, work = d / "session", d / "work"
        work.mkdir()
        t = TRANSPORTS[transport]
        port = None if t.port_kind is None else _free(socket.SOCK_DGRAM if t.port_kind == "udp" else socket.SOCK_STREAM)
        cons, prod = t.command_options(work, port)
        consumer = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", *cons, "--at-home", "--record",
                                     str(session)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        try:
            consumer.stdout.readline()  # its banner: the folder or the socket is ready
            p = subprocess.run([sys.executable, "-m", "twin.cli", "producer", *prod, "--scenario", scenario, "--seconds",
                                str(seconds), "--calibration", calibration, "--record", str(session)],
                               capture_output=True, text=True)
            if p.returncode != 0:
                raise SystemExit(f"twin producer --transport {transport}: {p.stderr.strip()}")
        finally:
            consumer.send_signal(signal.SIGINT)
            consumer.communicate(timeout=120)
        m = join(session)
    lat = m.get("latency_ms") or {}
    key = next((k for k in lat if k != "stages"), None)
    return {"tracking_mm": m.get("tracking_mm"), "frames": m["frames_sent"], "rate_hz": m["frames_sent"] / seconds,
            "latency_ms_median": lat[key]["median"] if key else None, "latency_to": key}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis-demo", help="scenario (default thesis-demo)")
    ap.add_argument("--seconds", type=float, default=30.0, help="seconds per run, simulated or wall (default 30)")
    ap.add_argument("--calibration", default="truth", help="the vision's rig (default truth: no calibration to make)")
    ap.add_argument("--transports", default=",".join(TRANSPORTS), help=f"comma-separated (default {','.join(TRANSPORTS)})")
    ap.add_argument("--json", default="benchmarks/results/transports.json", help="where to write the figures")
    args = ap.parse_args(argv)
    rows = []
    for t in args.transports.split(","):
        for clock, f in (("simulated", simulated), ("wall", wall)):
            r = f(t, args.scenario, args.seconds, args.calibration)
            rows.append({"transport": t, "clock": clock, **r})
            print(f"  {t} {clock} done", file=sys.stderr, flush=True)
    print(f"the transport matrix on {platform.machine()}, {os.cpu_count()} cores: {args.scenario}, {args.seconds:g} s, "
          f"calibration {args.calibration}")
    print(f"  {'transport':9s} {'clock':9s} {'RMS mm':>7s} {'p95 mm':>7s} {'lag s':>6s} {'frames':>7s} {'Hz':>5s} "
          f"{'exposure to read, median ms':>28s}")
    for r in rows:
        tr = r["tracking_mm"] or {}
        f = lambda v, fmt: "-" if v is None else fmt.format(v)  # noqa: E731
        print(f"  {r['transport']:9s} {r['clock']:9s} {f(tr.get('rms'), '{:7.1f}')} {f(tr.get('p95'), '{:7.1f}')} "
              f"{f(tr.get('lag_s'), '{:6.2f}')} {r['frames']:7d} {r['rate_hz']:5.2f} "
              f"{f(r.get('latency_ms_median'), '{:28.0f}')}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), "cores": os.cpu_count(), "rows": rows}, indent=2))
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
