"""Controller room: the controller's configuration files (``SYS.cfg``, ``EIO.cfg``, ...) read with a grammar of
their own (``cfg.lark``), into types and instances of attributes; errors are `LoadError`s with the file, line
and column of the problem, as a module's are.

Format [code: the kernel facts, section 1]: ``DOMAIN:CFG_1.0:<major>:<minor>::``, then blocks that start
with a ``#`` line, a ``TYPE:`` line and instances separated by blank lines; an attribute is ``-Name value``
(a quoted string or a number) or a flag (``-MotionTask``); a line ending in ``\\`` goes on in the next.
Types and attributes the twin does not use are kept and ignored (a real file holds many).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

from lark import Lark, Transformer, v_args
from lark.exceptions import UnexpectedInput

from controller.rapid.lang.parser import Diagnostic, LoadError

MAX_CFG_BYTES = 4_000_000


@dataclass
class Instance:
    attrs: dict  # lower-case attribute name -> value (str, float, tuple of floats, or True for a flag)
    line: int
    spelling: dict = field(default_factory=dict)  # lower-case name -> the name as written

    def get(self, name: str, default=None):
        return self.attrs.get(name.lower(), default)


@dataclass
class CfgFile:
    file: str
    domain: str  # SYS, EIO, MOC, SIO, ...
    version: str
    types: dict  # TYPE (upper case) -> [Instance]

    def instances(self, type_name: str) -> list[Instance]:
        return self.types.get(type_name.upper(), [])


@functools.lru_cache(maxsize=1)
def _lark() -> Lark:
    grammar = Path(__file__).with_name("cfg.lark").read_text()
    return Lark(grammar, parser="lalr", lexer="basic", propagate_positions=True, maybe_placeholders=False)


@v_args(meta=True)
class _ToCfg(Transformer):
    def string(self, meta, c):
        return str(c[0])[1:-1]

    def number(self, meta, c):
        parts = [float(x) for x in str(c[0]).split(",")]
        return parts[0] if len(parts) == 1 else tuple(parts)

    def word(self, meta, c):
        return str(c[0])

    def attr(self, meta, c):
        return (str(c[0]), c[1] if len(c) > 1 else True)

    def instance(self, meta, c):
        inst = Instance({}, meta.line)
        for name, value in c:
            inst.attrs[name.lower()] = value
            inst.spelling[name.lower()] = name
        return inst

    def block(self, meta, c):
        if not c:
            return None
        return (str(c[0])[:-1].upper(), [x for x in c[1:] if isinstance(x, Instance)], c[0].line)

    def start(self, meta, c):
        return c


def parse_cfg(text: str, file: str = "<cfg>") -> CfgFile:
    """A configuration file's types and instances, or a `LoadError` naming the first syntax error."""
    if len(text) > MAX_CFG_BYTES:
        raise LoadError([Diagnostic(file, 1, 1, f"the file is {len(text)} characters; the twin reads at most "
                                    f"{MAX_CFG_BYTES}")])
    if "\x00" in text:
        raise LoadError([Diagnostic(file, text.count("\n", 0, text.index("\x00")) + 1, 1,
                                    "the file holds NUL bytes: it is not a configuration file")])
    if not text.endswith("\n"):
        text += "\n"
    try:
        tree = _lark().parse(text)
    except UnexpectedInput as exc:
        line, col = getattr(exc, "line", 1), getattr(exc, "column", 1)
        got = text.splitlines()[line - 1].strip()[:40] if 0 < line <= len(text.splitlines()) else ""
        if line <= 1:
            hint = "the first line is the header DOMAIN:CFG_1.0:<major>:<minor>:: (as SYS:CFG_1.0:6:0::)"
        else:
            hint = ("a block is a '#' line, a TYPE: line and instances of -Attribute value; "
                    "a line that goes on ends with '\\'")
        raise LoadError([Diagnostic(file, line, col, f"cannot read {got!r}: {hint}")]) from None
    parts = _ToCfg().transform(tree)
    header = str(parts[0])
    domain, _, rest = header.partition(":")
    types: dict[str, list[Instance]] = {}
    for b in parts[1:]:
        if b is None:
            continue
        name, insts, _line = b
        types.setdefault(name, []).extend(insts)
    return CfgFile(file, domain.upper(), rest.split("::")[0], types)


def read_cfg(path: Path | str) -> CfgFile:
    p = Path(path)
    try:
        if p.stat().st_size > MAX_CFG_BYTES:
            raise LoadError([Diagnostic(p.name, 1, 1, f"the file is over {MAX_CFG_BYTES} bytes")])
        text = p.read_bytes().decode("latin-1")
    except OSError as exc:
        raise LoadError([Diagnostic(str(p), 0, 0, f"cannot read the configuration: {exc.strerror}")]) from None
    return parse_cfg(text, p.name)
