"""Twin room: the `twin` command line (`twin.cli.main`), one module per command group.

`main` here is the entry point, and imports nothing of its own before it stands guard: Ctrl-C or SIGTERM at any
instant — while the command's modules import (a second or more on a fresh machine), while it parses its
arguments, while it works — ends it with one line and the shell's code 130, never a traceback."""

import sys

__all__ = ["build_parser", "main"]


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _interrupt)  # SIGTERM as Ctrl-C from the first instruction on
    try:
        from twin.cli.main import main as run

        return run(argv)
    except KeyboardInterrupt:  # before (or after) the command's own handler: its imports, its parser
        try:
            print("twin: interrupted (Ctrl-C or SIGTERM) before the command began its work", file=sys.stderr)
        except (OSError, KeyboardInterrupt):
            pass
        return 130


def __getattr__(name: str):
    if name == "build_parser":
        from twin.cli.main import build_parser

        return build_parser
    raise AttributeError(name)
