"""Controller room: RAPID value literals read (``[...]`` of numbers, TRUE/FALSE, strings) by the RAPID grammar's
``value_literal``, with the bounds a client's text needs (its length, its depth, the num range)."""

from __future__ import annotations

import re

from controller.errors import RapidDataError
from controller.numbers import NUM_MAX, in_num_range

def parse_aggregate(text: str):
    """Read a RAPID value literal (a number, TRUE/FALSE, a string, or an aggregate ``[...]`` of them) into nested
    lists: the RAPID grammar's ``value_literal`` (`controller.rapid.lang.parser.parse_value`), the same terminals
    as a module's (a string's ``""`` is a quote, its ``\\hh`` a character). `RapidDataError` when it is not one."""
    from controller.errors import ControllerError
    from controller.rapid.lang.parser import parse_value

    try:
        return parse_value(str(text).strip())
    except RapidDataError:
        raise
    except ControllerError as exc:
        raise RapidDataError(str(exc)) from None


#: a literal a client or StrToVal may give is at most this long (a robtarget is about 100 characters; an
#: array of a thousand nums about 10 000) [assumed: the controller's own bound is not documented]
LITERAL_MAX_CHARS = 65_536


#: aggregates nest at most this deep in a literal (an array of robtargets is four levels) [assumed bound]: a deeper
#: one is refused before it is read, never Python's RecursionError
LITERAL_MAX_DEPTH = 16


def parse_num(text: str) -> float:
    """A client's number (a signal's value): finite and within RAPID's num range, or `RapidDataError`."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise RapidDataError(f"{str(text)[:20]!r} is not a number") from None
    if not in_num_range(v):
        raise RapidDataError(f"{str(text)[:20]!r} is not a finite number within RAPID's num range")
    return v


def parse_literal(text: str, max_chars: int = LITERAL_MAX_CHARS):
    """A RAPID value literal — a number, TRUE/FALSE, a string, or an aggregate of them — as nested lists, in
    linear time and with a bound on its length; never an expression, a name or a call (what StrToVal and RWS's
    ``symbol data set`` take). A number beyond the num range (``1E39``, ``1E400``) is refused. `RapidDataError`
    says what was wrong and what is accepted."""
    if not isinstance(text, str) or len(text) > max_chars:
        raise RapidDataError(f"a value of {len(text) if isinstance(text, str) else '?'} characters: at most {max_chars}")
    depth = 0
    for ch in re.sub(r'"[^"]*"', "", text):  # brackets outside strings
        depth += (ch == "[") - (ch == "]")
        if depth > LITERAL_MAX_DEPTH:
            raise RapidDataError(f"aggregates nested more than {LITERAL_MAX_DEPTH} deep")
    value = parse_aggregate(text)
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, float) and not in_num_range(v):
            raise RapidDataError(f"the number {v:g} is beyond RAPID's num range (at most {NUM_MAX:.8g} in magnitude)")
    return value
