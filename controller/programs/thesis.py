"""Controller room: the thesis's RAPID program (appendix B, PROC main), as intended, and its strict variant."""

from __future__ import annotations

import numpy as np

from controller.irc5.controller import IRC5, NUM_MAX, RapidError
from controller.irc5.events import EventCode
from controller.programs.thesis_data import thesis_phome
from controller.rapid import (
    RobTarget,
    SpeedData,
    ZoneData,
    offs,
    speed,
    zone,
)
from controller.transport.files import (
    MAX_FRAME_BYTES,
    FrameError,
    parse_frame,
)


# ---------------------------------------------------------------------- the thesis's program
def thesis_main(c: IRC5, home: RobTarget | None = None, spd: SpeedData | None = None, zn: ZoneData | None = None):
    """Appendix B's PROC main, as intended (``pCurrent := CRobT(...)``). ``c.strict`` selects the variant."""
    n = c.names
    home = home or thesis_phome()
    spd = spd or speed("v100")
    zn = zn or zone("z5")
    c.at("MoveL pHome, v100, fine, tool0 \\WObj:=Wobj_camera")
    yield from c.move_l(home, speed("v100"), zone("fine"))
    X = Y = Z = 0.0
    while True:
        update = 0
        ok = (True, True, True)
        while update == 0:
            c.at(f"IsFile {n.semaphore_a}")
            if not c.is_file(n.semaphore_a):
                c.at("WaitTime 0.01")
                yield from c.wait_time(0.01)
                continue
            c.at(f"RemoveFile {n.semaphore_a}")
            c.remove_file(n.semaphore_a)
            c.at(f"Open {n.buffer}")
            try:
                dev = c.open(n.buffer)
            except RapidError as err:
                if not c.strict:
                    raise
                c.events.add(c.now, EventCode.FRAME_SKIPPED, "Frame skipped", str(err), "warning")
                c.counters["frames_skipped"] += 1
                c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
                c.copy_file(n.copy, n.semaphore_b)
                continue
            if c.strict:
                try:
                    if dev.size > MAX_FRAME_BYTES:
                        raise FrameError(f"{n.buffer} holds {dev.size} bytes; a frame is at most {MAX_FRAME_BYTES}")
                    for i, v in enumerate(parse_frame(dev.text), start=1):
                        if abs(v) > NUM_MAX:
                            raise FrameError(f"field {i} ({v:g}) is beyond RAPID's num range (+-{NUM_MAX:.3g})")
                except FrameError as err:
                    c.received.append(dev.text)
                    c.events.add(c.now, EventCode.FRAME_SKIPPED, "Frame skipped", f"{err}: the robot does not move", "warning")
                    c.counters["frames_skipped"] += 1
                    c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
                    c.copy_file(n.copy, n.semaphore_b)
                    continue
            c.received.append(dev.text)
            c.at("ReadStr")
            s1 = c.read_str(dev, ":", remove_cr=c.strict)
            s2 = c.read_str(dev, ":", remove_cr=c.strict)
            s3 = c.read_str(dev, ":", remove_cr=c.strict)
            c.at("StrToVal")
            ok1, X = c.str_to_val(s1, X)
            ok2, Y = c.str_to_val(s2, Y)
            ok3, Z = c.str_to_val(s3, Z)
            ok = (ok1, ok2, ok3)
            c.at(f"CopyFile {n.copy}, {n.semaphore_b}")
            c.copy_file(n.copy, n.semaphore_b)
            c.counters["frames"] += 1
            update = 1
        if c.strict and not all(ok):
            c.events.add(c.now, EventCode.FRAME_SKIPPED, "Frame skipped", f"parse flags {ok}: the robot does not move", "warning")
            c.counters["frames_skipped"] += 1
            continue
        c.at("pCurrent := CRobT(\\Tool:=tool0 \\WObj:=Wobj_camera)")
        p_current = c.crobt()
        if c._last_target is not None:
            c.crobt_shortfall_mm += np.array(c._last_target.trans) - np.array(p_current.trans)
        if c.feedback:
            c.write_feedback(p_current)
        c.at(f"MoveJ Offs(pCurrent, {X:g}, {Y:g}, {Z:g}), v100, z5, tool0 \\WObj:=Wobj_camera")
        target = offs(p_current, X, Y, Z)
        c._last_target = target
        yield from c.move_j(target, spd, zn)
