"""Controller room (RAPID language): the syntax tree of a RAPID module. Every node has its line and column
(1-based); names keep their spelling for messages and are compared by ``key`` (lower case), as RAPID
compares them."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Node:
    line: int
    col: int

    @property
    def where(self) -> str:
        return f"line {self.line}, column {self.col}"


# ---------------------------------------------------------------------- expressions
@dataclass
class Num(Node):
    value: float
    text: str


@dataclass
class Str(Node):
    value: str


@dataclass
class Field(Node):
    name: str


@dataclass
class Index(Node):
    exprs: list


@dataclass
class Ref(Node):
    name: str
    selectors: list = field(default_factory=list)

    @property
    def key(self) -> str:
        return self.name.lower()


@dataclass
class Arg(Node):
    """An argument: ``kind`` is "req" (an expression), "opt" (``\\Name`` or ``\\Name:=expr``), "opt_eq"
    (``\\Name=expr``, the mistake of appendix B: refused by the check) or "opt_cond" (``\\Name?Par``: passed as
    ``\\Name:=Par`` when the calling routine's optional parameter Par is present, left out when it is absent
    [doc: the kernel manual's conditional argument]; ``expr`` is the reference to Par)."""

    kind: str
    name: str | None
    expr: object | None


@dataclass
class Call(Node):
    name: str
    args: list
    selectors: list = field(default_factory=list)

    @property
    def key(self) -> str:
        return self.name.lower()


@dataclass
class Aggregate(Node):
    items: list


@dataclass
class BinOp(Node):
    op: str  # lower case: + - * / div mod = <> < > <= >= and or xor
    left: object
    right: object


@dataclass
class UnOp(Node):
    op: str  # - + not
    operand: object


# ---------------------------------------------------------------------- statements
@dataclass
class Assign(Node):
    target: Ref
    expr: object
    uc: bool = False  # may call a user FUNC (set at load: controller.rapid.lang.interp.mark_calls)


@dataclass
class ProcCall(Node):
    name: str
    args: list
    late: object | None = None  # %"name"% : the expression that names the procedure at run time
    uc: bool = False  # may call a user FUNC (set at load: controller.rapid.lang.interp.mark_calls)

    @property
    def key(self) -> str:
        return self.name.lower()


@dataclass
class If(Node):
    branches: list  # [(condition, [statements])]
    orelse: list | None  # statements of ELSE, or None
    compact: bool = False
    uc: bool = False  # may call a user FUNC (set at load: controller.rapid.lang.interp.mark_calls)


@dataclass
class While(Node):
    cond: object
    body: list
    uc: bool = False  # may call a user FUNC (set at load: controller.rapid.lang.interp.mark_calls)


@dataclass
class For(Node):
    var: str
    start: object
    stop: object
    step: object | None
    body: list


@dataclass
class Test(Node):
    expr: object
    cases: list  # [([values], [statements])]
    default: list | None
    uc: bool = False  # may call a user FUNC (set at load: controller.rapid.lang.interp.mark_calls)


@dataclass
class Return(Node):
    expr: object | None
    uc: bool = False  # may call a user FUNC (set at load: controller.rapid.lang.interp.mark_calls)


@dataclass
class Raise(Node):
    expr: object | None


@dataclass
class Retry(Node):
    pass


@dataclass
class TryNext(Node):
    pass


@dataclass
class Exit(Node):
    pass


@dataclass
class Goto(Node):
    label: str


@dataclass
class Label(Node):
    name: str


@dataclass
class Connect(Node):
    """``CONNECT intno WITH trap;``: the interrupt number (a variable) bound to a trap routine."""

    target: Ref
    trap: str


# ---------------------------------------------------------------------- declarations
@dataclass
class DataDecl(Node):
    storage: str  # const, var, pers, task pers
    type: str
    name: str
    dims: list | None
    init: object | None
    local: bool = False

    @property
    def key(self) -> str:
        return self.name.lower()


@dataclass
class Param(Node):
    access: str  # in, inout, var, pers
    type: str
    name: str
    optional: bool = False
    group: int | None = None  # optional parameters given as alternatives (``\\a | b``) share a group
    array: int = 0  # dimensions of an open array ``{*}``

    @property
    def key(self) -> str:
        return self.name.lower()


@dataclass
class Routine(Node):
    kind: str  # proc, func, trap
    name: str
    rtype: str | None
    params: list
    decls: list
    body: list
    error: list | None = None
    error_numbers: list | None = None
    backward: list | None = None
    undo: list | None = None
    local: bool = False
    end_line: int = 0

    @property
    def key(self) -> str:
        return self.name.lower()


@dataclass
class Record(Node):
    name: str
    fields: list  # [(type, name)]


@dataclass
class Module(Node):
    name: str
    attrs: list
    data: list
    routines: list
    records: list
    source: str = ""  # the file's name, for messages
    aliases: list = field(default_factory=list)  # [(name, base type)]: ALIAS base name;

    @property
    def key(self) -> str:
        return self.name.lower()


class CondArgs(list):
    """The arguments of a call that holds a conditional one (``\\A?B``): the interpreter resolves them against the
    calling routine's present parameters, and only for such a call (one class test on the call's path)."""
