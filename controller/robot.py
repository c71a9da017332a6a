"""Controller room: the robot from one description — ``robot.toml`` beside its MJCF.

The kinematics, the emulated controller, the MuJoCo scene, the world and the recorder all take a
`RobotDescription`, so a scenario that names another robot wires it everywhere (or is refused here, with
a message, when the description is missing or does not match its MJCF).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from controller.errors import ModelError

ROBOT_TOML = "robot.toml"


def default_robot_path() -> Path:
    """The shipped IRB 120's description (``assets/irb120/robot.toml`` at the project's top level): in an installed
    wheel it is the package's data (``controller/assets/irb120``, where the build maps it: ``pyproject.toml``),
    found through `importlib.resources` from any folder; in a checkout (an editable install) it is the top-level
    folder beside the package. A wheel installs unpacked, so the resource is a file on disk: the MJCF beside it is
    read by path (MuJoCo and pinocchio take paths)."""
    from importlib.resources import files

    packaged = Path(str(files("controller") / "assets" / "irb120" / ROBOT_TOML))
    if packaged.is_file():
        return packaged
    return Path(str(files("controller"))).parent / "assets" / "irb120" / ROBOT_TOML


@dataclass(frozen=True)
class RobotDescription:
    """What the packages need to know of a robot beyond its MJCF (see ``assets/irb120/robot.toml``)."""

    name: str
    mjcf: Path
    joint_names: tuple[str, ...]
    link_names: tuple[str, ...]
    tool_site: str = "tool0"
    home_keyframe: str = "pHome"
    max_speed_numeric: str = "irb120/max_joint_speed"
    start_joints: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, math.pi / 6, 0.0)

    def __post_init__(self):
        if not Path(self.mjcf).is_file():
            raise ModelError(f"robot {self.name!r}: MJCF {self.mjcf} not found")
        n = len(self.joint_names)
        if n == 0 or len(set(self.joint_names)) != n:
            raise ModelError(f"robot {self.name!r}: joint_names must be distinct names, got {self.joint_names!r}")
        if len(self.start_joints) != n or not all(math.isfinite(float(v)) for v in self.start_joints):
            raise ModelError(f"robot {self.name!r}: start_joints must be {n} finite numbers (rad), "
                             f"got {self.start_joints!r}")
        if not self.link_names:
            raise ModelError(f"robot {self.name!r}: link_names is empty")

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def q_start(self) -> np.ndarray:
        return np.array(self.start_joints, dtype=float)

    def home_joints(self) -> np.ndarray:
        """The joints of the home keyframe, read off the MJCF (no MuJoCo needed)."""
        import xml.etree.ElementTree as ET

        try:
            root = ET.parse(self.mjcf).getroot()
        except (OSError, ET.ParseError) as exc:
            raise ModelError(f"cannot read {self.mjcf}: {exc}") from exc
        for key in root.iter("key"):
            if key.get("name") == self.home_keyframe:
                try:
                    q = np.array([float(v) for v in key.get("qpos", "").split()])
                except ValueError as exc:
                    raise ModelError(f"{self.mjcf}: keyframe {self.home_keyframe!r} has a bad qpos") from exc
                if q.shape != (self.dof,):
                    raise ModelError(f"{self.mjcf}: keyframe {self.home_keyframe!r} has {q.size} values, "
                                     f"expected {self.dof}")
                return q
        raise ModelError(f"{self.mjcf} has no keyframe {self.home_keyframe!r} (robot.toml's home_keyframe)")

    @classmethod
    def load(cls, path: Path | str) -> "RobotDescription":
        """A ``robot.toml``; its ``mjcf`` is relative to the file. Problems are `ModelError`s naming the file."""
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ModelError(f"robot description {p} not found") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ModelError(f"{p} is not a valid TOML file: {exc}") from exc
        allowed = {"name", "mjcf", "joint_names", "link_names", "tool_site", "home_keyframe", "max_speed_numeric",
                   "start_joints"}
        extra = sorted(set(data) - allowed)
        if extra:
            raise ModelError(f"{p}: unknown key(s) {', '.join(extra)}; valid are {', '.join(sorted(allowed))}")
        missing = sorted({"name", "mjcf", "joint_names", "link_names"} - set(data))
        if missing:
            raise ModelError(f"{p}: missing key(s) {', '.join(missing)}")
        try:
            return cls(name=str(data["name"]), mjcf=(p.parent / str(data["mjcf"])).resolve(),
                       joint_names=tuple(str(x) for x in data["joint_names"]),
                       link_names=tuple(str(x) for x in data["link_names"]),
                       **{k: (tuple(float(v) for v in data[k]) if k == "start_joints" else str(data[k]))
                          for k in ("tool_site", "home_keyframe", "max_speed_numeric", "start_joints") if k in data})
        except (TypeError, ValueError) as exc:
            raise ModelError(f"{p}: {exc}") from exc

    @classmethod
    def for_mjcf(cls, mjcf: Path | str | None) -> "RobotDescription":
        """The description of an MJCF: the shipped robot for None, else the ``robot.toml`` beside the file.

        An MJCF without one is refused: the controller's kinematics would otherwise stay the IRB 120's
        while MuJoCo moved another robot.
        """
        if mjcf is None:
            return default_robot()
        m = Path(mjcf).resolve()
        if not m.is_file():
            raise ModelError(f"robot description not found: {m}")
        toml = m.parent / ROBOT_TOML
        if not toml.is_file():
            raise ModelError(f"{m} has no {ROBOT_TOML} beside it: the joint names, tool site and home keyframe "
                             f"must be described for the controller too (see assets/irb120/{ROBOT_TOML})")
        robot = cls.load(toml)
        if robot.mjcf != m:
            raise ModelError(f"{toml} describes {robot.mjcf.name}, not {m.name}")
        return robot


@lru_cache(maxsize=1)
def default_robot() -> RobotDescription:
    return RobotDescription.load(default_robot_path())
