"""Controller room (RAPID language, built-ins): the registry of the predefined routines — their signatures (for
the load-time check) and their implementations — and of the predefined data the chapters add. It imports no
chapter: a chapter imports it and registers what it defines (`builtin`, `not_emulated`, `PREDEFINED`), and
`controller.rapid.lang.builtins` lists the chapters.

A routine's implementation is ``impl(task, args)``: ``args`` maps each parameter's lower-case name to its
value (an `LRef` for VAR/INOUT parameters; absent optional parameters are missing, switches are True; a
parameter declared ``lazy`` is an `ast` expression with its frame, evaluated by the routine when it wants it).
Instructions that wait (moves, WaitTime) are generators, as the drivers expect (`controller.irc5.drivers`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from controller.irc5.controller import RapidError


@dataclass
class P:
    """A parameter: name as written, type ("anytype" for any), access, optional, switch."""

    name: str
    type: str
    access: str = "in"  # in, var, inout
    optional: bool = False
    switch: bool = False
    array: int = 0  # an open array parameter {*} (user routines)
    #: the routine gets the argument's expression and the caller's frame, ``(expr, frame)``, not its value: it
    #: evaluates it when it wants (WaitUntil's Cond, again and again) or reads what it names (Present's OptPar)
    lazy: bool = False


@dataclass
class Sig:
    name: str
    kind: str  # proc or func
    params: list = field(default_factory=list)
    returns: str | None = None
    impl: object = None
    waits: bool = False
    #: the load-time check of a call beyond the signature: ``check(routine, args)`` -> a message or None (the
    #: routine is the calling one, an `ast.Routine`, or None at module level)
    check: object = None
    #: a name of the manuals the twin does not emulate (`recognise`): any arguments load, and it raises
    #: ERR_NOT_EMULATED when it runs
    recognised_only: bool = False

    # (computed once: a signature's parameters are not changed once it is made; every call matches against them)
    @cached_property
    def required(self) -> list:
        return [p for p in self.params if not p.optional]

    @cached_property
    def optional(self) -> dict:
        return {p.name.lower(): p for p in self.params if p.optional}


    noun: str = "argument"  # what a message calls an optional one: "argument" (predefined), "parameter" (user)


def routine_sig(r) -> Sig:
    """A user routine (`controller.rapid.lang.ast.Routine`) as a signature, for the check and the evaluator."""
    params = [P(p.name, p.type, p.access, p.optional, p.type.lower() == "switch", p.array) for p in r.params]
    return Sig(r.name, r.kind, params, r.rtype, noun="parameter")


def match_args(sig: Sig, args):
    """The arguments of a call against a signature: required ones by position, optional ones by name.

    Returns ``(pairs, problems)``: ``(parameter, argument)`` for each argument that matches, and
    ``(argument or None, message)`` for each that does not, and for a missing required one."""
    if sig.recognised_only:  # its parameters are not modelled: nothing to match, nothing bound
        return [], []
    req, opt = sig.required, sig.optional
    pairs, problems = [], []
    ri = 0
    for a in args:
        if a.kind == "req":
            if ri >= len(req):
                problems.append((a, f"{sig.name} takes {len(req)} required argument(s); this one is too many"))
                continue
            pairs.append((req[ri], a))
            ri += 1
        else:
            p = opt.get(a.name.lower())
            if p is None:
                names = [x.name for x in opt.values()]
                valid = ", ".join("\\" + n for n in names) or "none"
                problems.append((a, f"{sig.name} has no optional {sig.noun} \\{a.name} (it has {valid})"))
                continue
            pairs.append((p, a))
    if ri < len(req):
        problems.append((None, f"{sig.name}: the required argument {req[ri].name} ({req[ri].type}) is missing"))
    return pairs, problems


class ChapterState:
    """What a chapter keeps for each task, declared by the chapter (a subclass) and made on first use by
    ``task.state(TheState)``. The interpreter tells every state of a task when an interrupt is deleted
    (`forget`) and when a trap begins (`trap_starts`); the defaults do nothing."""

    def forget(self, intno: float) -> None:
        """The interrupt ``intno`` was deleted (IDelete): drop what refers to it."""

    def trap_starts(self) -> None:
        """A trap routine begins."""


BUILTINS: dict[str, Sig] = {}
#: predefined data the chapter modules add (name -> (type, value)), merged by `predefined_data`
PREDEFINED: dict[str, tuple] = {}


def builtin(name, kind, params=(), returns=None, waits=False, check=None):
    def deco(fn):
        BUILTINS[name.lower()] = Sig(name, kind, list(params), returns, fn, waits, check)
        return fn
    return deco


def recognise(name: str, kind: str) -> None:
    """A routine of the manuals (`controller.rapid.lang.reference`) the twin does not emulate: it loads with any
    arguments, and raises ERR_NOT_EMULATED, naming itself, when it runs."""
    def impl(task, a):
        raise RapidError("ERR_NOT_EMULATED", f"{name} is RAPID's (the reference manual's) and not emulated by the twin")
    BUILTINS[name.lower()] = Sig(name, kind, [], None, impl, recognised_only=True)


def not_emulated(name: str, kind: str, params=(), returns=None, why: str = ""):
    def impl(task, a):
        raise RapidError("ERR_NOT_EMULATED", f"{name} is not emulated by the twin{': ' + why if why else ''}")
    BUILTINS[name.lower()] = Sig(name, kind, list(params), returns, impl)
