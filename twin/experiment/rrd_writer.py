"""Twin room: the Rerun recording written by a process of its own.

A run's process describes what to log (`RrdWriter`: entity paths, archetypes by name with their fields, and
rows kept as columns) and ships it, pickled, through a pipe to ``python -m twin.experiment.rrd_writer``,
which alone imports Rerun (half a second of Python), builds the blueprint, converts the rows to Arrow
columns and writes ``run.rrd`` (and streams to a live viewer). On this two-core machine the writer works
while the run renders and steps on the other core, instead of in its way; its import overlaps the building
of the world. The pipe is between two processes of this package: pickle is not read from any file.

What the writer receives, one pickled list of operations per flush:

- ``("log", path, spec, static)``: ``rec.log(path, <spec built>, static=static)``;
- ``("cols", path, kind, times, values)``: ``rec.send_columns`` on the ``sim`` timeline, rows by `columns`;

a *spec* is ``("rr", name, method, args, kwargs)``: ``rerun.<name>[.<method>](*args, **kwargs)``, built
recursively (a Quaternion inside a Transform3D). The run's side makes specs with `SPEC`, which reads as
``rr`` does: ``SPEC.Points2D.from_fields(radii=4)``.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from twin.errors import TwinError


class _Maker:
    def __init__(self, name: str | None = None, method: str | None = None):
        self._name, self._method = name, method

    def __getattr__(self, attr: str):
        if attr.startswith("__"):
            raise AttributeError(attr)
        if self._name is None:
            return _Maker(attr)
        return _Maker(self._name, attr)

    def __call__(self, *args, **kwargs):
        return ("rr", self._name, self._method, args, kwargs)


#: Reads as the ``rerun`` module and makes specs: ``SPEC.Boxes3D(half_sizes=...)``.
SPEC = _Maker()


def build(rr, x):
    """A spec made into Rerun's object (recursively); anything else as it is."""
    if isinstance(x, tuple) and len(x) == 5 and x[0] == "rr":
        _, name, method, args, kwargs = x
        f = getattr(rr, name)
        if method:
            f = getattr(f, method)
        return f(*(build(rr, a) for a in args), **{k: build(rr, v) for k, v in kwargs.items()})
    if isinstance(x, list) and x and isinstance(x[0], tuple):
        return [build(rr, v) for v in x]
    return x


def columns(rr, kind: str, values: list):
    """A kind of row made into Rerun's columns (one row per time; 0 or 1 instance where the kind allows)."""
    def parted(archetype, **fields):
        return archetype.columns(**fields).partition([len(v) for v in values])

    if kind == "points2d":
        return parted(rr.Points2D, positions=np.concatenate(values).reshape(-1, 2))
    if kind == "boxes2d":  # rows of [x, y, w, h]
        b = np.concatenate(values).reshape(-1, 4)
        return parted(rr.Boxes2D, centers=b[:, :2] + b[:, 2:] / 2, half_sizes=b[:, 2:] / 2)
    if kind == "points3d":  # rows of [x, y, z, r, g, b]
        p = np.concatenate(values).reshape(-1, 6)
        return parted(rr.Points3D, positions=p[:, :3], colors=p[:, 3:].astype(np.uint8))
    if kind == "image":
        return rr.EncodedImage.columns(blob=values)
    if kind == "text":
        return rr.TextLog.columns(text=values)
    if kind == "scalar":
        return rr.Scalars.columns(scalars=np.asarray(values, dtype=float))
    if kind == "state":
        return rr.StateChange.columns(state=values)
    if kind == "strip":
        return rr.LineStrips3D.columns(strips=values)
    if kind == "transform":  # rows of (translation, 3 x 3 rotation)
        return rr.Transform3D.columns(translation=np.array([v[0] for v in values]),
                                      mat3x3=np.array([v[1] for v in values]))
    raise ValueError(f"unknown kind of row {kind!r}")


#: the 3D view's eye: from the front and above the cell, so that the arc, its cameras and the robot fill the picture
EYE_DIRECTION = (0.35, -1.0, 0.55)
#: the eye's distance in radii of the sphere around what it frames (Rerun's 3D field of view is about 60 degrees
#: [assumed: its default eye's]; 2.2 radii leaves a margin round the cell)
EYE_DISTANCE_RADII = 2.2


def framing(points) -> dict:
    """Where the 3D view's eye starts: looking at the centre of ``points`` (m, world) from `EYE_DIRECTION`, far enough
    for their sphere to fit the view (``position``, ``look_target``, ``eye_up``: `rrb.EyeControls3D`'s fields)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = (lo + hi) / 2.0
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 0.5)
    d = np.asarray(EYE_DIRECTION, dtype=float)
    position = target + d / np.linalg.norm(d) * radius * EYE_DISTANCE_RADII
    return {"position": position.round(4).tolist(), "look_target": target.round(4).tolist(), "eye_up": [0.0, 0.0, 1.0]}


def blueprint(rrb, eye: dict | None = None):
    """The recording's layout: the cell in 3D beside the images, the thesis's log and the plots; ``eye`` (`framing`)
    where the 3D view starts (None: Rerun's own choice)."""
    controls = rrb.EyeControls3D(**eye) if eye else None
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/", contents=["world/**", "station/**"], name="3D", eye_controls=controls),
            rrb.Vertical(
                rrb.Horizontal(rrb.Spatial2DView(origin="station/cam_left/image", name="left image"),
                               rrb.Spatial2DView(origin="station/cam_right/image", name="right image")),
                rrb.StateTimelineView(origin="vision", name="vision state"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="plots/error", name="tracking error (mm)"),
                    rrb.TimeSeriesView(origin="lanes/latency", name="latency (one row per stage)"),
                    rrb.TimeSeriesView(origin="plots/frames", name="frames"),
                    rrb.TimeSeriesView(origin="plots/joints", name="joint speeds (rad/s)"),
                    rrb.TextLogView(origin="log", name="what the MATLAB prints"),
                ),
                row_shares=[3, 1, 4],
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


class RrdWriter:
    """The run's end of the pipe: starts the writer at once (its import overlaps what the run does next),
    collects operations and ships them on `flush`; `close` waits for the file to be complete."""

    def __init__(self, path: Path, recording_id: str, stream_to: str | None = None, timeline: str = "sim",
                 eye: dict | None = None):
        if timeline not in TIMELINES:
            raise ValueError(f"timeline must be one of {', '.join(TIMELINES)}, got {timeline!r}")
        self._err = tempfile.TemporaryFile()
        self.ops: list = []
        self.live = bool(stream_to)
        self.proc = subprocess.Popen([sys.executable, "-m", "twin.experiment.rrd_writer", str(path), recording_id,
                                      stream_to or "", timeline, json.dumps(eye or {})], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                     stderr=self._err)

    def log(self, path: str, spec, static: bool = False) -> None:
        self.ops.append(("log", path, spec, static))

    def send_columns(self, path: str, kind: str, times, values: list) -> None:
        self.ops.append(("cols", path, kind, np.asarray(times, dtype=float), values))

    def _failure(self) -> TwinError:
        """The writer's own one-line reason (its first error line; Rerun's coloured log lines left out)."""
        import re

        self._err.seek(0)
        text = re.sub(r"\x1b\[[0-9;]*m", "", self._err.read().decode("utf-8", "replace"))
        lines = [ln.strip() for ln in text.splitlines() if ln.strip() and " WARN " not in ln and " INFO " not in ln]
        return TwinError(f"the recording's writer ended (exit {self.proc.poll()}): "
                         f"{lines[0] if lines else 'no message'}")

    def flush(self) -> None:
        if not self.ops:
            return
        try:
            pickle.dump(self.ops, self.proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self.proc.wait(timeout=10)
            raise self._failure() from None
        self.ops = []

    @property
    def closed(self) -> bool:
        """Whether `close` has handed over everything (or `abort` ended it)."""
        return self.proc.stdin.closed

    def abort(self) -> None:
        """End the writer without waiting for the file (a run that ended before its recorder closed)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        try:
            self.proc.stdin.close()
        except OSError:  # what was buffered for a writer that is gone
            pass
        self._err.close()

    def close(self, timeout_s: float = 300.0) -> None:
        """Ship what is left and wait until the file is written (and the live viewer has it)."""
        try:
            self.flush()
        finally:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
            try:
                rc = self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise TwinError(f"the recording's writer did not finish within {timeout_s:g} s") from None
            if rc not in (0, 130, -2):  # 130 / SIGINT: Ctrl-C reached it too; the command says so
                raise self._failure()
            self._err.close()


#: The time lines a recording is written on: ``sim``, the simulated seconds of `twin run` (a duration), and ``wall``,
#: the Unix time of a wall-clock session's two sides (`twin.experiment.wall_record`), so that the producer's and the
#: consumer's recordings, made by two processes, share one time line when viewed together.
TIMELINES = ("sim", "wall")


def wall_blueprint(rrb):
    """A wall-clock session's layout, the same from both sides (their recordings merge in the viewer): the cell in
    3D (the triangulated target, its truth when rendered, the robot's TCP), the two images, the plots, the logs."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="cell", name="Wobj_camera (mm)"),
                         rrb.TextLogView(origin="log", name="events and states")),
            rrb.Vertical(
                rrb.Horizontal(rrb.Spatial2DView(origin="producer/cam_left/image", name="left image"),
                               rrb.Spatial2DView(origin="producer/cam_right/image", name="right image")),
                rrb.Tabs(rrb.TimeSeriesView(origin="plots/tcp", name="TCP (mm)"),
                         rrb.TimeSeriesView(origin="plots/sent", name="frames sent (mm)"),
                         rrb.TimeSeriesView(origin="plots/frames", name="frames"),
                         rrb.TimeSeriesView(origin="plots/joints", name="joints (deg)"),
                         rrb.TimeSeriesView(origin="lanes/latency", name="latency (one row per stage)")),
            ),
            column_shares=[2, 3],
        ),
        collapse_panels=True,
    )


def main(argv: list[str]) -> int:
    path, recording_id, stream_to = argv[0], argv[1], argv[2] or None
    timeline = argv[3] if len(argv) > 3 else "sim"
    eye = json.loads(argv[4]) if len(argv) > 4 else {}
    try:  # behind the run on a busy CPU: it catches up while the run waits for nothing
        os.nice(10)
    except OSError:
        pass
    try:
        import rerun as rr
        import rerun.blueprint as rrb
    except ImportError as exc:
        print(f"rerun is not installed ({exc}): uv sync installs it", file=sys.stderr)
        return 1
    rec = rr.RecordingStream("irb120-twin", recording_id=recording_id)
    bp = blueprint(rrb, eye) if timeline == "sim" else wall_blueprint(rrb)
    if stream_to:
        rec.set_sinks(rr.FileSink(path), rr.GrpcSink(stream_to), default_blueprint=bp)
    else:
        rec.save(path, default_blueprint=bp)
    source = sys.stdin.buffer
    try:
        while True:
            try:
                ops = pickle.load(source)
            except EOFError:
                break
            for op in ops:
                if op[0] == "log":
                    _, p, spec, static = op
                    rec.log(p, build(rr, spec), static=static)
                else:
                    _, p, kind, times, values = op
                    index = (rr.TimeColumn("sim", duration=times) if timeline == "sim" else
                             rr.TimeColumn("wall", timestamp=times))
                    rec.send_columns(p, indexes=[index], columns=columns(rr, kind, values))
    except KeyboardInterrupt:
        return 130
    finally:
        rec.flush()
        rec.disconnect()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except KeyboardInterrupt:
        os._exit(130)
    except Exception as exc:  # one line for the run to report
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(1)
