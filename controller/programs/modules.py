"""Controller room: RAPID modules as programs — the built-in ones (the thesis's appendix B as printed and
corrected, ...) and a user's files, run by the RAPID interpreter (`controller.rapid.lang`).

A module program is a generator function ``program(c, link)`` like the Python ones: the link's directory is
the controller's file device. The thesis's module names its files ``pc1:/Users/Ignacio/Documents/MATLAB/...``
(the PC's shared folder, mounted on the controller as ``pc1:``); the twin mounts that folder, ``pc1:`` and
``HOME:`` on the link's directory, so the module runs unchanged.

The buffer's file name is a parameter of the program, not a literal: a module that declares the module-level
``PERS string bufferFile`` opens the buffer by it, and the controller sets it to the link's buffer name
(``twin consumer --buffer``, a scenario's ``[controller] buffer``) before the program starts, as a user sets a
PERS on the FlexPendant. A module without it opens appendix B's literal ``Coordinates.txt``, and is refused
with any other buffer name (`check_link`), rather than accepting a flag it would ignore. ``--feedback`` is
written by the controller when the program reads its position (``CRobT``): a module that never calls it is
refused with ``--feedback``.
"""

from __future__ import annotations

from pathlib import Path

from controller.errors import ControllerError
from controller.rapid.lang.interp import Mounts, Program, bind, load

MODULE_DIR = Path(__file__).with_name("rapid")

#: Built-in modules by name: file, what it is.
MODULES = {
    "thesis": ("thesis.mod", "appendix B with its two load errors corrected (\\Delim:=, pCurrent := CRobT)"),
    "thesis-printed": ("thesis_printed.mod", "appendix B as printed: does not load (twin rapid check shows why)"),
    "thesis-strict": ("thesis_strict.mod", "appendix B with the frame checked in RAPID; a bad frame is skipped"),
    "thesis-pose": ("thesis_pose.mod", "appendix B's loop with the target's orientation: frames X:Y:Z or X:Y:Z:RX:RY:RZ"),
    "thesis-pose-socket": ("thesis_pose_socket.mod", "thesis-pose's frames over TCP (twin run --transport socket)"),
    "thesis-socket": ("thesis_socket.mod", "appendix B's loop with the frame over TCP (twin run --transport socket)"),
    "egm-joint": ("egm_joint.mod", "EGM position guidance with joint targets from the sensor EGMSensor"),
    "egm-pose": ("egm_pose.mod", "EGM position guidance with pose targets in Wobj_camera from the sensor EGMSensor"),
    "egm-pathcorr": ("egm_pathcorr.mod", "a MoveL path corrected by the sensor EGMSensor (EGMActMove, EGMMoveL)"),
}

#: Modules a built-in one is loaded with (a system module of routines they share).
WITH = {"thesis-pose": ("pose_wrist.sys",), "thesis-pose-socket": ("pose_wrist.sys",)}

#: The thesis's shared folder as the controller names it [thesis appendix B].
THESIS_FOLDER = "pc1:/Users/Ignacio/Documents/MATLAB"


def module_path(name: str) -> Path:
    return MODULE_DIR / MODULES[name][0]


def module_paths(name: str) -> list[Path]:
    """A built-in module's file and the files it is loaded with (`WITH`)."""
    return [module_path(name), *(MODULE_DIR / f for f in WITH.get(name, ()))]


def mounts_for(directory: Path | str) -> Mounts:
    d = Path(directory)
    return Mounts({THESIS_FOLDER: d, "pc1:": d, "HOME:": d})


#: The buffer's name in appendix B, which a module without `BUFFER_PARAM` opens as a literal.
DEFAULT_BUFFER = "Coordinates.txt"
#: The module-level ``PERS string`` that names the buffer (set from the link's names before the program runs).
BUFFER_PARAM = "bufferFile"


def _string_data(prog: Program, name: str):
    """The module-level string data ``name`` of the program (any case), or None."""
    for m in prog.modules:
        for d in m.data:
            if d.key == name.lower() and d.type.lower() == "string" and not d.dims:
                return d
    return None


def _calls(prog: Program, routine: str) -> bool:
    """Whether any module's text calls ``routine`` (a word, any case): the static check ``--feedback`` needs."""
    import re

    word = re.compile(rf"\b{re.escape(routine)}\s*\(", re.IGNORECASE)
    return any(word.search(line) for lines in (prog.sources or {}).values() for line in lines
               if not line.lstrip().startswith("!"))


def check_link(program, names=None, feedback: str | None = None) -> None:
    """Refuse, in one line, a link the program cannot take: a buffer name that a module opens as a literal,
    or a feedback file that a module never gives the occasion to write (no ``CRobT``). Python programs take
    any link."""
    prog = getattr(program, "rapid", None)
    if prog is None:
        return
    buffer = getattr(names, "buffer", DEFAULT_BUFFER) if names is not None else DEFAULT_BUFFER
    d = _string_data(prog, BUFFER_PARAM)
    if d is not None and d.storage == "const":
        raise ControllerError(f"module {prog.name}: {BUFFER_PARAM} is a CONST, so the buffer's name cannot be set: "
                              f"declare it PERS string {BUFFER_PARAM}")
    if d is None and buffer != DEFAULT_BUFFER:
        raise ControllerError(
            f"module {prog.name} opens the buffer by a literal name ({DEFAULT_BUFFER}, appendix B's) and cannot take "
            f"buffer {buffer!r}: declare PERS string {BUFFER_PARAM} in it and open the buffer by that (as the built-in "
            f"thesis modules do), or keep the default {DEFAULT_BUFFER}")
    if feedback and not _calls(prog, "CRobT"):
        raise ControllerError(f"module {prog.name} never reads the robot's position (CRobT), so the feedback file "
                              f"{feedback!r} would never be written: drop --feedback, or call CRobT in the module")


def module_program(sources, name: str | None = None, out=None):
    """A program (``program(c, link)``) running RAPID modules; they are loaded and checked now (`LoadError`)."""
    files = []
    for s in sources:
        files.extend(module_paths(s) if isinstance(s, str) and s in MODULES else [s])
    prog: Program = load(list(dict.fromkeys(files)))

    def program(c, link):
        names = getattr(link, "names", None)
        check_link(program, names, getattr(link, "feedback", None))
        task = bind(prog, c, mounts_for(link.dir), out=out, link=link)
        if names is not None and BUFFER_PARAM.lower() in task.globals:
            task.globals[BUFFER_PARAM.lower()].value = names.buffer  # the program's parameter, before it runs
        task.socket_port = getattr(link, "port", None)  # a socket transport's port, for the module's SocketBind
        if getattr(link, "uc_devices", None):  # the EGM transport: the sensor's address, and when to wait for it
            c.uc_devices.update(link.uc_devices)
            c.egm_settle = link.egm_settle
            if getattr(link, "sink", None) is not None:
                link.sink.robot_sent = lambda: sum(s.stats["sent"] for s in c.egm.sessions.values()) if c.egm else 0
        c.rapid_task = task
        try:
            yield from task.run()
        finally:
            task.close()

    program.__name__ = name or prog.name
    program.rapid = prog
    return program
