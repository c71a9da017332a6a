"""Twin room (world): the world under the arc, built with MuJoCo's MjSpec from a validated `SceneConfig`.

The robot comes from its description (``assets/irb120/robot.toml`` and the MJCF pinocchio reads); this module adds the
floor, the operator station (an arc holding a left and a right C270-like camera, looking down, and a lamp
above it), the white target ball (a mocap body) and optional white distractors.

The frames (the world is the robot base, targets in the left-camera frame are robot targets in
``Wobj_camera``) are `twin.station.config`'s.

MuJoCo cameras look along -z with y up; OpenCV cameras look along +z with y down. The one conversion
between the two is `mujoco_camera_quat`.
"""

from __future__ import annotations
from dataclasses import dataclass
import mujoco
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation
from controller.robot import RobotDescription
from twin.errors import ConfigError
from twin.station.config import BOARD_BODY, BOARD_MARGIN_M, BOARD_SQUARES, BOARD_SQUARE_M, BOARD_TILE_LIFT_M, CAMERA_NAMES, CV_TO_MUJOCO_CAMERA, OCCLUDER_BODY, SceneConfig, TARGET_BODY, TARGET_GEOM, TagTarget, WOBJ_SITE
from twin.station.optics import C270Optics


# Colours (linear RGB). The floor and the arc stay well below the thesis's 60 % threshold; the target and
# the distractors are white. The robot's white comes from its MJCF.
FLOOR_RGBA = (0.33, 0.33, 0.34, 1.0)


ARC_RGBA = (0.25, 0.27, 0.30, 1.0)


WHITE_RGBA = (1.0, 1.0, 1.0, 1.0)


#: The operator's skin as a grey albedo: light skin's luma is about 0.7-0.8 of white [assumed]. Under the lamp
#: its top renders at about 172 grey levels: above the thesis's threshold (153) with the camera as it comes,
#: below it (184 in rendered levels) with the thesis's brightness 53 / contrast 57 (`twin.station.lens`).
SKIN_GREY = 0.75


#: The hand and forearm holding the target: a capsule level with the ball's centre, from inside the ball
#: (the fingers round it) outwards along the world's +y (the operator's side), radius and length in metres
#: [assumed].
HAND_RADIUS_M, HAND_LENGTH_M = 0.04, 0.38


#: The lamp's specular part. Only glossy materials (`Distractor.glossy`) have a specular coefficient; every
#: other surface of the station is matte, so that this light changes nothing but their highlights.
LAMP_SPECULAR = 0.5


GLOSSY_SPECULAR, GLOSSY_SHININESS = 1.0, 0.5


def mujoco_camera_quat(R_world_cv: np.ndarray) -> np.ndarray:
    """MuJoCo camera quaternion (w, x, y, z) for a camera whose OpenCV axes have world rotation ``R_world_cv``."""
    return Rotation.from_matrix(np.asarray(R_world_cv) @ CV_TO_MUJOCO_CAMERA).as_quat(scalar_first=True)


def _add_camera(spec: mujoco.MjSpec, name: str, T_world_cam: pin.SE3, optics: C270Optics) -> None:
    cam = spec.worldbody.add_camera()
    cam.name = name
    cam.pos = np.array(T_world_cam.translation)
    cam.quat = mujoco_camera_quat(np.array(T_world_cam.rotation))
    # Intrinsics in pixels: with sensor_size equal to the resolution, one length unit is one pixel. MuJoCo
    # puts the principal point at the geometric image centre, which is OpenCV's ((W-1)/2, (H-1)/2).
    cam.resolution = [optics.width_px, optics.height_px]
    cam.sensor_size = [float(optics.width_px), float(optics.height_px)]
    cam.focal_length = [optics.f_px, optics.f_px]
    cam.principal_length = [0.0, 0.0]


def build_spec(cfg: SceneConfig) -> mujoco.MjSpec:
    """The world as an MjSpec (not compiled)."""
    mjcf = cfg.robot().mjcf
    spec = mujoco.MjSpec.from_file(str(mjcf))
    spec.modelname = "irb120_twin"

    vis = spec.visual
    vis.global_.offwidth = max(cfg.optics.width_px, 640)
    vis.global_.offheight = max(cfg.optics.height_px, 480)
    vis.quality.offsamples = 0  # multisampling off: the thesis's blob areas count hard-edged pixels
    # MuJoCo's default tessellation (28 slices) is kept: a finer one costs render time in the software
    # rasteriser and does not move the ball's centroid (the polygon is symmetric); see tests/twin/test_cameras
    vis.headlight.active = 0  # the lamp lights the scene, not the viewer
    vis.headlight.ambient = [0.0, 0.0, 0.0]
    vis.headlight.diffuse = [0.0, 0.0, 0.0]

    white = spec.add_material()
    white.name = "white_target"
    white.rgba = WHITE_RGBA
    white.emission = cfg.white_emission
    white.specular = 0.0
    marker = spec.add_material()
    marker.name = "marker"
    marker.rgba = WHITE_RGBA
    marker.emission = 1.0
    marker.specular = 0.0
    floor_mat = spec.add_material()
    floor_mat.name = "floor"
    floor_mat.rgba = FLOOR_RGBA
    floor_mat.specular = 0.0
    floor_mat.shininess = 0.0

    matte = spec.add_material()
    matte.name = "matte_arc"
    matte.rgba = ARC_RGBA
    matte.specular = 0.0
    skin = spec.add_material()
    skin.name = "skin"
    skin.rgba = [SKIN_GREY, SKIN_GREY, SKIN_GREY, 1.0]
    skin.specular = 0.0
    for m in spec.materials:  # the robot's own materials, if its MJCF has any, stay as matte as its geoms
        if m.name not in ("white_target", "marker", "floor", "matte_arc", "skin"):
            m.specular = 0.0
    for g in spec.geoms:  # the robot's geoms without a material take MuJoCo's default specular (0.5): matte
        if not g.material:
            _matte(spec, g)

    world = spec.worldbody
    floor = world.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [6.0, 6.0, 0.05]
    floor.material = "floor"

    # The arc: two posts and a beam, beside the field of view (the beam is above the cameras).
    h = cfg.arc_height_mm / 1000.0
    ex = np.array(cfg.T_world_drawnL.rotation)[:, 0]  # the baseline direction in the world (as drawn)
    drawn_R = cfg.T_world_drawnL * cfg.T_drawnL_drawnR
    centre = (np.array(cfg.T_world_drawnL.translation) + np.array(drawn_R.translation)) / 2.0
    centre[2] = 0.0
    half_span = 1.4
    for side, sign in (("left", -1.0), ("right", 1.0)):
        post = world.add_geom()
        post.name = f"arc_post_{side}"
        post.type = mujoco.mjtGeom.mjGEOM_BOX
        post.size = [0.03, 0.03, (h + 0.08) / 2.0]
        post.pos = centre + sign * half_span * ex + np.array([0.0, 0.0, (h + 0.08) / 2.0])
        post.material = "matte_arc"
        post.contype = post.conaffinity = 0
    beam = world.add_geom()
    beam.name = "arc_beam"
    beam.type = mujoco.mjtGeom.mjGEOM_BOX
    beam.size = [0.04, 0.04, 0.0]
    beam.fromto = np.concatenate([centre - half_span * ex, centre + half_span * ex]) + np.array([0, 0, h + 0.08] * 2)
    beam.material = "matte_arc"
    beam.contype = beam.conaffinity = 0

    _add_camera(spec, CAMERA_NAMES[0], cfg.T_world_camL, cfg.optics)
    _add_camera(spec, CAMERA_NAMES[1], cfg.T_world_camR, cfg.optics)

    lamp = world.add_light()
    lamp.name = "lamp"
    lamp.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    lamp.pos = np.array(cfg.T_world_drawnL.translation) + np.array([0.0, 0.0, cfg.lamp_above_arc_mm / 1000.0])
    lamp.dir = [0.0, 0.0, -1.0]
    lamp.diffuse = [0.6, 0.6, 0.6]
    lamp.ambient = [0.3, 0.3, 0.3]
    lamp.specular = [LAMP_SPECULAR] * 3
    lamp.castshadow = False

    wobj = world.add_site()
    wobj.name = WOBJ_SITE
    T_wobj = cfg.wobj_camera().T_base_obj
    wobj.pos = np.array(T_wobj.translation)
    wobj.quat = Rotation.from_matrix(np.array(T_wobj.rotation)).as_quat(scalar_first=True)
    wobj.size = [0.02, 0.02, 0.02]
    wobj.group = 4

    target = world.add_body()
    target.name = TARGET_BODY
    target.mocap = True
    target.pos = cfg.camL_to_world(np.array(cfg.target_start_mm) / 1000.0)
    if cfg.target == "tag":
        _add_tag(spec, target, cfg.tag, cfg.white_emission)
        if cfg.occluder:
            _add_occluder(spec)
    else:
        ball = target.add_geom()
        ball.name = TARGET_GEOM
        ball.type = mujoco.mjtGeom.mjGEOM_SPHERE
        ball.size = [cfg.target_diameter_mm / 2000.0, 0.0, 0.0]
        ball.material = "white_target"
        ball.contype = ball.conaffinity = 0
    if cfg.operator_hand and cfg.target == "ball":
        r = cfg.target_diameter_mm / 2000.0
        hand = target.add_geom()
        hand.name = "operator_hand"
        hand.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        hand.size = [HAND_RADIUS_M, 0.0, 0.0]
        # level with the ball's centre, in the world's +y, its rounded end inside the ball's outline
        hand.fromto = [0.0, 0.5 * r + HAND_RADIUS_M, 0.0, 0.0, r + HAND_LENGTH_M - HAND_RADIUS_M, 0.0]
        hand.material = "skin"
        hand.contype = hand.conaffinity = 0

    if cfg.calibration_board:
        _add_board(spec)

    for i, d in enumerate(cfg.distractors):
        body = world.add_body()
        body.name = f"distractor_{i}"
        body.pos = cfg.camL_to_world(np.array(d.pos_camL_mm) / 1000.0)
        g = body.add_geom()
        g.name = f"distractor_{i}_geom"
        half = d.size_mm / 2000.0
        if d.shape == "sphere":
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.size = [half, 0.0, 0.0]
        elif d.shape == "patch":
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [half, half, 0.001]
        else:
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [half, half, half]
        if d.marker:
            g.material = "marker"
        elif d.grey == 1.0 and not d.glossy:
            g.material = "white_target"
        else:
            m = spec.add_material()
            m.name = f"distractor_{i}_material"
            m.rgba = [d.grey, d.grey, d.grey, 1.0]
            m.emission = cfg.white_emission if d.grey == 1.0 else 0.0  # white things glow as the target does
            m.specular, m.shininess = (GLOSSY_SPECULAR, GLOSSY_SHININESS) if d.glossy else (0.0, 0.0)
            g.material = m.name
        g.contype = g.conaffinity = 0
    return spec


def _plain(spec: mujoco.MjSpec, name: str, rgba) -> str:
    """A matte material of one colour (MuJoCo's default material is specular 0.5)."""
    m = spec.add_material()
    m.name = name
    m.rgba = list(rgba)
    m.specular = 0.0
    return name


def _matte(spec: mujoco.MjSpec, g) -> None:
    """Give a geom without a material a matte one of its own colour (it renders the same, without highlight)."""
    name = f"matte_{len(spec.materials)}"
    _plain(spec, name, g.rgba)
    g.material = name


#: The tag's black modules stand this far off the plate's face (no depth fight with the white under them), and the
#: plate is this thick behind its face (m) [assumed: a printed sheet on a board].
TAG_LIFT_M, TAG_PLATE_M = 0.0003, 0.004
#: The occluding hand: a box (half sides, m) of skin grey, held this far in front of the tag's face.
OCCLUDER_HALF_M, OCCLUDER_GAP_M = (0.045, 0.06, 0.012), 0.03


def _add_tag(spec: mujoco.MjSpec, body, tag: TagTarget, emission: float) -> None:
    """The marker plate on the target body: its origin is the tag's centre on its face, x right and y up in the
    printed image, z out of the face; each row's run of black modules is one thin box."""
    white = _plain(spec, "tag_white", (0.92, 0.92, 0.92, 1.0))
    spec.material(white).emission = emission
    black = _plain(spec, "tag_black", (0.03, 0.03, 0.03, 1.0))
    s = tag.size_mm / 1000.0
    half = s / 2.0 + tag.margin_mm / 1000.0
    plate = body.add_geom()
    plate.name = "tag_plate"
    plate.type = mujoco.mjtGeom.mjGEOM_BOX
    plate.size = [half, half, TAG_PLATE_M / 2.0]
    plate.pos = [0.0, 0.0, -TAG_PLATE_M / 2.0]
    plate.material = white
    plate.contype = plate.conaffinity = 0
    cells = tag.cells()
    n = cells.shape[0]
    m = s / n
    for r in range(n):
        c = 0
        while c < n:
            if not cells[r, c]:
                c += 1
                continue
            c0 = c
            while c < n and cells[r, c]:
                c += 1
            g = body.add_geom()
            g.name = f"tag_run_{r}_{c0}"
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = [(c - c0) * m / 2.0, m / 2.0, TAG_LIFT_M / 2.0]
            g.pos = [-s / 2.0 + (c0 + c) * m / 2.0, s / 2.0 - (r + 0.5) * m, TAG_LIFT_M / 2.0]
            g.material = black
            g.contype = g.conaffinity = 0


def _add_occluder(spec: mujoco.MjSpec) -> None:
    body = spec.worldbody.add_body()
    body.name = OCCLUDER_BODY
    body.mocap = True
    body.pos = [0.0, 0.0, -5.0]  # out of sight until the operator's schedule puts it over the tag
    g = body.add_geom()
    g.name = "occluder_hand"
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = list(OCCLUDER_HALF_M)
    g.material = "skin"
    g.contype = g.conaffinity = 0


def _add_board(spec: mujoco.MjSpec) -> None:
    """A white plate with 50 black tiles on its +z face: the body origin is the board's centre, on the face."""
    _plain(spec, "board_black", (0.04, 0.04, 0.04, 1.0))
    body = spec.worldbody.add_body()
    body.name = BOARD_BODY
    body.mocap = True
    body.pos = [0.0, 0.0, -5.0]  # out of sight until posed
    half = BOARD_SQUARES * BOARD_SQUARE_M / 2.0
    plate = body.add_geom()
    plate.name = "calib_board_plate"
    plate.type = mujoco.mjtGeom.mjGEOM_BOX
    plate.size = [half + BOARD_MARGIN_M, half + BOARD_MARGIN_M, 0.005]
    plate.pos = [0.0, 0.0, -0.005]
    plate.material = _plain(spec, "board_white", (0.92, 0.92, 0.92, 1.0))
    plate.contype = plate.conaffinity = 0
    for i in range(BOARD_SQUARES):
        for j in range(BOARD_SQUARES):
            if (i + j) % 2:
                continue
            tile = body.add_geom()
            tile.name = f"calib_board_tile_{i}_{j}"
            tile.type = mujoco.mjtGeom.mjGEOM_BOX
            tile.size = [BOARD_SQUARE_M / 2.0, BOARD_SQUARE_M / 2.0, BOARD_TILE_LIFT_M / 2.0]
            tile.pos = [-half + (i + 0.5) * BOARD_SQUARE_M, -half + (j + 0.5) * BOARD_SQUARE_M, BOARD_TILE_LIFT_M / 2.0]
            tile.material = "board_black"
            tile.contype = tile.conaffinity = 0


@dataclass
class Scene:
    """A compiled world: the config, the spec, the model and a data instance at the robot's home keyframe."""

    cfg: SceneConfig
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    robot: RobotDescription

    @classmethod
    def build(cls, cfg: SceneConfig | None = None) -> "Scene":
        cfg = cfg or SceneConfig()
        spec = build_spec(cfg)
        try:
            model = spec.compile()
        except ValueError as exc:
            raise ConfigError(f"the scene does not compile: {exc}") from exc
        robot = cfg.robot()
        try:
            model.key(robot.home_keyframe)
        except KeyError:
            raise ConfigError(f"{robot.mjcf.name} has no keyframe {robot.home_keyframe!r} (robot.toml's home_keyframe)") from None
        scene = cls(cfg, spec, model, mujoco.MjData(model), robot)
        scene.reset()
        return scene

    def reset(self) -> None:
        """The data as `build` leaves it: the robot's home keyframe, the target at its start, `mj_forward`
        (MuJoCo's reset clears every part of the data, so a run on a reset scene is a run on a new one, bit for
        bit: `twin.world.kept`)."""
        model, data = self.model, self.data
        mujoco.mj_resetDataKeyframe(model, data, model.key(self.robot.home_keyframe).id)
        data.mocap_pos[model.body(TARGET_BODY).mocapid[0]] = self.cfg.camL_to_world(
            np.array(self.cfg.target_start_mm) / 1000.0)
        mujoco.mj_forward(model, data)

    @property
    def q_home(self) -> np.ndarray:
        """The robot's joints in its home keyframe (pHome for the IRB 120)."""
        return self.model.key(self.robot.home_keyframe).qpos[self.qpos_adr].copy()

    @property
    def qpos_adr(self) -> np.ndarray:
        return np.array([self.model.joint(n).qposadr[0] for n in self.robot.joint_names])

    def set_target(self, p_camL_m: np.ndarray) -> None:
        """Put the target ball's centre at a point of the left-camera frame (metres)."""
        self.data.mocap_pos[self.model.body(TARGET_BODY).mocapid[0]] = self.cfg.camL_to_world(p_camL_m)
        mujoco.mj_kinematics(self.model, self.data)

    def set_target_pose(self, p_camL_m: np.ndarray, R_camL_target: np.ndarray | None = None) -> None:
        """Put the target (its centre; the tag's on its face) at a point of the left-camera frame (metres), turned by
        ``R_camL_target`` (target -> left camera; None keeps the body's rotation)."""
        mid = self.model.body(TARGET_BODY).mocapid[0]
        self.data.mocap_pos[mid] = self.cfg.camL_to_world(p_camL_m)
        if R_camL_target is not None:
            R_world_camL = self.cfg._drawnL_in_world[0]
            self.data.mocap_quat[mid] = Rotation.from_matrix(R_world_camL @ np.asarray(R_camL_target)).as_quat(
                scalar_first=True)
        mujoco.mj_kinematics(self.model, self.data)

    def set_occluder(self, p_camL_m: np.ndarray | None, R_camL: np.ndarray | None = None) -> None:
        """Put the occluding hand's centre at a point of the left-camera frame (None: out of sight)."""
        mid = self.model.body(OCCLUDER_BODY).mocapid[0]
        if p_camL_m is None:
            self.data.mocap_pos[mid] = [0.0, 0.0, -5.0]
        else:
            self.data.mocap_pos[mid] = self.cfg.camL_to_world(p_camL_m)
            R = np.eye(3) if R_camL is None else np.asarray(R_camL)
            self.data.mocap_quat[mid] = Rotation.from_matrix(self.cfg._drawnL_in_world[0] @ R).as_quat(scalar_first=True)
        mujoco.mj_kinematics(self.model, self.data)

    def set_board(self, T_camL_board) -> None:
        """Pose the calibration board (pinocchio SE3, board in the left-camera frame)."""
        if not self.cfg.calibration_board:
            raise ConfigError("this scene has no calibration board (SceneConfig(calibration_board=True))")
        T = self.cfg.T_world_camL * T_camL_board
        mid = self.model.body(BOARD_BODY).mocapid[0]
        self.data.mocap_pos[mid] = np.array(T.translation)
        self.data.mocap_quat[mid] = Rotation.from_matrix(np.array(T.rotation)).as_quat(scalar_first=True)
        mujoco.mj_kinematics(self.model, self.data)

    def to_xml(self) -> str:
        return self.spec.to_xml()

    def robot_geom_ids(self) -> np.ndarray:
        """Geoms of the robot's bodies (its description's link_names: base_link and link_1..link_6)."""
        names = set(self.robot.link_names)
        bodies = {self.model.body(n).id for n in names}
        return np.array([g for g in range(self.model.ngeom) if self.model.geom_bodyid[g] in bodies])


def mujoco_warnings(data: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters that are not zero, by name (empty when the simulation is clean)."""
    names = [mujoco.mjtWarning(i).name for i in range(len(data.warning))]
    return {n: int(w.number) for n, w in zip(names, data.warning) if w.number}
