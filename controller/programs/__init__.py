"""Controller room: the RAPID programs shipped with the twin, by name (the thesis's, faithful and strict).

A program is a generator function ``program(c, link)`` of the controller API (`controller.irc5.IRC5`) and a
transport's program side (`controller.transport.base.FrameSource`).
"""

from controller.programs.thesis import thesis, thesis_strict
from controller.programs.thesis_data import THESIS_PHOME, THESIS_WOBJ_CAMERA, thesis_phome, thesis_wobj_camera

#: The built-in programs by name (what ``--program`` accepts).
PROGRAMS = {"thesis": thesis, "thesis-strict": thesis_strict}


def program(name: str):
    """A built-in program by name, or a `ControllerError` listing them and suggesting the closest."""
    import difflib

    from controller.errors import ControllerError

    if name not in PROGRAMS:
        close = difflib.get_close_matches(name, PROGRAMS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ControllerError(f"unknown program {name!r}: built-in are {', '.join(sorted(PROGRAMS))}{hint}")
    return PROGRAMS[name]


__all__ = [
    "PROGRAMS", "THESIS_PHOME", "THESIS_WOBJ_CAMERA", "program", "thesis", "thesis_phome", "thesis_strict",
    "thesis_wobj_camera",
]
