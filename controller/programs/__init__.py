"""Controller room: the RAPID programs shipped with the twin, by name, and a user's RAPID modules.

A program is a generator function ``program(c, link)`` of the controller API (`controller.irc5.IRC5`) and a
transport's program side (`controller.transport.base.FrameSource`). The built-in programs are RAPID modules
run by the interpreter (`controller.programs.modules`: the thesis's appendix B as printed and corrected, the
strict variant); the Python transcriptions of appendix B (`thesis-python`, `thesis-strict-python`) are the
reference the modules are tested against, and the programs for transports a module does not speak (a
module does its own I/O: files or sockets).
"""

from pathlib import Path

from controller.programs.modules import MODULES, check_link, module_program
from controller.programs.thesis import thesis, thesis_strict
from controller.programs.thesis_data import THESIS_PHOME, THESIS_WOBJ_CAMERA, thesis_phome, thesis_wobj_camera

#: The Python programs by name.
PROGRAMS = {"thesis-python": thesis, "thesis-strict-python": thesis_strict}

MODULE_SUFFIXES = (".mod", ".sys", ".prg", ".modx", ".sysx")


def program_names() -> list[str]:
    return sorted(MODULES) + sorted(PROGRAMS)


def program(name: str):
    """A program by name (a built-in module or Python program) or a RAPID module file; a `ControllerError`
    listing the names (and suggesting the closest), or a `LoadError` with the module's errors."""
    import difflib

    from controller.errors import ControllerError

    if name in MODULES:
        return module_program([name], name=name)
    if name in PROGRAMS:
        return PROGRAMS[name]
    p = Path(name)
    if p.suffix.lower() in MODULE_SUFFIXES or p.is_file():
        if not p.is_file():
            raise ControllerError(f"RAPID module {name!r} does not exist")
        return module_program([p], name=p.stem)
    names = program_names()
    close = difflib.get_close_matches(name, names, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ControllerError(f"unknown program {name!r}: built-in are {', '.join(names)}, or a RAPID module file "
                          f"({', '.join(MODULE_SUFFIXES[:3])}){hint}")


__all__ = [
    "MODULES", "PROGRAMS", "THESIS_PHOME", "THESIS_WOBJ_CAMERA", "check_link", "module_program", "program", "program_names",
    "thesis", "thesis_phome", "thesis_strict", "thesis_wobj_camera",
]
