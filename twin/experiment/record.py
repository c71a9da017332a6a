"""Twin room: a Rerun recording of a run (``run.rrd``) with a blueprint, and the PNG plots.

Entities (world = robot base, metres; time line ``sim`` in seconds):

- ``world/robot/<link>`` each link of the IRB 120 posed by the sampled joints, with its MJCF geoms
  (``world/robot/<link>/<geom>``: boxes, cylinders, capsules, spheres as Rerun's primitives in their colours);
  ``station/geoms/<geom>`` the arc's posts and beam and any other fixed geom; ``world/tcp_path`` and
  ``world/target_path`` the trails;
  ``world/wobj_camera`` the work object's axes; ``world/target_equivalent`` the target mapped into
  ``Wobj_camera`` (where the relative-vector design wants the robot), ``world/triangulated`` likewise;
- ``station/cam_left|cam_right`` the cameras with their frustums, ``station/target`` the ball where it
  physically is; ``station/cam_*/image`` the images (half size, JPEG) with the detected centroids, the left
  blob's box, the right image's band of rows searched and the true target through the vision's calibration
  (``true_target``: a calibration error shows as the two markers apart); ``log/thesis`` the MATLAB's printed
  states; the triangulated points coloured by the vision state;
- ``plots/error/*`` tracking error per axis and norm, ``plots/state`` the vision state, ``plots/joints/*`` the
  joint speeds with their limits, as time series;
  ``lanes/state/<state>`` one row per vision state (a point at each cycle in that state);
  ``lanes/latency/<stage>`` the latency timeline: one row per stage of `twin.experiment.metrics.STAGES`, a point
  at the simulated time each frame reached it (logged when the run ends).

Images are logged at half size and JPEG-compressed: a 30 s run stays a few tens of MB.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from vision.filters import State
from vision.pipeline import THESIS_STATE_TEXT

log = logging.getLogger(__name__)

STATE_CODES = {State.WAITING_FOR_START: 0, State.INITIALISING: 1, State.TRIANGULATING: 2, State.NOT_DETECTED: -1,
               State.SEVERAL_OBJECTS: -2, State.OUT_OF_WORKSPACE: -3}


STATE_COLOURS = {State.WAITING_FOR_START: [150, 150, 150], State.INITIALISING: [255, 200, 0],
                 State.TRIANGULATING: [60, 200, 60], State.NOT_DETECTED: [230, 60, 60],
                 State.SEVERAL_OBJECTS: [200, 60, 200], State.OUT_OF_WORKSPACE: [255, 120, 0]}


def lane(state: State) -> str:
    """A state's entity name (no spaces in entity paths)."""
    return state.value.replace(" ", "_")


def geom_archetype(rr, m, g: int):
    """A MuJoCo geom as a Rerun primitive in its own frame (its colour from its material), or None for what is
    not drawn so (a plane: the floor is drawn as a thin box; a mesh)."""
    import mujoco

    G = mujoco.mjtGeom
    t, size = int(m.geom_type[g]), m.geom_size[g]
    rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
    colour = [np.clip(np.rint(np.asarray(rgba) * 255), 0, 255).astype(np.uint8)]
    if t == G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=colour, fill_mode="solid")
    if t == G.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=colour, fill_mode="solid")
    if t == G.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=colour, fill_mode="solid")
    if t == G.mjGEOM_CYLINDER:  # MuJoCo: radius, half-length along z, centred
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=colour, fill_mode="solid")
    if t == G.mjGEOM_CAPSULE:  # Rerun's capsule runs from 0 to its length along z
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=colour,
                             fill_mode="solid")
    return None


class Recorder:
    """Streams a run into a Rerun file; `frame` per vision cycle, `sample` per metrics sample."""

    def __init__(self, path: Path, scenario, scene, wobj_T, cams, vision=None, image_scale: float = 0.5,
                 every_nth_sample: int = 5, stream_to: str | None = None, flush_every: int = 20):
        """``vision``: the run's `VisualServoing` (its calibration reprojects the true target; its detection
        settings give the band of rows searched), or None. ``stream_to``: a Rerun gRPC proxy URL that receives
        the recording live beside the file. What is kept as columns is sent every ``flush_every`` kept samples
        (a second of simulated time by default), so that a live viewer follows the run."""
        import rerun as rr
        import rerun.blueprint as rrb

        self.rr = rr
        self.rec = rr.RecordingStream("irb120-twin", recording_id=f"{scenario.name}-seed{scenario.seed}")
        blueprint = rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(origin="/", contents=["world/**", "station/**"], name="3D"),
                rrb.Vertical(
                    rrb.Spatial2DView(origin="station/cam_left/image", name="left image"),
                    rrb.Spatial2DView(origin="station/cam_right/image", name="right image"),
                    rrb.TimeSeriesView(origin="plots", name="errors and state"),
                    rrb.TimeSeriesView(origin="lanes/state", name="vision state (one row per state)"),
                    rrb.TimeSeriesView(origin="lanes/latency", name="latency (one row per stage)"),
                ),
                column_shares=[3, 2],
            ),
            collapse_panels=True,
        )
        if stream_to:
            self.rec.set_sinks(rr.FileSink(str(path)), rr.GrpcSink(stream_to), default_blueprint=blueprint)
        else:
            self.rec.save(str(path), default_blueprint=blueprint)
        self.flush_every = flush_every
        self.scene, self.wobj_T, self.cams = scene, wobj_T, cams
        self.scale = image_scale
        self.every = every_nth_sample
        self._n = 0
        self._tcp_path: list[np.ndarray] = []
        self._target_path: list[np.ndarray] = []
        self._columns: dict = {"t": [], "links": {}, "series": {}}
        self.vision = vision
        self._static(scenario)

    def _static(self, scenario) -> None:
        rr, rec = self.rr, self.rec
        T = self.wobj_T
        rec.log("world/wobj_camera", rr.Transform3D(translation=np.array(T.translation), mat3x3=np.array(T.rotation)),
                static=True)
        rec.log("world/wobj_camera/axes", rr.Arrows3D(vectors=np.eye(3) * 0.15, colors=[[255, 0, 0], [0, 200, 0], [0, 0, 255]]),
                static=True)
        cfg = self.scene.cfg
        for name, Tc in (("cam_left", cfg.T_world_camL), ("cam_right", cfg.T_world_camR)):
            cam = self.cams.cameras[name].bouguet
            rec.log(f"station/{name}", rr.Transform3D(translation=np.array(Tc.translation), mat3x3=np.array(Tc.rotation)),
                    static=True)
            w, h = cam.image_size
            rec.log(f"station/{name}/image", rr.Pinhole(focal_length=[cam.fc[0] * self.scale, cam.fc[1] * self.scale],
                                                        principal_point=[cam.cc[0] * self.scale, cam.cc[1] * self.scale],
                                                        resolution=[int(w * self.scale), int(h * self.scale)],
                                                        image_plane_distance=0.3),
                    static=True)
        rec.log("world/floor", rr.Boxes3D(centers=[[0, 0, -0.001]], half_sizes=[[3.0, 3.0, 0.001]], colors=[[90, 90, 90]]),
                static=True)
        m, d = self.scene.model, self.scene.data
        links = {m.body(n).id: n for n in self.scene.robot.link_names}
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            shape = geom_archetype(rr, m, g)
            if shape is None:
                continue
            name = m.geom(g).name or f"geom_{g}"
            if b in links:  # in its link's frame: the link is posed per sample
                pose = rr.Transform3D(translation=m.geom_pos[g], quaternion=rr.Quaternion(xyzw=np.roll(m.geom_quat[g], -1)))
                path = f"world/robot/{links[b]}/{name}"
            elif b == 0:  # fixed in the world
                pose = rr.Transform3D(translation=d.geom_xpos[g], mat3x3=d.geom_xmat[g].reshape(3, 3))
                path = f"station/geoms/{name}"
            else:  # the target and the operator's hand are drawn as the ball where it is
                continue
            rec.log(path, pose, static=True)
            rec.log(path, shape, static=True)
        try:
            limits = m.numeric(self.scene.robot.max_speed_numeric).data
        except KeyError:
            limits = ()
        for j, v in enumerate(limits, start=1):
            rec.log(f"plots/joints/limit_{j}_rad_s", rr.SeriesLines(names=f"joint {j} limit", widths=[1.0]), static=True)
            rec.log(f"plots/joints/limit_{j}_rad_s", rr.Scalars([float(v)]), static=True)
        for state in STATE_CODES:
            rec.log(f"lanes/state/{lane(state)}", rr.SeriesPoints(colors=[STATE_COLOURS[state]], names=state.value,
                                                                  marker_sizes=[4.0]), static=True)

    def frame(self, t: float, left, right, decision, cycle) -> None:
        import cv2

        rr, rec = self.rr, self.rec
        rec.set_time("sim", duration=t)
        k = self.scale
        det = decision.detection
        if det.left_blobs:
            x, y, w, h = det.left_blobs[0].bbox
            rec.log("station/cam_left/image/blob", rr.Boxes2D(mins=[[x * k, y * k]], sizes=[[w * k, h * k]],
                                                             colors=[[255, 160, 0]]))
        else:
            rec.log("station/cam_left/image/blob", rr.Clear(recursive=False))
        if det.xL is not None and self.vision is not None:
            d = self.vision.settings.detection
            row = int(np.floor(det.xL[1] - d.pixel_origin + 0.5))  # the band's centre row, 0-based
            W = left.shape[1]
            rec.log("station/cam_right/image/band", rr.Boxes2D(mins=[[0, (row - d.band_rows) * k]],
                                                              sizes=[[W * k, (2 * d.band_rows + 1) * k]],
                                                              colors=[[80, 160, 255]]))
        else:
            rec.log("station/cam_right/image/band", rr.Clear(recursive=False))
        if self.vision is not None:
            self._reprojection(cycle)
        rec.log("log/thesis", rr.TextLog(THESIS_STATE_TEXT[decision.state]))
        for name, img, c in (("cam_left", left, decision.detection.xL), ("cam_right", right, decision.detection.xR)):
            small = cv2.resize(img, None, fx=self.scale, fy=self.scale, interpolation=cv2.INTER_AREA)
            ok, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, 80])  # libjpeg-turbo: half the time
            rec.log(f"station/{name}/image", rr.EncodedImage(contents=jpeg.tobytes(), media_type="image/jpeg") if ok
                    else rr.Image(small))
            if c is not None:
                rec.log(f"station/{name}/image/centroid", rr.Points2D([[c[0] * self.scale, c[1] * self.scale]], radii=4,
                                                                      colors=[[255, 60, 60]]))
            else:
                rec.log(f"station/{name}/image/centroid", rr.Clear(recursive=False))
        rec.log("plots/state", rr.Scalars([STATE_CODES.get(decision.state, -9)]))
        rec.log(f"lanes/state/{lane(decision.state)}", rr.Scalars([STATE_CODES.get(decision.state, -9)]))
        rec.log("log/vision", rr.TextLog(f"{cycle['state']}; sent {cycle['sent']}"))
        if cycle["raw_mm"] is not None and np.all(np.isfinite(cycle["raw_mm"])):
            p = np.asarray(cycle["raw_mm"]) / 1000.0
            colour = [STATE_COLOURS.get(decision.state, [255, 200, 0])]  # coloured by the vision's state
            rec.log("world/triangulated", rr.Points3D([self.wobj_T.act(p)], radii=0.008, colors=colour))
            rec.log("station/triangulated", rr.Points3D([self.scene.cfg.camL_to_world(p)], radii=0.008, colors=colour))

    def _reprojection(self, cycle) -> None:
        """The true target through the vision's calibration: a second marker beside the detected centroid, so
        that a calibration error shows as the two apart."""
        rr, rec, k = self.rr, self.rec, self.scale
        rig = self.vision.rig
        o = self.vision.settings.detection.pixel_origin
        X = np.asarray(cycle["true_mm"], dtype=float).reshape(3, 1)
        XR = np.asarray(rig.R) @ X + np.asarray(rig.T, dtype=float).reshape(3, 1)
        for name, cam, P in (("cam_left", rig.left, X), ("cam_right", rig.right, XR)):
            if P[2, 0] <= 0:
                continue
            u = cam.project(P)[:, 0] + o
            rec.log(f"station/{name}/image/true_target", rr.Points2D([[u[0] * k, u[1] * k]], radii=3,
                                                                       colors=[[60, 255, 120]]))

    def sample(self, t: float, world, log_) -> None:
        """Every ``every``-th metrics sample: the trails and the target now; the links' poses and the plotted
        series are kept and sent as columns when the recording closes (one call per entity, not per sample)."""
        self._n += 1
        if self._n % self.every:
            return
        rr, rec = self.rr, self.rec
        rec.set_time("sim", duration=t)
        d, m = world.data, world.model
        cols = self._columns
        cols["t"].append(t)
        for n in world.robot.link_names:
            b = m.body(n).id
            cols["links"].setdefault(n, ([], []))
            cols["links"][n][0].append(d.xpos[b].copy())
            cols["links"][n][1].append(d.xmat[b].reshape(3, 3).copy())
        tcp = d.site_xpos[world.tool0].copy()
        self._tcp_path.append(tcp)
        rec.log("world/tcp_path", rr.LineStrips3D([np.array(self._tcp_path)], radii=0.002, colors=[[60, 160, 255]]))
        target = np.asarray(log_.target_mm[-1]) / 1000.0
        rec.log("world/target_equivalent", rr.Points3D([self.wobj_T.act(target)], radii=0.06, colors=[[255, 255, 255]]))
        self._target_path.append(self.wobj_T.act(target))
        rec.log("world/target_path", rr.LineStrips3D([np.array(self._target_path)], radii=0.002, colors=[[255, 255, 255]]))
        rec.log("station/target", rr.Points3D([self.scene.cfg.camL_to_world(target)], radii=0.06, colors=[[255, 255, 255]]))
        e = np.asarray(log_.tcp_wobj_mm[-1]) - np.asarray(log_.target_mm[-1])
        for axis, v in zip("xyz", e):
            cols["series"].setdefault(f"plots/error/{axis}_mm", []).append(float(v))
        for j, v in enumerate(np.abs(np.asarray(log_.qd[-1])), start=1):
            cols["series"].setdefault(f"plots/joints/speed_{j}_rad_s", []).append(float(v))
        if len(cols["t"]) >= self.flush_every:
            self._send_columns()

    def _send_columns(self) -> None:
        rr, rec = self.rr, self.rec
        cols = self._columns
        if not cols["t"]:
            return
        times = [rr.TimeColumn("sim", duration=np.asarray(cols["t"]))]
        for n, (pos, mat) in cols["links"].items():
            rec.send_columns(f"world/robot/{n}", indexes=times,
                             columns=rr.Transform3D.columns(translation=np.asarray(pos), mat3x3=np.asarray(mat)))
        for path, values in cols["series"].items():
            rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=np.asarray(values)))
        self._columns = {"t": [], "links": {}, "series": {}}

    def latency(self, rows: list[dict]) -> None:
        """The latency timeline: for each stage a row (its index, first at the top) with a point at the time
        every frame reached it."""
        from twin.experiment.metrics import STAGES

        rr, rec = self.rr, self.rec
        for i, stage in enumerate(STAGES):
            path = f"lanes/latency/{i:02d}_{stage.replace(' ', '_')}"
            rec.log(path, rr.SeriesPoints(names=stage, marker_sizes=[3.0]), static=True)
            for r in rows:
                rec.set_time("sim", duration=r[stage])
                rec.log(path, rr.Scalars([float(len(STAGES) - i)]))

    def close(self) -> None:
        self._send_columns()
        self.rec.flush()
        self.rec.disconnect()


def plots(out: Path, log_, metrics: dict) -> list[Path]:
    """``tracking_error.png`` and ``paths.png`` (target and TCP, XY and XZ, in Wobj_camera = left camera)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    t = np.array(log_.t)
    tcp = np.array(log_.tcp_wobj_mm)
    target = np.array(log_.target_mm)
    start = metrics.get("movement_start_s")
    files = []
    fig, ax = plt.subplots(figsize=(9, 4.5), dpi=110)
    if start is not None and len(t):
        i0 = int(np.searchsorted(t, start))
        err = (tcp[i0:] - tcp[i0]) - (target[i0:] - target[i0])
        for k, axis in enumerate("XYZ"):
            ax.plot(t[i0:], err[:, k], label=f"{axis}", lw=1)
        ax.plot(t[i0:], np.linalg.norm(err, axis=1), "k", label="|e|", lw=1.5)
        ax.axvline(start, color="grey", ls=":", lw=1)
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("tracking error of displacements (mm)")
    tr = metrics.get("tracking_mm") or {}
    ax.set_title(f"{metrics['scenario']} (seed {metrics['seed']}): RMS {tr.get('rms') or float('nan'):.1f} mm, "
                 f"lag {tr.get('lag_s') or 0:.2f} s")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", ncol=4)
    fig.tight_layout()
    files.append(out / "tracking_error.png")
    fig.savefig(files[-1])
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), dpi=110)
    offset = np.asarray(metrics.get("start_offset_mm") or [0, 0, 0])
    if start is not None and len(t):  # from the start of the movement on
        i0 = int(np.searchsorted(t, start))
        tcp, target = tcp[i0:], target[i0:]
    for ax, (i, j, name) in zip(axes, ((0, 1, "XY"), (0, 2, "XZ"))):
        ax.plot(target[:, i] + offset[i], target[:, j] + offset[j], color="0.5", lw=1.5, label="target + start offset")
        ax.plot(tcp[:, i], tcp[:, j], color="tab:blue", lw=1, label="TCP")
        ax.set_xlabel(f"{name[0]} (mm)")
        ax.set_ylabel(f"{name[1]} (mm)")
        ax.set_title(f"{name} in Wobj_camera (= left camera)")
        ax.set_aspect("equal", adjustable="datalim")
        if name == "XZ":
            ax.invert_yaxis()  # z is depth, down from the arc
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best")
    fig.tight_layout()
    files.append(out / "paths.png")
    fig.savefig(files[-1])
    plt.close(fig)
    return files


def write_atomic(path: Path, text: str) -> None:
    """Write a whole file or nothing: a temporary file beside it, renamed over it. A full disk leaves the
    previous file (or none), never half of one; the error propagates (OSError) for the command to report."""
    import os

    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "x", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_out_dir(out: Path) -> Path:
    """Make the output folder and prove it can be written before a long run: one OSError naming it, now."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / ".twin-write-test", "")
    (out / ".twin-write-test").unlink()
    return out
