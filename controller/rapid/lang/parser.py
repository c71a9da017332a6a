"""Controller room (RAPID language): RAPID text to `controller.rapid.lang.ast` nodes, on lark's LALR parser
with the grammar in ``rapid.lark`` (written for this project from the kernel manual's syntax).

Load errors are `LoadError`s holding `Diagnostic`s (file, line, column, message), worded as the controller
words them: what is wrong, where, and the fix. A block left open (IF without ENDIF, ...) is named with the
line that opened it. Limits that keep a hostile file from costing unbounded time or memory: the module's
size (`MAX_MODULE_BYTES`) and its nesting depth (`MAX_NESTING`) [assumed: the controller has limits of its
own, not documented]."""

from __future__ import annotations

import difflib
import functools
import re
from dataclasses import dataclass
from pathlib import Path

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from controller.errors import ControllerError
from controller.numbers import NUM_MAX
from controller.rapid.lang import ast

MAX_MODULE_BYTES = 2_000_000
MAX_NESTING = 64


@dataclass(frozen=True)
class Diagnostic:
    file: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}: {self.message}"


class LoadError(ControllerError):
    """A module that does not load: one or more diagnostics, one line each."""

    def __init__(self, diagnostics: list[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


def _lark_cache() -> str | bool:
    """Where lark keeps the built parser between processes (0.5 s a start saved): a file in the user's own cache
    folder (`controller.userdirs.cache_root`), made private;
    never a shared temporary folder, where anyone could plant a pickle. Lark checks the grammar's hash in it, and
    rebuilds (and goes on) when the file is stale or damaged. False (no cache) when the folder cannot be made."""
    import os
    import stat

    from controller.userdirs import cache_root

    d = cache_root() / "lark"
    try:
        d.mkdir(parents=True, exist_ok=True, mode=0o700)
        st = os.lstat(d)
        if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
            return False  # a link, another user's, or writable by others: not a place to load a pickle from
    except OSError:
        return False
    import lark

    return str(d / f"rapid-grammar-lark{lark.__version__}.cache")


@functools.lru_cache(maxsize=1)
def _lark() -> Lark:
    grammar = (Path(__file__).with_name("rapid.lark")).read_text()
    # the basic lexer: RAPID's keywords are reserved words everywhere (a contextual lexer would take IF as a name
    # where only a name can come)
    return Lark(grammar, parser="lalr", lexer="basic", propagate_positions=True, maybe_placeholders=False,
                start=["start", "value_literal"], cache=_lark_cache())


class _ToValue(Transformer):
    """A value literal's tree as nested lists of floats, bools and strings."""

    def value_literal(self, c):
        return c[0]

    def lit_num(self, c):
        return float(c[0])

    def lit_pos(self, c):
        return float(c[1])

    def lit_neg(self, c):
        return -float(c[1])

    def lit_str(self, c):
        return _unquote(str(c[0]))

    def lit_word(self, c):
        word = str(c[0]).upper()
        if word not in ("TRUE", "FALSE"):
            raise ControllerError(f"the name {str(c[0])[:20]!r}: a literal holds numbers, TRUE/FALSE, strings and "
                                  "aggregates of them, no names")
        return word == "TRUE"

    def lit_empty(self, c):
        return []

    def lit_agg(self, c):
        return list(c)


def parse_value(text: str):
    """A RAPID value literal (the grammar's ``value_literal``) as nested lists; `ControllerError` with where it is
    wrong and what is accepted. Linear in the text (LALR); its depth is bounded by the caller."""
    try:
        return _ToValue().transform(_lark().parse(text, start="value_literal"))
    except VisitError as exc:
        raise exc.orig_exc from None
    except UnexpectedEOF:
        raise ControllerError(f"RAPID literal {text[:40]!r}: it ends before the value does (an aggregate not "
                              "closed?)") from None
    except UnexpectedInput as exc:
        at = getattr(exc, "column", "?")
        raise ControllerError(f"RAPID literal {text[:40]!r}: unexpected text at column {at}; expected a number, "
                              "TRUE/FALSE, a string or an aggregate [..., ...] of them") from None


_BLOCKS = {"module": "endmodule", "proc": "endproc", "func": "endfunc", "trap": "endtrap", "if": "endif",
           "while": "endwhile", "for": "endfor", "test": "endtest", "record": "endrecord"}
_ENDS = {v: k for k, v in _BLOCKS.items()}
_WORD = re.compile(r'"(?:[^"\n]|"")*"|![^\n]*|[A-Za-z][A-Za-z0-9_]*|[;(){}\[\]]|\n')


def _block_check(text: str, file: str) -> list[Diagnostic]:
    """Blocks opened and not closed, or closed by the wrong END, with the line that opened them; and the
    nesting limit. Runs before the parser so that these errors name both lines."""
    stack: list[tuple[str, int, int]] = []
    line, line_start = 1, 0
    pending_if: tuple[int, int] | None = None  # an IF whose THEN has not come yet (a compact IF has none)
    depth = 0
    for m in _WORD.finditer(text):
        w = m.group(0)
        if w == "\n":
            line += 1
            line_start = m.end()
            continue
        if w[0] in '"!':
            continue
        col = m.start() - line_start + 1
        if w in "([{":
            depth += 1
            if depth > MAX_NESTING:
                return [Diagnostic(file, line, col, f"expressions nested deeper than {MAX_NESTING} levels: "
                                   "split the expression")]
            continue
        if w in ")]}":
            depth = max(0, depth - 1)
            continue
        if w == ";":
            pending_if = None
            continue
        k = w.lower()
        if k == "if":
            pending_if = (line, col)
            continue
        if k == "then" and pending_if is not None:
            stack.append(("if", *pending_if))
            pending_if = None
        elif k in _BLOCKS and k != "if":
            stack.append((k, line, col))
        elif k in _ENDS:
            want = _ENDS[k]
            if not stack:
                art = "an" if want[0] in "aeiou" else "a"
                return [Diagnostic(file, line, col, f"{w.upper()} without {art} {want.upper()} to close")]
            top, l0, _ = stack[-1]
            if want not in (b[0] for b in stack):
                art = "an" if want[0] in "aeiou" else "a"
                return [Diagnostic(file, line, col, f"{w.upper()} without {art} {want.upper()} to close (the {top.upper()} "
                                   f"of line {l0} is still open: end it with {_BLOCKS[top].upper()})")]
            if top != want:
                return [Diagnostic(file, line, col, f"missing {_BLOCKS[top].upper()} for the {top.upper()} of line "
                                   f"{l0}: found {w.upper()}; add {_BLOCKS[top].upper()} before it")]
            stack.pop()
        if len(stack) > MAX_NESTING:
            return [Diagnostic(file, line, col, f"blocks nested deeper than {MAX_NESTING} levels: move the inner "
                               "ones into a routine")]
    if stack:
        top, l0, c0 = stack[-1]
        return [Diagnostic(file, l0, c0, f"missing {_BLOCKS[top].upper()} for the {top.upper()} of line {l0}: "
                           "the file ends before it")]
    return []


_FRIENDLY = {"ASSIGN": "':='", "EQ": "'='", "NE": "'<>'", "LE": "'<='", "GE": "'>='", "LT": "'<'", "GT": "'>'",
             "PLUS": "'+'", "MINUS": "'-'", "STAR": "'*'", "SLASH": "'/'", "SEMICOLON": "';'", "COMMA": "','",
             "LPAR": "'('", "RPAR": "')'", "LSQB": "'['", "RSQB": "']'", "LBRACE": "'{'", "RBRACE": "'}'",
             "COLON": "':'", "DOT": "'.'", "BACKSLASH": "'\\'", "VBAR": "'|'", "NAME": "a name",
             "NUMBER": "a number", "STRING": "a string", "$END": "the end of the file"}


def _expected(names) -> str:
    out = sorted({_FRIENDLY.get(n, n if n.isupper() else n) for n in names if not n.startswith("__")})
    if len(out) > 8:
        out = out[:8] + ["..."]
    return ", ".join(out)


def _syntax_error(exc: UnexpectedInput, text: str, file: str) -> Diagnostic:
    if isinstance(exc, UnexpectedCharacters):
        ch = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else "?"
        return Diagnostic(file, exc.line, exc.column, f"unexpected character {ch!r}: RAPID text is names, numbers, "
                          "strings in double quotes, operators and ! comments")
    if isinstance(exc, UnexpectedEOF):
        lines = text.count("\n") + 1
        return Diagnostic(file, lines, 1, f"the file ends in the middle of a statement; expected {_expected(exc.expected)}")
    assert isinstance(exc, UnexpectedToken)
    tok = exc.token
    if tok.type == "$END":
        return Diagnostic(file, max(1, text.count("\n")), 1, f"the file ends here; expected {_expected(exc.expected)}")
    got = repr(str(tok))
    hint = ""
    if "SEMICOLON" in exc.expected and tok.type != "$END":
        hint = "; is a ';' missing at the end of the previous statement?"
    return Diagnostic(file, tok.line or 1, tok.column or 1, f"unexpected {got}; expected {_expected(exc.expected)}{hint}")


def _pos(meta) -> tuple[int, int]:
    return getattr(meta, "line", 0) or 0, getattr(meta, "column", 0) or 0


class _LiteralOutOfRange(Exception):
    def __init__(self, line: int, col: int, text: str):
        super().__init__(text)
        self.line, self.col, self.text = line, col, text


def _tok(t: Token) -> tuple[int, int]:
    return t.line or 0, t.column or 0


def _unquote(s: str) -> str:
    """A RAPID string literal's value: ``""`` is a quote, ``\\\\`` a backslash, ``\\hh`` a character code."""
    body = s[1:-1].replace('""', '"')
    return re.sub(r"\\(\\|[0-9A-Fa-f]{2})", lambda m: "\\" if m.group(1) == "\\" else chr(int(m.group(1), 16)), body)


@v_args(meta=True)
class _ToAst(Transformer):
    # ------------------------------------------------------------------ expressions
    def num(self, meta, c):
        v = float(c[0])
        if not v <= NUM_MAX:  # 1E400 is infinity to Python: a load error here, never a value
            raise _LiteralOutOfRange(*_tok(c[0]), str(c[0]))
        return ast.Num(*_tok(c[0]), v, str(c[0]))

    def string(self, meta, c):
        return ast.Str(*_tok(c[0]), _unquote(str(c[0])))

    def field(self, meta, c):
        return ast.Field(*_pos(meta), str(c[0]))

    def index(self, meta, c):
        return ast.Index(*_pos(meta), list(c))

    def ref(self, meta, c):
        return ast.Ref(*_tok(c[0]), str(c[0]), list(c[1:]))

    def target(self, meta, c):
        return ast.Ref(*_tok(c[0]), str(c[0]), list(c[1:]))

    def call(self, meta, c):
        args = c[1] if len(c) > 1 and isinstance(c[1], list) else []
        sel = [x for x in c[1:] if isinstance(x, (ast.Field, ast.Index))]
        return ast.Call(*_tok(c[0]), str(c[0]), args, sel)

    def args(self, meta, c):
        return ast.CondArgs(c) if any(a.kind == "opt_cond" for a in c) else list(c)

    def opt_arg_cond(self, meta, c):
        return ast.Arg(*_pos(meta), "opt_cond", str(c[0]), ast.Ref(*_tok(c[1]), str(c[1]), []))

    def req_arg(self, meta, c):
        return ast.Arg(*_pos(meta), "req", None, c[0])

    def opt_arg(self, meta, c):
        return ast.Arg(*_pos(meta), "opt", str(c[0]), c[2] if len(c) > 2 else None)

    def opt_arg_eq(self, meta, c):
        return ast.Arg(*_pos(meta), "opt_eq", str(c[0]), c[2])

    def aggregate(self, meta, c):
        return ast.Aggregate(*_pos(meta), list(c))

    def binop(self, meta, c):
        return ast.BinOp(*_tok(c[1]), str(c[1]).lower(), c[0], c[2])

    def unop(self, meta, c):
        return ast.UnOp(*_tok(c[0]), str(c[0]).lower(), c[1])

    # ------------------------------------------------------------------ statements
    def stmts(self, meta, c):
        return list(c)

    def assign(self, meta, c):
        return ast.Assign(*_pos(meta), c[0], c[2])

    def pcall(self, meta, c):
        return ast.ProcCall(*_tok(c[0]), str(c[0]), c[1] if len(c) > 1 else [])

    def late_pcall(self, meta, c):
        name = c[0].value if isinstance(c[0], ast.Str) else "%late%"
        return ast.ProcCall(*_pos(meta), name, c[1] if len(c) > 1 else [], late=c[0])

    def connect_stmt(self, meta, c):
        return ast.Connect(*_pos(meta), c[1], str(c[3]))

    def alias_decl(self, meta, c):
        c = [x for x in c if not (isinstance(x, Token) and x.type in ("LOCAL", "ALIAS"))]
        return ("alias", str(c[1]), str(c[0]))

    def if_stmt(self, meta, c):
        branches = [(c[1], c[3])]
        orelse = None
        for x in c[4:]:
            if isinstance(x, tuple) and x[0] == "elseif":
                branches.append((x[1], x[2]))
            elif isinstance(x, tuple) and x[0] == "else":
                orelse = x[1]
        return ast.If(*_pos(meta), branches, orelse)

    def elseif(self, meta, c):
        return ("elseif", c[1], c[3])

    def else_part(self, meta, c):
        return ("else", c[1])

    def compact_if(self, meta, c):
        return ast.If(*_pos(meta), [(c[1], [c[2]])], None, compact=True)

    def while_stmt(self, meta, c):
        return ast.While(*_pos(meta), c[1], c[3])

    def for_stmt(self, meta, c):
        # FOR name FROM a TO b [STEP s] DO stmts ENDFOR
        start, stop = c[3], c[5]
        step = c[7] if isinstance(c[6], Token) and c[6].type == "STEP" else None
        return ast.For(*_pos(meta), str(c[1]), start, stop, step, c[-2])

    def test_stmt(self, meta, c):
        cases = [x[1:] for x in c[2:] if isinstance(x, tuple) and x[0] == "case"]
        default = next((x[1] for x in c[2:] if isinstance(x, tuple) and x[0] == "default"), None)
        return ast.Test(*_pos(meta), c[1], cases, default)

    def case_clause(self, meta, c):
        return ("case", list(c[1:-1]), c[-1])

    def default_clause(self, meta, c):
        return ("default", c[1])

    def return_stmt(self, meta, c):
        return ast.Return(*_pos(meta), c[1] if len(c) > 1 else None)

    def raise_stmt(self, meta, c):
        return ast.Raise(*_pos(meta), c[1] if len(c) > 1 else None)

    def retry_stmt(self, meta, c):
        return ast.Retry(*_pos(meta))

    def trynext_stmt(self, meta, c):
        return ast.TryNext(*_pos(meta))

    def exit_stmt(self, meta, c):
        return ast.Exit(*_pos(meta))

    def goto_stmt(self, meta, c):
        return ast.Goto(*_pos(meta), str(c[1]))

    def label(self, meta, c):
        return ast.Label(*_pos(meta), str(c[0]))

    # ------------------------------------------------------------------ declarations
    def storage(self, meta, c):
        return " ".join(str(t).lower() for t in c)

    def dims(self, meta, c):
        return ("dims", list(c))

    def data_decl(self, meta, c):
        c = list(c)
        local = isinstance(c[0], Token) and c[0].type == "LOCAL"
        if local:
            c = c[1:]
        storage, typ, name = c[0], str(c[1]), c[2]
        dims = init = None
        for x in c[3:]:
            if isinstance(x, tuple) and x[0] == "dims":
                dims = x[1]
            elif not (isinstance(x, Token) and x.type == "ASSIGN"):
                init = x
        return ast.DataDecl(*_tok(name), storage, typ, str(name), dims, init, local)

    def access(self, meta, c):
        return str(c[0]).lower()

    def param_dims(self, meta, c):
        return ("array", 1)

    def param(self, meta, c):
        c = list(c)
        access = "in"
        if isinstance(c[0], str) and not isinstance(c[0], Token):
            access, c = c[0], c[1:]
        array = 0
        if c and isinstance(c[-1], tuple):
            array = 1
            c = c[:-1]
        return ast.Param(*_tok(c[1]), access, str(c[0]), str(c[1]), array=array)

    def opt_params(self, meta, c):
        return ("optional", list(c))

    def params(self, meta, c):
        out, group = [], 0
        for x in c:
            if isinstance(x, tuple):
                group += 1
                for p in x[1]:
                    p.optional = True
                    p.group = group if len(x[1]) > 1 else None
                    out.append(p)
            else:
                out.append(x)
        return ("params", out)

    def decls(self, meta, c):
        return ("decls", list(c))

    def backward(self, meta, c):
        return ("backward", c[1])

    def error_list(self, meta, c):
        return list(c)

    def error_clause(self, meta, c):
        numbers = c[1] if len(c) > 2 else None
        return ("error", c[-1], numbers)

    def undo_clause(self, meta, c):
        return ("undo", c[1])

    def _routine(self, kind, meta, c):
        c = list(c)
        local = isinstance(c[0], Token) and c[0].type == "LOCAL"
        if local:
            c = c[1:]
        rtype = None
        if kind == "func":
            rtype, name = str(c[1]), c[2]
        else:
            name = c[1]
        r = ast.Routine(*_tok(name), kind, str(name), rtype, [], [], [], local=local,
                        end_line=getattr(meta, "end_line", 0) or 0)
        bodies = [x for x in c if isinstance(x, list)]
        r.body = bodies[0] if bodies else []
        for x in c:
            if isinstance(x, tuple):
                if x[0] == "params":
                    r.params = x[1]
                elif x[0] == "decls":
                    r.decls = x[1]
                elif x[0] == "backward":
                    r.backward = x[1]
                elif x[0] == "error":
                    r.error, r.error_numbers = x[1], x[2]
                elif x[0] == "undo":
                    r.undo = x[1]
        return r

    def proc(self, meta, c):
        return self._routine("proc", meta, c)

    def func(self, meta, c):
        return self._routine("func", meta, c)

    def trap(self, meta, c):
        return self._routine("trap", meta, c)

    def record_field(self, meta, c):
        return (str(c[0]), str(c[1]))

    def record_decl(self, meta, c):
        return ast.Record(*_tok(c[1]), str(c[1]), [x for x in c if isinstance(x, tuple)])

    def module_attrs(self, meta, c):
        return ("attrs", [str(t).lower() for t in c])

    def module(self, meta, c):
        name = c[1]
        m = ast.Module(*_tok(name), str(name), [], [], [], [])
        for x in c[2:]:
            if isinstance(x, tuple) and x[0] == "attrs":
                m.attrs = x[1]
            elif isinstance(x, ast.DataDecl):
                m.data.append(x)
            elif isinstance(x, ast.Routine):
                m.routines.append(x)
            elif isinstance(x, ast.Record):
                m.records.append(x)
            elif isinstance(x, tuple) and x[0] == "alias":
                m.aliases.append((x[1], x[2]))
        return m

    def start(self, meta, c):
        return list(c)


#: the header of a RAPID program file as RobotStudio and controller backups write it before MODULE:
#: ``%%%`` / ``VERSION:1`` / ``LANGUAGE:ENGLISH`` / ``%%%`` (issue 36's tally: 7 of 51 public programs carry it)
_FILE_HEADER = re.compile(r"\A[ \t\r\n]*%%%[ \t]*\r?\n(?:[ \t]*[A-Za-z_][A-Za-z0-9_]*[ \t]*:[^\n%]*\r?\n){0,16}"
                          r"[ \t]*%%%[ \t]*(?=\r?\n|\Z)")


def strip_file_header(text: str) -> str:
    """The text with its ``%%%`` file header (if any) blanked, its lines kept, so that every later line and column
    is where the file has it."""
    m = _FILE_HEADER.match(text)
    if m is None:
        return text
    return "\n" * text.count("\n", 0, m.end()) + text[m.end():]


def parse_text(text: str, file: str = "<module>") -> list[ast.Module]:
    """The modules in a RAPID text, or a `LoadError` naming the first syntax error."""
    text = strip_file_header(text)
    if len(text) > MAX_MODULE_BYTES:
        raise LoadError([Diagnostic(file, 1, 1, f"the module is {len(text)} characters; the twin loads at most "
                                    f"{MAX_MODULE_BYTES}: split it into several modules")])
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise LoadError([Diagnostic(file, line, 1, "the file holds NUL bytes: it is not a RAPID text file "
                                    "(.mod, .sys or .prg)")])
    blocks = _block_check(text, file)
    try:
        tree = _lark().parse(text, start="start")
    except UnexpectedInput as exc:
        raise LoadError(blocks or [_syntax_error(exc, text, file)]) from None
    if blocks:
        raise LoadError(blocks)
    try:
        modules = _ToAst().transform(tree)
    except VisitError as exc:
        e = exc.orig_exc
        if isinstance(e, _LiteralOutOfRange):
            raise LoadError([Diagnostic(file, e.line, e.col, f"the number {e.text[:40]} is beyond RAPID's num range "
                                        f"(at most {NUM_MAX:.8g} in magnitude)")]) from None
        if isinstance(e, RecursionError):
            raise LoadError([Diagnostic(file, 1, 1, f"the module nests too deeply to load (limit {MAX_NESTING})")]) from None
        raise
    except RecursionError:
        raise LoadError([Diagnostic(file, 1, 1, f"the module nests too deeply to load (limit {MAX_NESTING})")]) from None
    for m in modules:
        m.source = file
    return modules


def read_module_file(path: Path | str) -> tuple[str, str]:
    """A module file's text (ISO-8859-1, as the controller's files are) and the name used in messages."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise LoadError([Diagnostic(str(path), 0, 0, f"cannot read the module: {exc.strerror}")]) from None
    if not p.is_file():
        raise LoadError([Diagnostic(str(path), 0, 0, "not a file: give a .mod, .sys or .prg file")])
    if size > MAX_MODULE_BYTES:
        raise LoadError([Diagnostic(p.name, 1, 1, f"the module is {size} bytes; the twin loads at most "
                                    f"{MAX_MODULE_BYTES}: split it into several modules")])
    raw = p.read_bytes()
    return raw.decode("latin-1"), p.name


def closest(name: str, names) -> str:
    """``"; did you mean 'X'?"`` for the closest of ``names`` (case-insensitively), or ''."""
    lower = {n.lower(): n for n in names}
    m = difflib.get_close_matches(name.lower(), list(lower), n=1, cutoff=0.7)
    return f"; did you mean {lower[m[0]]!r}?" if m else ""
