"""Controller room: the thesis's RAPID program (appendix B, PROC main) as intended, and its strict variant.

The program as printed would not load (``\\delim=``, ``pActual``/``pCurrent``); `thesis` runs it as
intended. It takes frames from a transport (`controller.transport.base.FrameSource`); with the thesis's
files (`controller.irc5.files.RapidFileSource`) the transport performs exactly the printed file
instructions: ``IsFile``/``WaitTime`` until semaphoreA, ``RemoveFile``, ``Open``, three ``ReadStr``, three
``StrToVal``, ``CopyFile Copy.txt, semaphoreB.txt``, then ``CRobT`` and ``MoveJ Offs(pCurrent, X, Y, Z),
v100, z5``. A field that does not convert leaves its variable at the previous value, and the robot moves
anyway, as the thesis's program would.

`thesis_strict` validates the frame with the protocol's parser (`controller.transport.files.parse_frame`)
and checks the parse flags (reading with ``\\RemoveCR``), skipping a bad frame without moving, with an event
that names the problem (a field longer than ReadStr's 80 characters among them: it moves only by the three
numbers the text holds); it also skips a buffer that cannot be opened. Both stop on ERR_FILEEXIST.
"""

from __future__ import annotations

from controller.irc5.controller import IRC5, RapidError
from controller.irc5.events import EventCode
from controller.irc5.files import READSTR_MAX, read_str
from controller.programs.thesis_data import thesis_phome
from controller.rapid import RobTarget, SpeedData, ZoneData, offs, speed, zone
from controller.transport.base import FrameSource
from controller.transport.files import MAX_FRAME_BYTES, FrameError, parse_frame


def thesis(c: IRC5, link: FrameSource, home: RobTarget | None = None, spd: SpeedData | None = None,
           zn: ZoneData | None = None):
    """Appendix B's PROC main, as intended (``pCurrent := CRobT(...)``)."""
    yield from _main(c, link, home, spd, zn, strict=False)


def thesis_strict(c: IRC5, link: FrameSource, home: RobTarget | None = None, spd: SpeedData | None = None,
                  zn: ZoneData | None = None):
    """The strict variant: a bad frame is skipped (an event names it) and the robot does not move."""
    yield from _main(c, link, home, spd, zn, strict=True)


def _skip(c: IRC5, reason: str) -> None:
    c.events.add(c.now, EventCode.FRAME_SKIPPED, "Frame skipped", reason, "warning")
    c.frame_skipped()


def _main(c: IRC5, link: FrameSource, home, spd, zn, strict: bool):
    home = home or thesis_phome()
    spd = spd or speed("v100")
    zn = zn or zone("z5")
    c.at("MoveL pHome, v100, fine, tool0 \\WObj:=Wobj_camera")
    yield from c.move_l(home, speed("v100"), zone("fine"))
    X = Y = Z = 0.0
    last_target = None
    while True:
        update = 0
        ok = (True, True, True)
        while update == 0:
            try:
                dev = yield from link.take(c)
                c.stamp("semaphore seen")  # the frame is there (the files: IsFile found semaphoreA), whatever carries it
            except RapidError as err:
                if not strict or err.name != "ERR_FILEOPEN":
                    raise
                _skip(c, str(err))
                link.release(c)
                continue
            link.received.append(dev.text)
            if strict:
                try:
                    if dev.size > MAX_FRAME_BYTES:
                        raise FrameError(f"the buffer holds {dev.size} bytes; a frame is at most {MAX_FRAME_BYTES}")
                    parse_frame(dev.text)  # three finite numbers within RAPID's num range, or FrameError
                    # ReadStr takes at most 80 characters: a longer field would spill into the next variable
                    # and the robot would move by numbers the frame does not hold (issue 15, finding 1)
                    for i, f in enumerate(dev.text.rstrip("\r\n").split(":"), start=1):
                        if len(f) > READSTR_MAX:
                            raise FrameError(f"field {i} is {len(f)} characters; ReadStr reads at most {READSTR_MAX}")
                except FrameError as err:
                    _skip(c, f"{err}: the robot does not move")
                    link.release(c)
                    continue
            c.at("ReadStr")
            s1 = read_str(dev, ":", remove_cr=strict)
            s2 = read_str(dev, ":", remove_cr=strict)
            s3 = read_str(dev, ":", remove_cr=strict)
            c.at("StrToVal")
            ok1, X = c.str_to_val(s1, X)
            ok2, Y = c.str_to_val(s2, Y)
            ok3, Z = c.str_to_val(s3, Z)
            ok = (ok1, ok2, ok3)
            c.frame_read()  # the module's Close file
            link.release(c)
            update = 1
        if strict and not all(ok):
            _skip(c, f"parse flags {ok}: the robot does not move")
            continue
        c.at("pCurrent := CRobT(\\Tool:=tool0 \\WObj:=Wobj_camera)")
        p_current = c.crobt()
        c.record_shortfall(last_target, p_current)
        link.report(c, p_current, c.counters["frames"])
        c.at(f"MoveJ Offs(pCurrent, {X:g}, {Y:g}, {Z:g}), v100, z5, tool0 \\WObj:=Wobj_camera")
        target = offs(p_current, X, Y, Z)
        last_target = target
        yield from c.move_j(target, spd, zn)
