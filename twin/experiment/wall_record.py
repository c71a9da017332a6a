"""Twin room: the record of a wall-clock session (`twin producer --record DIR`, `twin consumer --record DIR`).

Each side writes what `twin run` writes for it, into ``DIR/producer`` or ``DIR/consumer``, with Unix timestamps, so
that two processes — or the vision on a PC and the twin's controller beside it — make one session:

- the producer: ``frames.csv`` (per cycle: the two exposures, the decision, the frame sent and when, the triangulated
  point, the target's truth when the images are rendered), ``run.rrd`` (the images at a quarter of their size, the
  triangulated point and the truth in ``cell/``, the frames sent, the vision's states);
- the consumer: ``samples.csv`` (the TCP in Wobj_camera and the joints every `SAMPLE_S`), ``stamps.csv`` (the
  controller's latency stamps: semaphore seen, buffer read, move planned, ...), ``events.csv`` (the event log with
  Unix times), ``run.rrd`` (the TCP in ``cell/`` and as plots, the joints, the frames taken, the events).

Both recordings carry the recording id ``wall-<DIR's name>`` on the ``wall`` time line (`twin.experiment.rrd_writer`:
written by a process of its own, behind the controller's cycle), so `twin view DIR` shows them as one. `join(DIR)`
matches the two sides' frames in order (the k-th frame sent is the k-th the controller took) into ``latency.csv``,
and, when the producer rendered its images, measures the tracking as `twin run` does (``wall_metrics.json``).

The consumer's side keeps its rows in memory and writes its files when it ends (Ctrl-C, --seconds, --max-frames); the
recording gets what was flushed (every `FLUSH_S`), so a consumer killed outright leaves its ``run.rrd`` up to then.
"""

from __future__ import annotations

import bisect
import csv
import json
import re
import time
from pathlib import Path

import numpy as np

from twin.errors import TwinError

SAMPLE_S = 0.02  # the consumer's TCP and joints, 50 Hz
FLUSH_S = 2.0  # rows shipped to the recording's writer at most this often
IMAGE_SCALE = 0.25  # the producer's images in the recording (a 1280 x 960 pair: 320 x 240, about 10 kB each)
SIDES = ("producer", "consumer")


def session_id(folder: Path) -> str:
    """The recording id both sides write under: ``wall-`` and the folder's name (letters, digits, ``.-_``)."""
    return "wall-" + (re.sub(r"[^A-Za-z0-9._-]", "_", Path(folder).resolve().name) or "session")


def side_dir(folder: Path, side: str) -> Path:
    """``folder/side``, made; a link or a file there is refused (one line), a side's earlier files are replaced."""
    from twin.experiment.record import check_out_dir

    d = Path(folder) / side
    if d.is_symlink() or (d.exists() and not d.is_dir()):
        raise TwinError(f"{d} is not a folder (a link or a file): remove it or choose another --record")
    check_out_dir(d)
    d.mkdir(parents=True, exist_ok=True)
    return d


class _Side:
    """What both sides share: the folder, the recording's writer on the wall time line, the rows kept between
    flushes, the conversion of a clock's seconds to Unix time."""

    def __init__(self, folder: Path, side: str):
        from twin.experiment.record import _Kept
        from twin.experiment.rrd_writer import RrdWriter

        self.folder = Path(folder)
        self.dir = side_dir(folder, side)
        self.writer = RrdWriter(self.dir / "run.rrd", session_id(folder), timeline="wall")
        self.kept = _Kept()
        self.epoch0 = time.time()  # Unix time at the side's t = 0 (set again by `started`)
        self._flushed = time.monotonic()

    def started(self, t0: float) -> None:
        """The side's t = 0 is the monotonic clock's reading ``t0`` (`controller.transport.files.WallClock`):
        its Unix time is taken now, back by the time since ``t0``, so both processes' stamps convert alike
        (a Unix time taken before the run's t0 would put every stamp of the side early by the gap)."""
        self.epoch0 = time.time() - (time.monotonic() - t0)

    def wall(self, t: float) -> float:
        return self.epoch0 + t

    def maybe_flush(self) -> None:
        if time.monotonic() - self._flushed >= FLUSH_S:
            self.flush()

    def flush(self) -> None:
        self.kept.send(self.writer)
        self.writer.flush()
        self._flushed = time.monotonic()

    def close(self) -> None:
        try:
            self.flush()
        finally:
            self.writer.close()


def _csv(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def _fmt(v) -> str:
    return "" if v is None else f"{v:.6f}" if isinstance(v, float) else str(v)


FRAME_COLUMNS = ["cycle", "t_left", "t_right", "t_sent", "state", "sent", "raw_x_mm", "raw_y_mm",
                 "raw_z_mm", "true_x_mm", "true_y_mm", "true_z_mm"]


class ProducerRecord(_Side):
    """The vision's side: ``cycle(c)`` after each cycle (`vision.producer.Cycle`); ``truth(t)``, when the images are
    rendered, is the target's true position (mm, Wobj_camera) at the actor's time t."""

    def __init__(self, folder: Path, truth=None):
        super().__init__(folder, "producer")
        self.truth = truth
        self.rows: list[list] = []
        self.frames = 0

    def cycle(self, c) -> None:
        from twin.experiment.record import _jpeg

        d = c.decision
        raw = None if d.raw_mm is None else [float(v) for v in d.raw_mm]
        true = None if self.truth is None else [float(v) for v in self.truth(c.t_left)]
        tl, tr = self.wall(c.t_left), self.wall(c.t_right)
        ts = None if c.t_sent is None else self.wall(c.t_sent)
        self.rows.append([c.k, tl, tr, ts, d.state.value, "" if c.text is None else c.text.strip(),
                          *(raw or [None] * 3), *(true or [None] * 3)])
        import cv2

        for side, img, t in (("left", c.left, tl), ("right", c.right, tr)):
            small = cv2.resize(img, None, fx=IMAGE_SCALE, fy=IMAGE_SCALE, interpolation=cv2.INTER_AREA)
            b = _jpeg(small)
            if b is not None:
                self.kept.add(f"producer/cam_{side}/image", "image", t, b)
        self.kept.add("log/producer", "text", tl, f"cycle {c.k}: {d.state.value}"
                      + ("" if c.text is None else f", sent {c.text.strip()}"))
        if raw is not None:
            self.kept.add("cell/triangulated", "points3d", tl, [[*raw, 60, 200, 60]])
        if true is not None:
            self.kept.add("cell/target_truth", "points3d", tl, [[*true, 255, 255, 255]])
        if ts is not None:
            self.frames += 1
            self.kept.add("plots/frames/sent", "scalar", ts, self.frames)
            for axis, x in zip("xyz", np.asarray(d.send, dtype=float)[:3]):
                self.kept.add(f"plots/sent/{axis}", "scalar", ts, x)
            for stage, t in (("left exposure", tl), ("right exposure", tr), ("frame sent", ts)):
                self.kept.add(f"lanes/latency/{stage}", "scalar", t, 1.0)
        self.maybe_flush()

    def close(self) -> None:
        try:
            _csv(self.dir / "frames.csv", FRAME_COLUMNS, [[_fmt(v) for v in r] for r in self.rows])
        finally:
            super().close()


class ConsumerRecord(_Side):
    """The controller's side: ``watch(c, t)`` between the program's steps (the wall-clock driver's hook: it samples
    the TCP and joints every `SAMPLE_S`, with the controller's latency stamps and events made since); the CSVs are
    written at `close`."""

    def __init__(self, folder: Path, c):
        super().__init__(folder, "consumer")
        self.c = c
        c.latency = []  # the controller stamps each frame's stages here (`IRC5.stamp`)
        self.samples: list[tuple] = []
        self._next = 0.0
        self._stamped = 0
        self._taken = 0
        self._events = 0

    def watch(self, c, t: float) -> None:
        if t < self._next:
            return
        self._next = t + SAMPLE_S
        q = c.measure()
        p = c.crobt(q=q).trans
        w = self.wall(t)
        self.samples.append((w, *p, *np.degrees(q)))
        self.kept.add("cell/tcp", "points3d", w, [[*p, 255, 140, 0]])
        for axis, x in zip("xyz", p):
            self.kept.add(f"plots/tcp/{axis}", "scalar", w, float(x))
        for i, x in enumerate(np.degrees(q)):
            self.kept.add(f"plots/joints/j{i + 1}", "scalar", w, float(x))
        self._news()
        self.maybe_flush()

    def _news(self) -> None:
        """The stamps and events made since the last sample, into the recording."""
        stamps = self.c.latency or []
        for stage, t, _ in stamps[self._stamped:]:
            self.kept.add(f"lanes/latency/{stage}", "scalar", self.wall(t), 1.0)
            if stage == "buffer read":
                self._taken += 1
                self.kept.add("plots/frames/taken", "scalar", self.wall(t), self._taken)
        self._stamped = len(stamps)
        for e in self.c.events.since(self._events):
            self.kept.add("log/controller", "text", self.wall(e.t), e.line())
        self._events = self.c.events.total

    def close(self) -> None:
        try:
            self._news()
            _csv(self.dir / "samples.csv", ["t", "tcp_x_mm", "tcp_y_mm", "tcp_z_mm", *(f"j{i}_deg" for i in range(1, 7))],
                 [[f"{v:.6f}" for v in r] for r in self.samples])
            _csv(self.dir / "stamps.csv", ["stage", "t"], [[st, f"{self.wall(t):.6f}"] for st, t, _ in self.c.latency or []])
            _csv(self.dir / "events.csv", ["t", "line"], [[f"{self.wall(e.t):.6f}", e.line()] for e in self.c.events.events])
        finally:
            super().close()


def _read(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def join(folder: Path) -> dict:
    """The two sides of a session matched: ``latency.csv`` (per frame, the producer's stages and the consumer's, Unix
    times, the k-th frame sent against the k-th the controller read) and ``wall_metrics.json`` (the latency's
    medians, and the tracking as `twin run` measures it when the producer had the truth); returns the metrics."""
    from twin.experiment.metrics import tracking_figures

    folder = Path(folder)
    prod, cons = folder / "producer" / "frames.csv", folder / "consumer" / "stamps.csv"
    missing = [str(p) for p in (prod, cons) if not p.is_file()]
    if missing:
        raise TwinError(f"{', '.join(missing)} missing: record both sides into {folder} (twin producer --record, "
                        "twin consumer --record) and end them")
    frames = [r for r in _read(prod) if r["t_sent"]]
    stamps = _read(cons)
    by_stage: dict[str, list[float]] = {}
    for r in stamps:
        by_stage.setdefault(r["stage"], []).append(float(r["t"]))
    consumer_stages = [s for s in ("semaphore seen", "buffer read") if s in by_stage]
    n = min([len(frames)] + [len(by_stage[s]) for s in consumer_stages]) if consumer_stages else 0
    reads, moves = by_stage.get("buffer read", []), sorted(by_stage.get("move planned", []))
    rows = []
    for k in range(n):
        f = frames[k]
        row = {"frame": k, "left exposure": float(f["t_left"]), "right exposure": float(f["t_right"]),
               "frame sent": float(f["t_sent"]), **{s: by_stage[s][k] for s in consumer_stages}}
        if reads and moves:  # the frame's move: the first planned after its read and before the next read (as
            nxt = reads[k + 1] if k + 1 < len(reads) else float("inf")  # `twin.experiment.metrics.latency_rows`)
            i = bisect.bisect_left(moves, reads[k])
            if i == len(moves) or moves[i] >= nxt:
                continue
            row["move planned"] = moves[i]
        rows.append(row)
    stages = list(rows[0])[1:] if rows else []
    _csv(folder / "latency.csv", ["frame", *(f"{s.replace(' ', '_')}_t" for s in stages)],
         [[r["frame"], *(f"{r[s]:.6f}" for s in stages)] for r in rows])
    out: dict = {"frames_sent": len(frames), "frames_matched": n}
    if rows:
        whole = np.array([r[stages[-1]] - r["left exposure"] for r in rows]) * 1000.0
        out["latency_ms"] = {"stages": stages, "left_exposure_to_" + stages[-1].replace(" ", "_"): {
            "median": float(np.median(whole)), "p95": float(np.percentile(whole, 95))}}
    samples = folder / "consumer" / "samples.csv"
    truth = [r for r in _read(prod) if r["true_x_mm"]]
    if samples.is_file() and truth:
        s = _read(samples)
        t = np.array([float(r["t"]) for r in s])
        tcp = np.array([[float(r[f"tcp_{a}_mm"]) for a in "xyz"] for r in s])
        tt = np.array([float(r["t_left"]) for r in truth])
        tv = np.array([[float(r[f"true_{a}_mm"]) for a in "xyz"] for r in truth])
        inside = (t >= tt[0]) & (t <= tt[-1])
        if inside.sum() > 2:
            t, tcp = t[inside], tcp[inside]
            target = np.column_stack([np.interp(t, tt, tv[:, i]) for i in range(3)])
            all_rows = _read(prod)
            start = next((float(r["t_left"]) for r in all_rows if r["state"] in ("initialising", "triangulating")), None)
            out["tracking_mm"] = tracking_figures(t, tcp, target, start)
    (folder / "wall_metrics.json").write_text(json.dumps(out, indent=2))
    return out


def summary(m: dict) -> list[str]:
    """A joined session's figures as lines for the terminal."""
    lines = [f"session: {m['frames_sent']} frame(s) sent, {m['frames_matched']} matched with the controller's"]
    lat = m.get("latency_ms")
    if lat:
        key = next(k for k in lat if k != "stages")
        lines.append(f"  {key.replace('_', ' ')}: median {lat[key]['median']:.0f} ms, p95 {lat[key]['p95']:.0f} ms "
                     f"(stages {', '.join(lat['stages'])})")
    tr = m.get("tracking_mm")
    if tr:
        lines.append(f"  tracking (displacements from the movement's start): RMS {tr['rms']:.1f} mm, p95 {tr['p95']:.1f} "
                     f"mm, max {tr['max']:.1f} mm, lag {tr['lag_s']:.2f} s (RMS at it {tr['rms_at_lag']:.1f} mm)")
    return lines
