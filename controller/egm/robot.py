"""Controller room (EGM): the robot's side of Externally Guided Motion — position guidance with joint or pose
targets over UDP, as the RAPID instructions EGMSetupUC / EGMActJoint / EGMActPose / EGMRunJoint / EGMRunPose
drive it.

Every `CYCLE_S` (4 ms, 250 Hz) of the controller's clock, while an EGMRun instruction runs, `EgmSession.cycle`:

1. reads the datagrams the sensor sent (only from the configured sensor's address; a datagram that does not
   parse, has the wrong number of joints or non-finite values is an event, and the last good target stays);
2. turns the newest target into joints (a pose target through the inverse kinematics, nearest the current
   joints), clamps it to the joint limits (an event when it had to);
3. passes it through the controller's first-order low-pass filter (\\LpFilter, Hz) and a rate limit at the
   joints' maximum speeds: the servo reference;
4. sends `EgmRobot` to the sensor: header (seqno, tm in ms, MSGTYPE_DATA), feedBack (measured joints in
   degrees, the TCP in the work object in mm and a unit quaternion), planned (the reference), motor state,
   MCI state, convergence flag, RAPID execution state, utilisation.

The instruction ends when the convergence criteria (each joint or pose component within its egm_minmax of the
target) hold for \\CondTime s, or with ERR_UDPUC_COMM when the sensor has been silent for \\CommTimeout s.
Numbers the manuals leave open are tagged [assumed].
"""

from __future__ import annotations

import math
import select
import socket
import time
from dataclasses import dataclass, field

import numpy as np

from controller.irc5.controller import RapidError, Wait
from controller.irc5.events import EventCode
from controller.rapid.data import Pose

CYCLE_S = 0.004  # EgmRobot every 4 ms [doc]
DEFAULT_LP_HZ = 20.0  # \LpFilter's default [assumed]
DEFAULT_COMM_TIMEOUT_S = 1.0  # EGMSetupUC \CommTimeout's default [assumed]
#: A cycle late by more than this many periods (a host that stalled) restarts the schedule instead of catching up.
MAX_CATCH_UP_CYCLES = 5


def next_cycle(t_prev: float, now: float) -> float:
    """The next cycle's time on the controller's 4 ms grid (``t_prev + CYCLE_S``), not ``now + CYCLE_S``: the time
    a cycle takes never stretches the period (on the wall clock, 1 ms of work a cycle made 200 Hz of 250). A cycle
    that comes late runs at once; past `MAX_CATCH_UP_CYCLES` periods late the grid restarts from now. In
    simulated time ``now`` is always ``t_prev + CYCLE_S`` and nothing changes."""
    t = t_prev + CYCLE_S
    if now - t > MAX_CATCH_UP_CYCLES * CYCLE_S:
        return now + CYCLE_S
    return t


MAX_DATAGRAMS_PER_CYCLE = 1000  # a burst beyond this is drained, counted and reported [assumed]
#: datagrams drained unread after a burst, at most, in one cycle (the rest waits for the next cycle) [twin's bound]
MAX_DRAIN_PER_CYCLE = 256
MAX_PATH_CORR_MM = 100.0  # a larger path correction is refused [assumed]


class CycleStats:
    """The cycle's period on the wall clock (`time.perf_counter` between two EgmRobot sends of a run), as a histogram
    of `BIN_S` bins up to 100 ms: constant memory and cost for a run of any length (the consumer's summary and
    ``benchmarks/bench_egm.py`` read it; in simulated time the figures are not the controller's and are not shown)."""

    BIN_S = 5e-5
    BINS = 2000
    LONG_S = 0.008  # a cycle twice the 4 ms period: a skipped cycle for the sensor

    def __init__(self):
        self.bins = [0] * self.BINS
        self.n = 0
        self.max_s = 0.0
        self.long = 0
        self._last: float | None = None

    def tick(self, t: float) -> None:
        if self._last is not None:
            dt = t - self._last
            self.bins[min(int(dt / self.BIN_S), self.BINS - 1)] += 1
            self.n += 1
            self.max_s = max(self.max_s, dt)
            self.long += dt > self.LONG_S
        self._last = t

    def restart(self) -> None:
        """A new run: the time between two runs is not a cycle."""
        self._last = None

    def percentile(self, q: float) -> float:
        """The period (s) below which ``q`` percent of the cycles fall (to the bin's upper edge)."""
        want, seen = q / 100.0 * self.n, 0
        for i, k in enumerate(self.bins):
            seen += k
            if seen >= want and k:
                return (i + 1) * self.BIN_S
        return self.max_s

    def line(self) -> str:
        ms = lambda v: f"{v * 1000:.2f}"  # noqa: E731
        return (f"{self.n} periods: p50 {ms(self.percentile(50))} ms, p99 {ms(self.percentile(99))} ms, "
                f"max {ms(self.max_s)} ms, {self.long} over {self.LONG_S * 1000:g} ms")


@dataclass
class EgmSession:
    """One EGM identity (EGMGetId) and its setup, activation and state."""

    ident: int
    mode: str | None = None  # "joint" or "pose" (EGMSetupUC \Joint or \Pose)
    device: str = ""
    sensor: tuple[str, int] | None = None
    comm_timeout_s: float = DEFAULT_COMM_TIMEOUT_S
    lp_hz: float = DEFAULT_LP_HZ
    bounds: dict = field(default_factory=dict)  # convergence: index -> (min, max) deviation
    wobj: object = None
    tool: object = None
    corr_frame: Pose | None = None
    state: str = "disconnected"  # disconnected, connected (set up, active), running
    sock: socket.socket | None = None
    seqno: int = 0
    target_q: np.ndarray | None = None
    ref_q: np.ndarray | None = None
    last_rx_t: float | None = None
    stats: dict = field(default_factory=lambda: {"sent": 0, "received": 0, "rejected": 0, "foreign": 0,
                                                 "clamped": 0, "bursts": 0})
    reasons: dict = field(default_factory=dict)  # refused datagrams by kind
    path_active: bool = False  # EGMActMove done
    max_speed_dev: float | None = None  # \MaxSpeedDeviation (rad/s): the reference's speed limit below the joints'
    gain: float = 1.0  # \PosCorrGain of the run
    ramp_in_s: float = 0.0  # \RampInTime of the run
    run_t0: float = 0.0
    corr_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the sensor's latest path correction
    offset_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the filtered correction applied
    periods: CycleStats = field(default_factory=CycleStats)  # the cycle's period on the wall clock
    ik_memo: tuple | None = None  # (the pose target's numbers, its joints): a target sent again is not solved again
    fk_memo: dict = field(default_factory=dict)  # joints' bytes -> the TCP in the work object (two: measured, planned)

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None
        self.state = "disconnected"


class EgmRobot:
    """The controller's EGM: the sessions of a task, their UDP sockets, the cycle."""

    def __init__(self, c, devices: dict[str, tuple[str, int]] | None = None):
        self.c = c
        self.devices = {k.lower(): v for k, v in (devices or {}).items()}
        self.sessions: dict[int, EgmSession] = {}
        self._next = 1

    def get_id(self) -> int:
        i = self._next
        self._next += 1
        self.sessions[i] = EgmSession(i)
        return i

    def session(self, ident) -> EgmSession:
        s = self.sessions.get(int(ident))
        if s is None:
            raise RapidError("ERR_UDPUC_COMM", f"EGM identity {int(ident)} is unknown: get one with EGMGetId")
        return s

    def setup(self, ident, device: str, mode: str, comm_timeout_s: float | None) -> None:
        s = self.session(ident)
        addr = self.devices.get(device.lower())
        if addr is None:
            raise RapidError("ERR_UDPUC_COMM", f"EGMSetupUC: no UDP unicast device {device!r} is configured "
                             f"(the twin's: {', '.join(self.devices) or 'none'}; twin consumer --egm HOST:PORT)")
        s.close()
        s.mode, s.device, s.sensor = mode, device, (socket.gethostbyname(addr[0]), int(addr[1]))
        if comm_timeout_s is not None:
            s.comm_timeout_s = float(comm_timeout_s)
        s.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.sock.setblocking(False)
        s.sock.bind(("127.0.0.1" if s.sensor[0].startswith("127.") else "0.0.0.0", 0))
        s.state = "connected"

    def reset(self, ident) -> None:
        s = self.sessions.get(int(ident))
        if s is not None:
            s.close()

    def close(self) -> None:
        for s in self.sessions.values():
            s.close()

    # ------------------------------------------------------------------ the cycle
    def _read(self, s: EgmSession, now: float) -> None:
        from controller.egm.messages import EgmSensor, EgmSensorPathCorr

        n = 0
        newest = None
        settle = getattr(self.c, "egm_settle", None)
        wait = settle(s.stats["received"] + s.stats["rejected"] + s.stats["foreign"]) if settle else 0.0
        while True:
            try:
                r, _, _ = select.select([s.sock], [], [], wait)
                wait = 0.0
                if not r:
                    break
                data, addr = s.sock.recvfrom(65536)
            except OSError:
                break
            n += 1
            if addr[0] != s.sensor[0] or addr[1] != s.sensor[1]:
                s.stats["foreign"] += 1
                if s.stats["foreign"] == 1:
                    self.c.events.add(now, EventCode.EGM_REJECTED, "EGM datagram refused",
                                      f"from {addr[0]}:{addr[1]}, not the sensor {s.sensor[0]}:{s.sensor[1]}", "warning")
            else:
                msg = EgmSensorPathCorr() if s.mode == "pathcorr" else EgmSensor()
                try:
                    msg.ParseFromString(data)
                except Exception:  # noqa: BLE001 - protobuf raises its DecodeError and others on garbage
                    self._reject(s, now, f"{len(data)} bytes that are not an EgmSensor message", "malformed")
                else:
                    newest = msg
                    s.last_rx_t = now
                    s.stats["received"] += 1
            if n >= MAX_DATAGRAMS_PER_CYCLE:  # whoever sends them: a foreign flood is bounded as the sensor's is
                s.stats["bursts"] += 1
                if s.stats["bursts"] in (1, 10, 100, 1000, 10000, 100000):  # named, never one event a cycle
                    self.c.events.add(now, EventCode.EGM_REJECTED, "EGM burst",
                                      f"more than {MAX_DATAGRAMS_PER_CYCLE} datagrams in one 4 ms cycle: the newest is "
                                      f"used ({s.stats['bursts']} so far)", "warning")
                # drain the rest without parsing, at most MAX_DRAIN_PER_CYCLE: a flood faster than the drain never
                # holds the cycle (the kernel drops what its buffer cannot take)
                for _ in range(MAX_DRAIN_PER_CYCLE):
                    try:
                        if not select.select([s.sock], [], [], 0)[0]:
                            break
                        s.sock.recvfrom(65536)
                    except OSError:
                        break
                break
        if newest is not None:
            if s.mode == "pathcorr":
                p = newest.pathCorr.pos
                v = np.array([p.x, p.y, p.z])
                if not newest.HasField("pathCorr") or not np.all(np.isfinite(v)) or np.abs(v).max() > MAX_PATH_CORR_MM:
                    self._reject(s, now, f"a path correction that is missing, not finite or beyond "
                                 f"{MAX_PATH_CORR_MM:g} mm", "pathcorr")
                else:
                    s.corr_mm = v
            else:
                self._target(s, newest, now)

    def _reject(self, s: EgmSession, now: float, why: str, kind: str) -> None:
        """Count a refused datagram; each kind is an event the first time, then at 10, 100, ... of that kind."""
        s.stats["rejected"] += 1
        n = s.reasons[kind] = s.reasons.get(kind, 0) + 1
        if n == 1 or math.log10(n).is_integer():
            self.c.events.add(now, EventCode.EGM_REJECTED, "EGM datagram refused",
                              f"{why} ({n} of this kind so far); the last good target stays", "warning")

    def _target(self, s: EgmSession, msg, now: float) -> None:
        kin = self.c.kin
        if s.mode == "joint":
            j = list(msg.planned.joints.joints)
            if len(j) != 6:
                self._reject(s, now, f"{len(j)} joint values (6, in degrees, are expected)", "joints")
                return
            if not all(math.isfinite(x) for x in j):
                self._reject(s, now, "6 joint values, not all finite", "nonfinite")
                return
            q = np.radians(j)
        else:
            c = msg.planned.cartesian
            p = [c.pos.x, c.pos.y, c.pos.z]
            o = [c.orient.u0, c.orient.u1, c.orient.u2, c.orient.u3]
            if not msg.planned.HasField("cartesian") or not all(math.isfinite(x) for x in p + o) or \
                    abs(np.linalg.norm(o) - 1.0) > 1e-3:
                self._reject(s, now, "a pose without a finite position and a unit quaternion", "pose")
                return
            key = (*p, *o, s.wobj, s.tool, s.corr_frame)  # frozen values: an equal key is the same solve
            if s.ik_memo is not None and s.ik_memo[0] == key:  # the sensor holds its target: the same joints (the
                q, why = s.ik_memo[1]  # solve is most of a cycle's work; a cycle that works less is late less often)
            else:
                target = Pose(tuple(p), tuple(o))
                T = s.wobj.T_base_obj * (s.corr_frame or Pose()).to_se3() * target.to_se3() * \
                    s.tool.tframe.to_se3().inverse()
                try:
                    q, why = kin.solve(T, s.ref_q).q, None
                except Exception as exc:  # noqa: BLE001 - any kinematics refusal is a refused target
                    q, why = None, type(exc).__name__
                s.ik_memo = (key, (q, why))
            if q is None:
                self._reject(s, now, f"a pose the IRB 120 cannot reach ({why})", "reach")
                return
        lo, hi = kin.lower, kin.upper
        clamped = np.clip(q, lo, hi)
        if np.any(clamped != q):
            s.stats["clamped"] += 1
            if s.stats["clamped"] in (1, 100, 10000):
                self.c.events.add(now, EventCode.JOINT_OUT_OF_RANGE, "EGM target beyond the joint limits",
                                  f"clamped to the limits ({s.stats['clamped']} so far)", "warning")
        s.target_q = clamped

    def _filter(self, s: EgmSession) -> None:
        """First-order low pass toward the target, scaled by \\PosCorrGain and ramped in over \\RampInTime, the
        step limited by the joints' maximum speeds (and \\MaxSpeedDeviation)."""
        a = 1.0 - math.exp(-2.0 * math.pi * s.lp_hz * CYCLE_S)
        ramp = 1.0 if s.ramp_in_s <= 0 else min(1.0, (self.c.now - s.run_t0) / s.ramp_in_s)
        step = s.gain * ramp * a * (s.target_q - s.ref_q)
        vmax = np.asarray(self.c.kin.max_speed)
        if s.max_speed_dev is not None:
            vmax = np.minimum(vmax, s.max_speed_dev)
        vmax = vmax * CYCLE_S
        s.ref_q = s.ref_q + np.clip(step, -vmax, vmax)

    def _send(self, s: EgmSession, now: float, converged: bool) -> None:
        if s.wobj is None:
            return
        from controller.egm.messages import EgmRobot

        c = self.c
        q = c.measure()
        m = EgmRobot()
        s.seqno += 1
        m.header.seqno = s.seqno
        m.header.tm = int(round(now * 1000.0)) & 0xFFFFFFFF
        m.header.mtype = 2  # MSGTYPE_DATA
        m.feedBack.joints.joints.extend(np.degrees(q).tolist())
        self._pose(m.feedBack.cartesian, s, q)
        m.planned.joints.joints.extend(np.degrees(s.ref_q).tolist())
        self._pose(m.planned.cartesian, s, s.ref_q)
        m.motorState.state = 1 if c.motors_on else 2
        m.mciState.state = 3 if s.state == "running" else 2
        m.mciConvergenceMet = bool(converged)
        m.rapidExecState.state = 2 if c.running else 1
        m.utilizationRate = 0.0
        try:
            s.sock.sendto(m.SerializeToString(), s.sensor)
            s.periods.tick(time.perf_counter())
            s.stats["sent"] += 1
        except OSError:
            pass  # UDP: a sensor that is not there yet loses the datagram, as on the controller

    def _pose(self, out, s: EgmSession, q) -> None:
        key = (np.asarray(q, dtype=float).tobytes(), s.wobj, s.tool)
        p = s.fk_memo.get(key)
        if p is None:  # a robot at rest reports the same joints every cycle: the same TCP
            p = self.c.crobt(s.wobj, s.tool, q=q)  # the TCP of joints q in the work object
            if len(s.fk_memo) >= 4:
                s.fk_memo.clear()
            s.fk_memo[key] = p
        out.pos.x, out.pos.y, out.pos.z = p.trans
        out.orient.u0, out.orient.u1, out.orient.u2, out.orient.u3 = p.rot

    def run(self, ident, cond_time_s: float, ramp_in_s: float = 0.0, gain: float = 1.0):
        """EGMRunJoint / EGMRunPose: the cycle every 4 ms until convergence for ``cond_time_s`` or the sensor's
        silence (ERR_UDPUC_COMM); a generator of the controller's waits."""
        c = self.c
        s = self.session(ident)
        if s.state not in ("connected", "running") or s.wobj is None:
            raise RapidError("ERR_UDPUC_COMM", "EGMRun: the EGM identity is not set up and activated "
                             "(EGMSetupUC, then EGMActJoint or EGMActPose)")
        c.take_over_reference()
        q0 = c.planner.sample(c.now)[0]
        s.ref_q = q0.copy() if s.ref_q is None else s.ref_q
        s.target_q = s.ref_q.copy() if s.target_q is None else s.target_q
        s.state = "running"
        s.last_rx_t = c.now
        s.run_t0, s.ramp_in_s, s.gain = c.now, ramp_in_s, gain
        s.periods.restart()
        c.egm_reference = lambda t: s.ref_q  # the servo reference while EGM runs
        converged_since = None
        c.events.add(c.now, EventCode.EGM_STARTED, "EGM started",
                     f"{s.mode} targets from {s.sensor[0]}:{s.sensor[1]} every {CYCLE_S * 1000:g} ms")
        try:
            t_next = c.now
            while True:
                self._read(s, c.now)
                self._filter(s)
                q = c.measure()
                conv = self._converged(s, q)
                self._send(s, c.now, conv)
                if conv:
                    converged_since = c.now if converged_since is None else converged_since
                    if c.now - converged_since >= cond_time_s:
                        return
                else:
                    converged_since = None
                if c.now - s.last_rx_t > s.comm_timeout_s:
                    c.events.add(c.now, EventCode.EGM_TIMEOUT, "EGM communication timeout",
                                 f"no datagram from {s.sensor[0]}:{s.sensor[1]} for {s.comm_timeout_s:g} s", "warning")
                    raise RapidError("ERR_UDPUC_COMM", f"the sensor {s.sensor[0]}:{s.sensor[1]} has been silent "
                                     f"for {s.comm_timeout_s:g} s")
                t_next = next_cycle(t_next, c.now)
                yield Wait(t_next)
        except GeneratorExit:  # the run ended with the program inside EGMRun (the driver closed it): no event; the
            s.state = "connected"  # robot stays where EGM left it (not where the last move's plan ended)
            c.egm_reference = None
            c.planner.hold(s.ref_q, c.now)
            raise
        finally:
            if c.egm_reference is not None or s.state == "running":
                self._end(s)

    def _end(self, s: EgmSession) -> None:
        c = self.c
        s.state = "connected"
        c.egm_reference = None
        c.planner.hold(s.ref_q, c.now)  # the robot stays where EGM left it
        c.events.add(c.now, EventCode.EGM_STOPPED, "EGM stopped",
                     f"{s.stats['received']} target(s) received, {s.stats['sent']} sent, "
                     f"{s.stats['rejected']} refused, {s.stats['foreign']} from unknown addresses")

    # ------------------------------------------------------------------ path correction
    def move_l(self, ident, target, spd, zn, wobj, tool):
        """EGMMoveL: a MoveL whose path the sensor corrects. The correction (EgmSensorPathCorr, mm) is in path
        coordinates [assumed: x along the path, z the tool's z made normal to it, y = z x x], low-pass filtered,
        added to the planned TCP and taken back to joints every cycle; EgmRobot goes to the sensor every 4 ms.
        At the end the robot holds the corrected point."""
        c = self.c
        s = self.session(ident)
        if s.mode != "pathcorr" or not s.path_active:
            raise RapidError("ERR_UDPUC_COMM", "EGMMoveL needs an identity set up with EGMSetupUC \\PathCorr and "
                             "activated with EGMActMove")
        s.wobj, s.tool = wobj, tool
        c.egm_reference = None  # a standing correction of the last EGMMoveL: this move's correction takes over
        gen = c._move("linear", target, spd, zn, wobj, tool, keep_reference=True)
        w = next(gen)  # the move is planned from the programmed point; w is its release
        seg = c.planner.segments[-1]
        t_end = seg.t0 + seg.duration
        s.ref_q = c.planner.sample(c.now)[0]
        s.target_q = s.ref_q
        s.state = "running"
        s.last_rx_t = c.now
        a = 1.0 - math.exp(-2.0 * math.pi * s.lp_hz * CYCLE_S)

        def reference(t):
            q = c.planner.sample(t)[0]
            off = s.offset_mm
            if not np.any(off):
                return q
            import pinocchio as pin

            T = c.kin.forward(q)
            x = np.array(seg.target.translation) - np.asarray(seg.p_start)
            x = x / (np.linalg.norm(x) or 1.0)
            z = np.array(T.rotation)[:, 2]
            z = z - (z @ x) * x
            z = z / (np.linalg.norm(z) or 1.0)
            y = np.cross(z, x)
            d = np.column_stack([x, y, z]) @ (off / 1000.0)
            try:
                return c.kin.solve(pin.SE3(T.rotation, T.translation + d), q).q
            except Exception:  # noqa: BLE001 - a correction the arm cannot follow: the planned joints
                return q

        c.egm_reference = reference
        c.events.add(c.now, EventCode.EGM_STARTED, "EGM path correction started",
                     f"EGMMoveL corrected by {s.sensor[0]}:{s.sensor[1]}")
        try:
            t_next = c.now
            while c.now < t_end:
                self._read(s, c.now)
                s.offset_mm = s.offset_mm + a * (s.corr_mm - s.offset_mm)
                s.ref_q = reference(c.now)
                self._send(s, c.now, False)
                t_next = next_cycle(t_next, c.now)
                yield Wait(min(t_end, t_next))
        except GeneratorExit:
            c.egm_reference = None
            raise
        # the correction stands at the end point until the next move takes over (the next EGMMoveL plans from
        # the programmed point and corrects again; any other move starts where the corrected robot is)
        c.egm_reference = reference
        s.state = "connected"
        c.events.add(c.now, EventCode.EGM_STOPPED, "EGM path correction stopped",
                     f"{s.stats['received']} correction(s) received, last {np.round(s.offset_mm, 2).tolist()} mm")
        del w

    def _converged(self, s: EgmSession, q) -> bool:
        if not s.bounds:
            return False
        dev = np.degrees(s.target_q - q)
        for i, (lo, hi) in s.bounds.items():
            if i < 6 and not (lo <= dev[i] <= hi):
                return False
        return True
