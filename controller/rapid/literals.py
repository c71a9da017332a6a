"""Controller room: the reader of RAPID aggregate literals (``[...]`` of numbers, TRUE/FALSE, strings)."""

from __future__ import annotations

import re

from controller.errors import RapidDataError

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
