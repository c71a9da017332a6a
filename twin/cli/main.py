"""Twin room (cli): the `twin` command — one parser made of the commands' own (`COMMANDS`: a module per command, each with ``add_parser`` and ``run``; what they share in `twin.cli.common`); the packages' root errors
are caught once and end in one line and a non-zero exit."""

from __future__ import annotations

import argparse
import logging
import signal
import sys

from twin.cli.common import EXIT_ERROR, OneLineParser
from twin.cli import calibrate, consumer, design, geometry, producer, rapid, run, scene, tune, view, vision_replay

#: The commands, in the order --help lists them: each a module with ``add_parser(sub)`` and ``run(args)``.
COMMANDS = (scene, run, producer, rapid, vision_replay, view, geometry, tune, design, calibrate, consumer)


def package_version() -> str:
    """The version the package was installed at (its one place is pyproject.toml's ``version``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("irb120-twin")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="twin",
        description="Digital-twin testbench of the vision-guided ABB IRB 120 (two C270 webcams, file "
        "semaphores, an emulated IRC5).",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-v info, -vv debug)")
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}",
                        help="the installed package's version, and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for command in COMMANDS:
        command.add_parser(sub)
    return parser






#: The commands whose --out is a folder (the others' is a file, or they have none).
OUT_FOLDER_COMMANDS = ("scene", "run", "geometry", "tune", "design", "calibrate")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
        format="%(levelname)s %(name)s: %(message)s",
    )
    from controller.errors import ControllerError
    from twin.errors import TwinError

    roots: tuple[type[Exception], ...] = (ControllerError, TwinError)
    try:
        from vision.errors import VisionError

        roots += (VisionError,)
    except ImportError:
        pass
    previous = _stop_on_sigterm()
    try:
        if args.command in OUT_FOLDER_COMMANDS:  # an output folder: proven writable before the work
            from twin.experiment.record import check_out_dir

            check_out_dir(args.out)
        return args.func(args)
    except roots as exc:
        print(f"twin {args.command}: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:  # the operating system's errors, once: the file and what went wrong
        print(f"twin {args.command}: {os_error_line(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:  # Ctrl-C where a command has no stop of its own: one line, the shell's code
        print(f"twin {args.command}: interrupted (Ctrl-C or SIGTERM); what was being written may be incomplete", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _stop_on_sigterm():
    """SIGTERM (a service manager's stop, ``kill``) stops a command as Ctrl-C does: its records closed, its
    summary printed. It also stops a command started in the background by a script, whose SIGINT the shell
    ignores. Returns the handler it replaced (None off the main thread, where signals cannot be set)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)


def os_error_line(exc: OSError) -> str:
    """One line for an operating-system error: what failed, on which file, and what is needed."""
    import errno

    what = exc.strerror or str(exc)
    where = f" {exc.filename}" if exc.filename else ""
    hint = {errno.ENOSPC: "free some space or choose another --out",
            errno.EDQUOT: "free some space or choose another --out",
            errno.EACCES: "a folder this user may write into is needed",
            errno.EPERM: "a folder this user may write into is needed",
            errno.EROFS: "a writable folder is needed",
            errno.ENOTDIR: "a folder is needed there, not a file",
            errno.EEXIST: "a folder is needed there, not a file",
            errno.EISDIR: "a file is needed there, not a folder"}.get(exc.errno, "")
    return f"{what}:{where}" + (f" ({hint})" if hint else "")
