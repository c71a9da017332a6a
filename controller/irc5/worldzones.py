"""Controller room (IRC5): World Zones (option 608-1) in the motion supervision — shapes (a box with its sides
along the world's axes, a vertical cylinder, a sphere; the volume inside or outside them), limited zones the
TCP may not enter (WZLimSup) and zones that drive a digital output while the TCP is in them (WZDOSet).

Facts [doc: the RAPID reference manual's WZBoxDef, WZCylDef, WZSphDef, WZLimSup, WZDOSet, WZEnable, WZDisable,
WZFree]: a shape is defined in the world frame (the twin's world is the robot's base [assumed]); ``\\Inside``
makes the volume inside the shape the zone, ``\\Outside`` the volume outside it; a limited zone stops the robot
before its TCP enters; WZDOSet sets its signal to SetValue while the TCP is in the zone (``\\Inside``) or about
to enter it (``\\Before``), and to the other value otherwise; a temporary zone (``\\Temp``) may be disabled,
enabled and freed, a stationary one (``\\Stat``) is always active.

Approximations, each named where it acts: a move whose path would enter a limited zone is refused before it
starts (ERR_WORLDZONE; a controller stops the robot at the boundary), the path checked is the programmed one
(joint moves interpolated in joint space, linear and circular ones along their line or arc; a corner zone's
rounding is not looked at); a WZDOSet signal follows the TCP every `POLL_S` of the controller's time
(``\\Before``: the zone grown by `BEFORE_MM`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: how often the output zones look at the TCP [assumed: a controller supervises every servo cycle]
POLL_S = 0.004
#: ``WZDOSet \\Before``: the signal is set this far from the zone [assumed: "as soon as the robot cannot stop
#: inside it" depends on the speed and the robot's brakes; the twin uses a fixed margin]
BEFORE_MM = 20.0
#: a programmed path is checked at points at most this far apart (mm)
PATH_STEP_MM = 2.0


@dataclass(frozen=True)
class Shape:
    """A volume in the world frame (mm): ``kind`` box (``a`` the low corner, ``b`` the high), cylinder (``a``
    the centre of its base circle, ``r`` the radius, ``h`` the height, up from the base when > 0) or sphere
    (``a`` the centre, ``r``); ``inside`` False makes the zone the volume outside the shape."""

    kind: str
    a: tuple
    b: tuple = (0.0, 0.0, 0.0)
    r: float = 0.0
    h: float = 0.0
    inside: bool = True

    def contains(self, p_mm, grow_mm: float = 0.0) -> bool:
        x, y, z = (float(v) for v in p_mm)
        if self.kind == "box":
            lo = [min(u, v) - grow_mm for u, v in zip(self.a, self.b)]
            hi = [max(u, v) + grow_mm for u, v in zip(self.a, self.b)]
            within = lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]
        elif self.kind == "cylinder":
            z0, z1 = sorted((self.a[2], self.a[2] + self.h))
            within = (math.hypot(x - self.a[0], y - self.a[1]) <= self.r + grow_mm
                      and z0 - grow_mm <= z <= z1 + grow_mm)
        else:
            within = math.dist((x, y, z), self.a) <= self.r + grow_mm
        return within if self.inside else not within

    def describe(self) -> str:
        side = "inside" if self.inside else "outside"
        if self.kind == "box":
            return f"{side} the box {list(self.a)}-{list(self.b)} mm"
        if self.kind == "cylinder":
            return f"{side} the cylinder at {list(self.a)} mm, r {self.r:g}, h {self.h:g}"
        return f"{side} the sphere at {list(self.a)} mm, r {self.r:g}"


@dataclass
class Zone:
    number: int
    name: str  # the wztemporary/wzstationary data's name, for messages
    shape: Shape
    kind: str  # "limit" (WZLimSup) or "output" (WZDOSet)
    stationary: bool
    enabled: bool = True
    before: bool = False  # WZDOSet \Before
    signal: str = ""
    value: float = 1.0
    state: bool | None = None  # output zones: whether the TCP was last seen in it
    owner: str = ""  # the task that installed it


@dataclass
class WorldZones:
    """The controller's world zones; ``set_output(name, value)`` drives a signal (the I/O system's)."""

    zones: dict = field(default_factory=dict)  # number -> Zone
    next_number: int = 1

    def add(self, zone: Zone) -> Zone:
        self.zones[zone.number] = zone
        return zone

    def new_number(self) -> int:
        n = self.next_number
        self.next_number += 1
        return n

    def erase_temporary(self, task: str) -> None:
        """A task's program starts from its main routine: the temporary zones it installed are erased [doc: as
        when a new program is loaded]; stationary ones stay (a controller activates them at power on, from an
        event routine; the twin takes them from wherever the program installs them [assumed])."""
        for n in [n for n, z in self.zones.items() if not z.stationary and z.owner.upper() == task.upper()]:
            del self.zones[n]

    def limits(self) -> list:
        return [z for z in self.zones.values() if z.kind == "limit" and z.enabled]

    def entered(self, points_mm: np.ndarray):
        """The first limited zone a path enters (from outside it) and the point where it does, or None."""
        for z in self.limits():
            was_in = z.shape.contains(points_mm[0])
            for p in points_mm[1:]:
                now_in = z.shape.contains(p)
                if now_in and not was_in:
                    return z, p
                was_in = now_in
        return None

    def poll(self, tcp_mm, set_output) -> None:
        """The output zones' signals for the TCP at ``tcp_mm``: set on entering, reset on leaving."""
        for z in self.zones.values():
            if z.kind != "output" or not z.enabled:
                continue
            inside = z.shape.contains(tcp_mm, BEFORE_MM if z.before else 0.0)
            if inside != z.state:
                z.state = inside
                set_output(z.signal, z.value if inside else (1.0 - z.value))


def path_points(kind: str, p0_mm: np.ndarray, p1_mm: np.ndarray, q0, q1, tcp_of_q, via_mm=None) -> np.ndarray:
    """The programmed path's TCP points (mm): a joint move's joints interpolated (their TCP by ``tcp_of_q``), a
    linear move's line, a circular one's arc through ``via_mm``; points at most `PATH_STEP_MM` apart for a line
    (a joint move: its sweep's length in TCP terms, found by a first coarse pass)."""
    if kind == "joint":
        coarse = np.array([tcp_of_q(q0 + s * (q1 - q0)) for s in np.linspace(0.0, 1.0, 9)])
        length = float(np.sum(np.linalg.norm(np.diff(coarse, axis=0), axis=1)))
        n = max(2, min(2000, int(math.ceil(length / PATH_STEP_MM)) + 1))
        return np.array([tcp_of_q(q0 + s * (q1 - q0)) for s in np.linspace(0.0, 1.0, n)])
    if via_mm is not None:
        from controller.motion import circle_through

        arc = circle_through(p0_mm / 1000.0, via_mm / 1000.0, p1_mm / 1000.0)
        n = max(2, min(2000, int(math.ceil(arc.length * 1000.0 / PATH_STEP_MM)) + 1))
        return np.array([arc.at(f) * 1000.0 for f in np.linspace(0.0, 1.0, n)])
    n = max(2, min(2000, int(math.ceil(float(np.linalg.norm(p1_mm - p0_mm)) / PATH_STEP_MM)) + 1))
    return np.linspace(p0_mm, p1_mm, n)
