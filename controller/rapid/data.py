"""Controller room: RAPID data values (pose, confdata, robtarget, wobjdata, speeddata, zonedata, tooldata) and Offs.

RAPID speaks mm and quaternions ``[q1, q2, q3, q4] = [w, x, y, z]``; inside, poses are pinocchio `SE3`
in metres. The conversion happens here and nowhere else.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from controller.errors import RapidDataError
from controller.rapid.literals import parse_aggregate

#: RAPID refuses a quaternion whose norm differs from 1 by more than this (ERR_ILLQUAT) [likely value].
QUATERNION_NORM_TOLERANCE = 1e-4


#: 9E+09 marks an unused external axis in RAPID.
EXTAX_UNUSED = 9e9


def _vec(values, n: int, what: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise RapidDataError(f"{what} must be {n} numbers, got {values!r}") from exc
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise RapidDataError(f"{what} must be {n} finite numbers, got {values!r}")
    return out


@dataclass(frozen=True)
class Pose:
    """RAPID ``pose``: translation in mm and a unit quaternion ``[q1..q4] = [w, x, y, z]``."""

    trans: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rot: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "trans", _vec(self.trans, 3, "pose.trans [x, y, z] mm"))
        q = _vec(self.rot, 4, "pose.rot [q1, q2, q3, q4]")
        norm = math.sqrt(sum(v * v for v in q))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            raise RapidDataError(
                f"ERR_ILLQUAT: quaternion {list(q)} has norm {norm:.6f}; RAPID accepts unit quaternions "
                f"(|norm - 1| <= {QUATERNION_NORM_TOLERANCE})"
            )
        # normalise once: a quaternion already unit to 1e-12 is kept as given, so values round-trip exactly
        object.__setattr__(self, "rot", q if abs(norm - 1.0) < 1e-12 else tuple(v / norm for v in q))

    def to_se3(self) -> pin.SE3:
        return pin.SE3(_quat_matrix(self.rot), np.array(self.trans) / 1000.0)

    @classmethod
    def from_se3(cls, T: pin.SE3) -> "Pose":
        q = _matrix_quat(np.array(T.rotation))
        return cls(tuple(np.array(T.translation) * 1000.0), tuple(q))

    def __mul__(self, other: "Pose") -> "Pose":
        return Pose.from_se3(self.to_se3() * other.to_se3())


def _matrix_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix's unit quaternion ``(w, x, y, z)``, canonical (w > 0, or the first non-zero of x, y, z
    positive when w is 0) — pinocchio's conversion: scipy's `Rotation` would cost every command 0.9 s of imports."""
    x, y, z, w = (float(v) for v in pin.Quaternion(R).normalized().coeffs())
    q = (w, x, y, z)
    first = next((v for v in q if v != 0.0), 1.0)
    return tuple(-v for v in q) if first < 0 else q


@functools.lru_cache(maxsize=4096)
def _quat_matrix(rot: tuple[float, float, float, float]) -> np.ndarray:
    """A unit quaternion's rotation matrix (the same few orientations come back every cycle: cached; pinocchio
    copies it into each SE3, so the cached array is never changed)."""
    w, x, y, z = rot
    R = np.array(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix())
    R.setflags(write=False)
    return R


@dataclass(frozen=True)
class ConfData:
    """RAPID ``confdata`` ``[cf1, cf4, cf6, cfx]``: quarter turns of axes 1, 4, 6 and the arm configuration 0..7."""

    cf1: int = 0
    cf4: int = 0
    cf6: int = 0
    cfx: int = 0

    def __post_init__(self):
        vals = _vec((self.cf1, self.cf4, self.cf6, self.cfx), 4, "confdata [cf1, cf4, cf6, cfx]")
        if any(v != int(v) for v in vals) or not 0 <= vals[3] <= 7 or any(abs(v) > 4 for v in vals[:3]):
            raise RapidDataError(
                f"confdata must be whole numbers, cf1/cf4/cf6 in -4..4 and cfx in 0..7, got {list(vals)}")
        for name, v in zip(("cf1", "cf4", "cf6", "cfx"), vals):
            object.__setattr__(self, name, int(v))

    def as_tuple(self) -> tuple[int, int, int, int]:
        return (self.cf1, self.cf4, self.cf6, self.cfx)


@dataclass(frozen=True)
class RobTarget:
    """RAPID ``robtarget``: position (mm), orientation, confdata ``[cf1, cf4, cf6, cfx]``, external axes."""

    trans: tuple[float, float, float]
    rot: tuple[float, float, float, float]
    robconf: tuple[int, int, int, int] = (0, 0, 0, 0)
    extax: tuple[float, ...] = (EXTAX_UNUSED,) * 6

    def __post_init__(self):
        pose = Pose(self.trans, self.rot)
        object.__setattr__(self, "trans", pose.trans)
        object.__setattr__(self, "rot", pose.rot)
        conf = self.robconf.as_tuple() if isinstance(self.robconf, ConfData) else ConfData(*_vec(
            self.robconf, 4, "robconf [cf1, cf4, cf6, cfx]")).as_tuple()
        object.__setattr__(self, "robconf", conf)
        object.__setattr__(self, "extax", _vec(self.extax, 6, "extax"))

    @property
    def pose(self) -> Pose:
        return Pose(self.trans, self.rot)

    @classmethod
    def parse(cls, text: str) -> "RobTarget":
        value = parse_aggregate(text)
        if not (isinstance(value, list) and len(value) == 4):
            raise RapidDataError(f"a robtarget is [trans, rot, robconf, extax], got {text!r}")
        return cls(*value)


@dataclass(frozen=True)
class WobjData:
    """RAPID ``wobjdata``: ``[robhold, ufprog, ufmec, uframe, oframe]``; a target is in ``uframe * oframe``."""

    robhold: bool = False
    ufprog: bool = True
    ufmec: str = ""
    uframe: Pose = field(default_factory=Pose)
    oframe: Pose = field(default_factory=Pose)

    def __post_init__(self):
        for name in ("uframe", "oframe"):
            v = getattr(self, name)
            if not isinstance(v, Pose):
                if not (isinstance(v, (list, tuple)) and len(v) == 2):
                    raise RapidDataError(f"wobjdata.{name} must be a pose [[x, y, z], [q1, q2, q3, q4]], got {v!r}")
                object.__setattr__(self, name, Pose(*v))
        if not isinstance(self.robhold, bool) or not isinstance(self.ufprog, bool):
            raise RapidDataError("wobjdata.robhold and ufprog must be TRUE or FALSE")
        if self.robhold:
            raise RapidDataError("robhold TRUE (robot holds the work object) is not supported by the emulation")

    @property
    def T_base_obj(self) -> pin.SE3:
        """The object frame in the robot base (the world frame of a default installation)."""
        return self.uframe.to_se3() * self.oframe.to_se3()

    def to_base(self, target: RobTarget) -> pin.SE3:
        """Pose of a robtarget given in this work object, in the base (tool0 when the tool is tool0)."""
        return self.T_base_obj * target.pose.to_se3()

    def from_base(self, T_base: pin.SE3, robconf=(0, 0, 0, 0)) -> RobTarget:
        pose = Pose.from_se3(self.T_base_obj.actInv(T_base))
        return RobTarget(pose.trans, pose.rot, tuple(robconf))

    @classmethod
    def parse(cls, text: str) -> "WobjData":
        value = parse_aggregate(text)
        if not (isinstance(value, list) and len(value) == 5):
            raise RapidDataError(f"a wobjdata is [robhold, ufprog, ufmec, uframe, oframe], got {text!r}")
        return cls(*value)


@dataclass(frozen=True)
class SpeedData:
    """RAPID ``speeddata`` ``[v_tcp mm/s, v_ori deg/s, v_leax mm/s, v_reax deg/s]``."""

    v_tcp: float
    v_ori: float = 500.0
    v_leax: float = 5000.0
    v_reax: float = 1000.0

    def __post_init__(self):
        vals = _vec((self.v_tcp, self.v_ori, self.v_leax, self.v_reax), 4, "speeddata")
        if any(v <= 0 for v in vals):
            raise RapidDataError(f"speeddata components must be > 0, got {list(vals)}")
        for name, v in zip(("v_tcp", "v_ori", "v_leax", "v_reax"), vals):
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class ZoneData:
    """RAPID ``zonedata`` ``[finep, pzone_tcp mm, pzone_ori mm, pzone_eax mm, zone_ori deg, zone_leax mm, zone_reax deg]``."""

    finep: bool
    pzone_tcp: float = 0.0
    pzone_ori: float = 0.0
    pzone_eax: float = 0.0
    zone_ori: float = 0.0
    zone_leax: float = 0.0
    zone_reax: float = 0.0

    def __post_init__(self):
        if not isinstance(self.finep, bool):
            raise RapidDataError(f"zonedata.finep must be TRUE or FALSE, got {self.finep!r}")
        vals = _vec((self.pzone_tcp, self.pzone_ori, self.pzone_eax, self.zone_ori, self.zone_leax, self.zone_reax),
                    6, "zonedata sizes")
        if any(v < 0 for v in vals):
            raise RapidDataError(f"zonedata sizes must be >= 0, got {list(vals)}")

    @property
    def is_fine(self) -> bool:
        return self.finep or self.pzone_tcp == 0.0


@dataclass(frozen=True)
class ToolData:
    """RAPID ``tooldata`` reduced to what the emulation uses: robhold and the TCP frame in the flange."""

    robhold: bool = True
    tframe: Pose = field(default_factory=Pose)
    mass_kg: float = 0.001

    def __post_init__(self):
        if not isinstance(self.tframe, Pose):
            raise RapidDataError("tooldata.tframe must be a pose")
        if not self.robhold:
            raise RapidDataError("a stationary tool (robhold FALSE) is not supported by the emulation")
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise RapidDataError(f"tooldata mass must be > 0 kg (RAPID refuses 0), got {self.mass_kg!r}")


def offs(p: RobTarget, x_mm: float, y_mm: float, z_mm: float) -> RobTarget:
    """RAPID ``Offs``: p displaced by (x, y, z) mm in its own work object; rotation and robconf unchanged."""
    d = _vec((x_mm, y_mm, z_mm), 3, "Offs displacement")
    return RobTarget(tuple(a + b for a, b in zip(p.trans, d)), p.rot, p.robconf, p.extax)
