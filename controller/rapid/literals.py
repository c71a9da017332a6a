"""Controller room: the reader of RAPID aggregate literals (``[...]`` of numbers, TRUE/FALSE, strings)."""

from __future__ import annotations

import re

from controller.errors import RapidDataError
from controller.numbers import NUM_MAX, in_num_range

_TOKEN = re.compile(
    r"""\s*(?:(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|(?P<bool>TRUE|FALSE)
    |(?P<str>"[^"]*")|(?P<punct>[\[\],]))""",
    re.VERBOSE | re.IGNORECASE,
)


def parse_aggregate(text: str):
    """Read a RAPID aggregate literal (``[...]`` of numbers, TRUE/FALSE, strings) into nested lists."""
    tokens = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise RapidDataError(f"unexpected text in RAPID literal at {pos}: {text[pos:pos + 20]!r}")
        pos = m.end()
        if m.group("num") is not None:
            tokens.append(float(m.group("num")))
        elif m.group("bool") is not None:
            tokens.append(m.group("bool").upper() == "TRUE")
        elif m.group("str") is not None:
            tokens.append(m.group("str")[1:-1])
        else:
            tokens.append(m.group("punct"))
        while pos < len(text) and text[pos].isspace():
            pos += 1

    def value(i):
        tok = tokens[i] if i < len(tokens) else None
        if tok == "[":
            items, i = [], i + 1
            if i < len(tokens) and tokens[i] == "]":
                return items, i + 1
            while True:
                item, i = value(i)
                items.append(item)
                if i < len(tokens) and tokens[i] == ",":
                    i += 1
                    continue
                if i < len(tokens) and tokens[i] == "]":
                    return items, i + 1
                raise RapidDataError(f"RAPID literal: expected ',' or ']' in {text!r}")
        if tok is None or tok in (",", "]"):
            raise RapidDataError(f"RAPID literal: expected a value in {text!r}")
        return tok, i + 1

    result, end = value(0)
    if end != len(tokens):
        raise RapidDataError(f"RAPID literal: trailing text after the value in {text!r}")
    return result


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
