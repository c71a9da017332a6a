"""Controller room (RAPID language, interpreter): a routine's frame, the limits of execution and the signals of
control flow — RETURN, GOTO, RETRY, TRYNEXT, an error leaving a routine, EXIT — as the interpreter's
exceptions, and the clock's advance for statements that do not wait (`Tick`, `Slice`)."""

from __future__ import annotations

import sys

from controller.irc5.controller import RapidError, Wait

MAX_RETRIES = 4  # system parameter "No Of Retry" [doc: default 4]
MAX_CALL_DEPTH = 100  # [assumed]: the controller's stack limit is not documented

#: from this many routine calls deep, each call looks at the host's own stack (a call nested in expressions
#: costs many Python frames: ten calls of a FUNC in its RETURN, 95 deep, reached Python's RecursionError)
STACK_CHECK_DEPTH = 12
#: the interpreter's guard keeps this many of Python's frames free below its recursion limit
STACK_MARGIN = 350


def host_stack_deep() -> bool:
    """Whether the interpreter's Python stack is within `STACK_MARGIN` frames of the recursion limit (a walk of
    at most that many frames, done only for calls `STACK_CHECK_DEPTH` deep or more)."""
    try:
        sys._getframe(max(1, sys.getrecursionlimit() - STACK_MARGIN))
    except ValueError:
        return False
    return True


#: A statement takes no simulated time, but a loop that never waits must not stop the clock: after
#: TICK_STATEMENTS statements without a wait, the program yields STATEMENT_S per statement [assumed: the
#: IRC5's execution speed is not documented]. Programs that wait (every motion program) are unaffected.
TICK_STATEMENTS = 1000
STATEMENT_S = 20e-6
#: A FUNC called in an expression cannot wait; one that runs this many statements is stopped [assumed].
FUNC_STATEMENT_LIMIT = 1_000_000


class Tick(Wait):
    """The clock's advance for statements executed without a wait (not a wait of the program's)."""


class Slice(Tick):
    """The end of a task's turn on the wall clock (`controller.irc5.system.System.step`): the others have
    theirs, and the task goes on at once; no clock advance, no statements counted."""


# ---------------------------------------------------------------------- control flow signals
class Return(Exception):
    def __init__(self, value=None):
        self.value = value


class Goto(Exception):
    def __init__(self, label: str, node):
        self.label, self.node = label, node


class Propagate(Exception):
    """An error leaving a routine (no handler, or its handler's RAISE): the caller's handler may take it."""

    def __init__(self, err: RapidError):
        self.err = err


class Retry(Exception):
    pass


class TryNext(Exception):
    pass


class ProgramExit(Exception):
    """EXIT or Stop: the program ends (its cycle does not restart)."""


class Frame:
    __slots__ = ("routine", "module", "locals", "errno", "in_handler", "retries", "args_present", "fetched", "handled",
                 "caller", "names", "routines")

    def __init__(self, routine, module, caller=None, names=None, routines=None):
        self.routine, self.module = routine, module
        # what the routine's module sees: the task's data and routines, its own LOCAL ones over them
        self.names, self.routines = names, routines
        self.caller = caller  # the calling routine's frame (None: the task's entry, a trap: an execution level)
        self.fetched = None  # id(Call node) -> the value of a FUNC run before its expression (`Task._prefetch`)
        self.handled = None  # the error the ERROR handler is taking (RAISE; passes it on as it is)
        self.locals: dict = {}  # name -> its `storage.Cell`, or an `storage.LRef` (a VAR/INOUT argument)
        self.errno = 0.0
        self.in_handler = False
        self.retries = 0
        self.args_present: set[str] = set()
