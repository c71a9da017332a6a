"""Twin room (station, no MuJoCo): what fixes the world — `SceneConfig` (arc, baseline, toe-in, station
offset, optics, target, distractors, robot description), its frames, and the names the world uses.

Frames. The world is the robot base. The thesis defines ``Wobj_camera`` so that it coincides with the left
camera frame (OpenCV/Bouguet axes: x right, y down, z along the optical axis); that work object is placed
over the robot, 2000 mm up. The twin keeps that work object for the controller and moves the *physical*
station by ``station_offset_mm`` (default: beside the cell, so the cameras do not see the robot). Targets
are therefore expressed in the left-camera frame, and the same numbers are robot targets in
``Wobj_camera``: exactly the thesis's equivalence. ``station_offset_mm = (0, 0, 0)`` puts the arc over the
robot, for studying the white robot as a distractor.
"""

from __future__ import annotations

from typing import TYPE_CHECKING
import functools
import math
from dataclasses import dataclass, field
import numpy as np
import pinocchio as pin
from controller.programs.thesis_data import THESIS_WOBJ_CAMERA
from controller.rapid import Pose, WobjData
from twin.errors import ConfigError, unknown_name
from twin.station.mounting import MountingErrors
from twin.station.optics import C270Optics

if TYPE_CHECKING:
    from controller.robot import RobotDescription


#: OpenCV camera axes expressed in MuJoCo camera axes (and back): flip y and z.
CV_TO_MUJOCO_CAMERA = np.diag([1.0, -1.0, -1.0])


CAMERA_NAMES = ("cam_left", "cam_right")


TARGET_BODY = "target"


TARGET_GEOM = "target_ball"


#: What the operator holds: the thesis's white ball (position), or a plate with a fiducial marker (issue 26:
#: position and orientation).
TARGET_KINDS = ("ball", "tag")


#: The body of the hand that covers part of the tag in the occlusion scenario (a mocap body, out of sight otherwise).
OCCLUDER_BODY = "occluder"


@dataclass(frozen=True)
class TagTarget:
    """The pose target: a marker (`vision.markers.MarkerSpec`'s families) printed on a white plate. The tag's frame
    is the plate's: x right and y up in the printed image, z out of its face; the body's origin is the tag's centre
    on its face. Defaults [issue 26]: AprilTag 36h11, id 0, 150 mm."""

    family: str = "apriltag_36h11"  # or an ArUco dictionary, or a ChArUco board (charuco_5x5_100, ...)
    tag_id: int = 0
    size_mm: float = 150.0  # the black square's side (a ChArUco board: the board's side)
    margin_mm: float = 30.0  # white plate beyond the black square, each side (at least the one-module quiet zone)
    board_squares: int = 5  # a ChArUco board's squares a side

    def __post_init__(self):
        from vision.markers import MarkerError

        try:
            spec = self.spec()
        except MarkerError as exc:
            raise ConfigError(f"scene tag: {exc}") from None
        module = self.size_mm / spec.modules()
        if not (np.isfinite(self.margin_mm) and module <= self.margin_mm <= 500.0):
            raise ConfigError(f"scene tag margin_mm must be in [{module:.1f}, 500] mm (at least one module of the "
                              f"tag, its quiet zone), got {self.margin_mm!r}")

    def spec(self, refine: str = "subpix"):
        from vision.markers import MarkerSpec

        return MarkerSpec(self.family, int(self.tag_id), float(self.size_mm), refine, int(self.board_squares))

    def cells(self) -> np.ndarray:
        """The target's modules as a boolean grid, True where black, row 0 at the top (+y), border included."""
        spec = self.spec()
        n = spec.modules()
        return np.asarray(spec.image(n, border_px=0)) < 128


WOBJ_SITE = "wobj_camera"


def _finite(values, n: int, what: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{what} must be {n} numbers, got {values!r}") from exc
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise ConfigError(f"{what} must be {n} finite numbers, got {values!r}")
    return out


#: Distractor shapes: a sphere (size = diameter), a cube (size = edge), a patch (a flat square of edge size,
#: 2 mm thick, lying level: a sheet, a table top, a lighter region of the background).
DISTRACTOR_SHAPES = ("sphere", "box", "patch")


@dataclass(frozen=True)
class Distractor:
    """An object at ``pos_camL_mm`` (left-camera frame) that is not the target: white by default.

    ``grey`` is its albedo (1 white, 0.75 a light grey that the thesis's camera settings remove, 0 black);
    ``glossy`` gives it a specular highlight under the lamp; ``marker`` makes it self-luminous (uniform full
    white, no shading), as a calibration marker."""

    pos_camL_mm: tuple[float, float, float]
    size_mm: float = 120.0
    shape: str = "sphere"
    marker: bool = False
    grey: float = 1.0
    glossy: bool = False

    def __post_init__(self):
        object.__setattr__(self, "pos_camL_mm", _finite(self.pos_camL_mm, 3, "distractor position"))
        if self.shape not in DISTRACTOR_SHAPES:
            raise unknown_name("distractor shape", str(self.shape), DISTRACTOR_SHAPES)
        if not 1.0 <= float(self.size_mm) <= 2000.0:
            raise ConfigError(f"distractor size_mm must be in [1, 2000] mm, got {self.size_mm!r}")
        if not (isinstance(self.grey, (int, float)) and 0.0 <= float(self.grey) <= 1.0):
            raise ConfigError(f"distractor grey (albedo) must be in [0, 1], got {self.grey!r}")
        for name in ("marker", "glossy"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"distractor {name} must be true or false, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class SceneConfig:
    """Everything that fixes the world. Defaults are the thesis's station (section 2.7.2)."""

    arc_height_mm: float = 2000.0  # thesis 2.7.2.1: arc height 2000 mm
    baseline_mm: float = 70.0  # thesis 2.7.2.1: baseline 70 mm
    toe_in_deg: float = 0.0  # thesis: standard (parallel) configuration
    station_offset_mm: tuple[float, float, float] = (-2500.0, 0.0, 0.0)  # twin: beside the cell
    optics: C270Optics = field(default_factory=C270Optics)
    target_diameter_mm: float = 120.0  # twin: > 4000 px of image area from 1.1 to 2.0 m depth
    target_start_mm: tuple[float, float, float] = (-220.0, 175.0, 1500.0)  # thesis initial point (camL)
    distractors: tuple[Distractor, ...] = ()
    lamp_above_arc_mm: float = 500.0
    # The white target's self-illumination (MuJoCo emission), standing for white's high albedo under the
    # bright-field lamp (section 2.7.3): its unlit side renders at 255 x (0.3 ambient + 0.5) = 204 grey
    # levels, above the 184 that pass the thesis's camera settings, so the whole silhouette is white [assumed].
    # Issue 11's runs used 0.4 (178: the unlit side fell below the threshold once the settings darken).
    white_emission: float = 0.5
    calibration_board: bool = False  # the thesis's 1 x 1 m, 10 x 10 squares board, as a mocap body
    wobj_literal: str = THESIS_WOBJ_CAMERA  # RAPID Wobj_camera of appendix B
    mjcf: str | None = None  # robot description (an MJCF with robot.toml beside it); None = the shipped IRB 120
    mounting: MountingErrors = field(default_factory=MountingErrors)  # the cameras' real poses on the arc
    operator_hand: bool = False  # the operator's hand and forearm holding the target from the side (twin)
    target: str = "ball"  # TARGET_KINDS: the thesis's ball, or the marker plate `tag` (issue 26)
    tag: TagTarget = field(default_factory=TagTarget)
    occluder: bool = False  # a hand that can cover part of the tag (the operator's occlusion schedule places it)

    def __post_init__(self):
        if not 300.0 <= float(self.arc_height_mm) <= 6000.0:
            raise ConfigError(f"arc_height_mm must be in [300, 6000] mm, got {self.arc_height_mm!r}")
        if not 1.0 <= float(self.baseline_mm) <= 2000.0:
            raise ConfigError(f"baseline_mm must be in [1, 2000] mm, got {self.baseline_mm!r}")
        if not 0.0 <= float(self.toe_in_deg) <= 45.0:
            raise ConfigError(f"toe_in_deg must be in [0, 45] degrees, got {self.toe_in_deg!r}")
        if not 10.0 <= float(self.target_diameter_mm) <= 1000.0:
            raise ConfigError(f"target_diameter_mm must be in [10, 1000] mm, got {self.target_diameter_mm!r}")
        if not 0.0 <= float(self.white_emission) <= 1.0:
            raise ConfigError(f"white_emission must be in [0, 1], got {self.white_emission!r}")
        if not 0.0 < float(self.lamp_above_arc_mm) <= 5000.0:
            raise ConfigError(f"lamp_above_arc_mm must be in (0, 5000] mm, got {self.lamp_above_arc_mm!r}")
        object.__setattr__(self, "station_offset_mm", _finite(self.station_offset_mm, 3, "station_offset_mm"))
        object.__setattr__(self, "target_start_mm", _finite(self.target_start_mm, 3, "target_start_mm"))
        if not isinstance(self.mounting, MountingErrors):
            raise ConfigError(f"mounting must be MountingErrors, got {type(self.mounting).__name__}")
        if not isinstance(self.optics, C270Optics):
            raise ConfigError(f"optics must be a C270Optics, got {type(self.optics).__name__}")
        if not isinstance(self.operator_hand, bool):
            raise ConfigError(f"operator_hand must be true or false, got {self.operator_hand!r}")
        if self.target not in TARGET_KINDS:
            raise unknown_name("scene target", str(self.target), TARGET_KINDS)
        if not isinstance(self.tag, TagTarget):
            raise ConfigError(f"tag must be a TagTarget, got {type(self.tag).__name__}")
        if self.occluder and self.target != "tag":
            raise ConfigError("scene occluder covers part of a tag: set target = \"tag\" or drop occluder")
        object.__setattr__(self, "distractors", tuple(self.distractors))
        for d in self.distractors:
            if not isinstance(d, Distractor):
                raise ConfigError(f"distractors must be Distractor values, got {d!r}")
        WobjData.parse(self.wobj_literal)  # raises on a malformed literal

    def robot(self) -> "RobotDescription":
        """The robot's description (`controller.robot`): wired to the scene, the kinematics and the controller."""
        from controller.errors import ModelError
        from controller.robot import RobotDescription

        try:
            return RobotDescription.for_mjcf(self.mjcf)
        except ModelError as exc:
            raise ConfigError(f"scene mjcf: {exc}") from exc

    # ------------------------------------------------------------------ frames
    def wobj_camera(self) -> WobjData:
        """``Wobj_camera`` for this station: the RAPID literal with its object frame following the left camera.

        With the default arc (2000 mm, no toe-in) this is exactly the thesis's wobjdata. A different arc
        height moves the object frame to that height, and toe-in turns it with the left camera, so that
        the work object stays equivalent to the left camera frame as the thesis intends.
        """
        w = WobjData.parse(self.wobj_literal)
        rot = w.oframe.rot
        if self.toe_in_deg:
            half = math.radians(self.toe_in_deg) / 2.0
            rot = (Pose(rot=rot) * Pose(rot=(math.cos(half), 0.0, math.sin(half), 0.0))).rot
        oframe = Pose((w.oframe.trans[0], w.oframe.trans[1], float(self.arc_height_mm)), rot)
        return WobjData(w.robhold, w.ufprog, w.ufmec, w.uframe, oframe)

    @property
    def T_world_station(self) -> pin.SE3:
        return pin.SE3(np.eye(3), np.array(self.station_offset_mm) / 1000.0)

    @property
    def T_world_drawnL(self) -> pin.SE3:
        """The left camera as drawn (OpenCV axes) in the world: the station's frame, ``Wobj_camera``'s
        equivalent. Targets, the operator and the metrics speak this frame ("the left-camera frame")."""
        return self.T_world_station * self.wobj_camera().T_base_obj

    @property
    def T_drawnL_drawnR(self) -> pin.SE3:
        """The right camera as drawn, in the drawn left one: the baseline along x, toe-in turning both inward."""
        toe = math.radians(self.toe_in_deg)
        T_camL_arc = pin.SE3(pin.utils.rotate("y", -toe), np.zeros(3))  # undo the left camera's toe-in
        T_arc_camR = pin.SE3(pin.utils.rotate("y", -toe), np.array([self.baseline_mm / 1000.0, 0.0, 0.0]))
        return T_camL_arc * T_arc_camR

    @property
    def T_world_camL(self) -> pin.SE3:
        """The real left camera (OpenCV axes) in the world: as drawn, with its mounting error."""
        if self.mounting.is_none:
            return self.T_world_drawnL
        return self.T_world_drawnL * self.mounting.poses()[0]

    @property
    def T_camL_camR(self) -> pin.SE3:
        """The real right camera in the real left one (what a stereo calibration measures)."""
        if self.mounting.is_none:
            return self.T_drawnL_drawnR
        ML, MR = self.mounting.poses()
        return ML.inverse() * self.T_drawnL_drawnR * MR

    @property
    def T_world_camR(self) -> pin.SE3:
        if self.mounting.is_none:
            return self.T_world_drawnL * self.T_drawnL_drawnR
        return self.T_world_drawnL * self.T_drawnL_drawnR * self.mounting.poses()[1]

    @property
    def T_drawnL_camL(self) -> pin.SE3:
        """The real left camera in the drawn one (its mounting error)."""
        return self.mounting.poses()[0]

    @functools.cached_property
    def _drawnL_in_world(self) -> tuple[np.ndarray, np.ndarray]:
        """`T_world_drawnL` as a read-only rotation and translation, made once per configuration (the pose parses
        the work object's RAPID literal: ~0.1 ms, and the target is placed twice a frame)."""
        T = self.T_world_drawnL
        R, t = np.array(T.rotation), np.array(T.translation)
        R.setflags(write=False)
        t.setflags(write=False)
        return R, t

    def camL_to_world(self, p_camL_m: np.ndarray) -> np.ndarray:
        """Points (3,) or (N, 3) in the left-camera frame as drawn (the station's), metres, to world metres."""
        R, t = self._drawnL_in_world
        p = np.atleast_2d(np.asarray(p_camL_m, dtype=float))
        out = p @ R.T + t  # the same arithmetic as ever: the frozen runs stay bit for bit
        return out[0] if np.ndim(p_camL_m) == 1 else out


BOARD_BODY = "calib_board"


#: The thesis's board (section 2.4.3): 1 x 1 m, 10 x 10 squares of 100 mm, so 9 x 9 inner corners.
BOARD_SQUARES = 10


BOARD_SQUARE_M = 0.100


BOARD_MARGIN_M = 0.08


BOARD_TILE_LIFT_M = 0.0005


def board_corners_board_frame() -> np.ndarray:
    """The 9 x 9 inner corners (81 x 3, m) in the board body's frame, row-major, on the tiles' top face."""
    n = BOARD_SQUARES - 1
    half = BOARD_SQUARES * BOARD_SQUARE_M / 2.0
    ij = np.array([(i, j) for j in range(n) for i in range(n)], dtype=float)
    return np.column_stack([-half + (ij[:, 0] + 1) * BOARD_SQUARE_M, -half + (ij[:, 1] + 1) * BOARD_SQUARE_M,
                            np.full(len(ij), BOARD_TILE_LIFT_M)])
