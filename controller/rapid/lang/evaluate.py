"""Controller room (RAPID language, interpreter): evaluation — data declared and coerced to their types, names
looked up (a routine's own, its module's, the task's, the predefined), places selected (components, array
elements), expressions and RAPID's operators (num, string, pos and orient arithmetic; comparisons)."""

from __future__ import annotations

import math

from controller.errors import RapidDataError
from controller.irc5.controller import NUM_MAX, RapidError
from controller.rapid.lang import ast
from controller.rapid.lang import values as V
from controller.rapid.lang.flow import Frame
from controller.rapid.lang.storage import Cell, LRef, SignalCell, index_value


_REF, _NUM, _BINOP, _STR = ast.Ref, ast.Num, ast.BinOp, ast.Str
#: the operators of two nums that need no check beyond the result's range (division by zero, DIV and MOD are
#: `Evaluator._binop_general`'s)
_NUM_OPS = {"+": float.__add__, "-": float.__sub__, "*": float.__mul__, "<": float.__lt__, ">": float.__gt__,
            "<=": float.__le__, ">=": float.__ge__, "=": float.__eq__, "<>": float.__ne__}


class Evaluator:
    """The task's evaluation of data and expressions (a part of `controller.rapid.lang.interp.Task`)."""

    def literal(self, text, type_name: str, parsed: bool = False):
        """A value of ``type_name`` from a RAPID literal (StrToVal of a record, RWS ``symbol data set``): numbers,
        TRUE/FALSE, strings and aggregates of them, never an expression or a call (`parse_literal`). ``parsed``:
        ``text`` is what `parse_literal` already made of it (RWS parses outside the controller's lock)."""
        from controller.rapid.literals import parse_literal

        if not parsed:
            try:
                text = parse_literal(text)
            except RapidDataError as exc:
                raise RapidError("ERR_ARGVALUE", f"{exc}; a value is a literal (a number, TRUE/FALSE, a \"string\" "
                                 "or an aggregate [...] of them)") from None
        return self._coerce(text, type_name)

    # ------------------------------------------------------------------ declarations
    def _declare(self, d: ast.DataDecl, frame) -> Cell:
        t = V.canonical(d.type)
        if d.dims:
            dims = [int(self.eval(e, frame)) for e in d.dims]
            n = V.elements(dims)
            if n > V.DATA_BUDGET_ELEMENTS:
                raise RapidError("ERR_ARRAY_SIZE", f"{d.name} would hold {n} elements; a task's data holds at most "
                                 f"{V.DATA_BUDGET_ELEMENTS} (TWIN_RAPID_DATA_ELEMENTS sets the budget)")
            value = self._array(t, dims)
            if d.init is not None:
                value = self._coerce_array(self.eval(d.init, frame), t, dims, d)
        elif d.init is not None:
            value = self._coerce(self.eval(d.init, frame), t)
        else:
            value = V.default_value(t, self.records)
        return Cell(value, t, d.storage, d.name)

    def _array(self, t, dims):
        if len(dims) == 1:
            return V.Arr(t, [V.default_value(t, self.records) for _ in range(dims[0])])
        return V.Arr(t, [self._array(t, dims[1:]) for _ in range(dims[0])])

    def _coerce_array(self, v, t, dims, node):
        if not isinstance(v, list) or len(v) != dims[0]:
            raise RapidError("ERR_ARRAY_SIZE", f"{node.name}: the aggregate does not have {dims[0]} elements")
        if len(dims) == 1:
            return V.Arr(t, [self._coerce(x, t) for x in v])
        return V.Arr(t, [self._coerce_array(x, t, dims[1:], node) for x in v])

    def _coerce(self, v, t: str):
        """An aggregate (a Python list) made into a record of type t; other values checked against t."""
        t = V.canonical(t)
        if t == "anytype" or t in V.held_types():
            return V.copy_value(v)
        if isinstance(v, list):
            fields = self.records.get(t)
            if fields is None:
                raise RapidError("ERR_ARGVALUE", f"an aggregate cannot be a {t}")
            if len(v) != len(fields):
                raise RapidError("ERR_ARGVALUE", f"a {t} has {len(fields)} components, the aggregate {len(v)}")
            return V.Rec(t, [self._coerce(x, ft) for x, (_, ft) in zip(v, fields)])
        if t in ("num", "dnum"):
            if isinstance(v, bool) or not isinstance(v, float):
                raise RapidError("ERR_ARGVALUE", f"a {t} was expected, got {type_of(v)}")
            return v
        if t == "bool" and not isinstance(v, bool):
            raise RapidError("ERR_ARGVALUE", f"a bool was expected, got {type_of(v)}")
        if t == "string":
            if not isinstance(v, str):
                raise RapidError("ERR_ARGVALUE", f"a string was expected, got {type_of(v)}")
            if len(v) > V.STRING_MAX:
                raise RapidError("ERR_STRTOOLONG", f"a string holds at most {V.STRING_MAX} characters, got {len(v)}")
        if isinstance(v, V.Rec) and t in self.records and v.type != t:
            raise RapidError("ERR_ARGVALUE", f"a {t} was expected, got a {v.type}")
        return V.copy_value(v)

    # ------------------------------------------------------------------ names
    def _lookup(self, name: str, frame: Frame):
        k = name.lower()
        if k in frame.locals:
            return frame.locals[k]
        names = frame.names
        if k in names:
            return names[k]
        if k == "errno":
            return Cell(frame.errno, "num", "const", name)
        if k == "intno":
            return Cell(self.irq.intno_now, "num", "const", name)
        cell = self.predefined_cells.get(k)
        if cell is not None:
            return cell
        sig = self.shared.io.signals.get(k)
        if sig is not None:
            return SignalCell(sig)
        raise RapidError("ERR_REFUNKDAT", f"{name} is not declared")

    def signal(self, expr, want: str):
        """The signal an argument names (a signal-typed parameter: SetDO's Signal)."""
        if not isinstance(expr, ast.Ref) or expr.selectors:
            raise RapidError("ERR_NO_ALIASIO_DEF", f"a {want} argument is a signal's name")
        sig = self.shared.io.signals.get(expr.key)
        if sig is None:
            raise RapidError("ERR_SIG_NAME", f"no signal {expr.name!r} is configured (EIO.cfg)")
        if sig.rapid_type != want:
            raise RapidError("ERR_ARGVALUE", f"{expr.name} is a {sig.rapid_type}; a {want} was expected")
        return sig

    def _place(self, ref: ast.Ref, frame: Frame) -> LRef:
        base = self._lookup(ref.name, frame)
        path = list(base.path) if isinstance(base, LRef) else []
        cell = base.cell if isinstance(base, LRef) else base
        return self._select(cell, path, ref.selectors, frame, ref.name)

    def _select(self, cell: Cell, path: list, selectors, frame: Frame, name: str) -> LRef:
        """The place ``cell`` + ``path`` followed by the components and indices of ``selectors``."""
        cur = LRef(cell, path).get()
        for sel in selectors:
            if isinstance(sel, ast.Field):
                if not isinstance(cur, V.Rec):
                    raise RapidError("ERR_ARGVALUE", f"{name} has no component {sel.name}")
                names = [n for n, _ in self.records[cur.type]]
                try:
                    i = names.index(sel.name.lower())
                except ValueError:
                    raise RapidError("ERR_ARGVALUE", f"a {cur.type} has no component {sel.name}") from None
                path.append(("f", i))
                cur = cur.values[i]
            else:
                idx = tuple(self._num(self.eval(e, frame), "an index") for e in sel.exprs)
                path.append(("i", idx))
                cur = index_value(cur, idx)
        return LRef(cell, path)

    # ------------------------------------------------------------------ expressions
    def eval(self, e, frame: Frame):
        cls = e.__class__  # the tree's classes have no subclasses: one identity test each, the common ones first
        if cls is _REF:
            if not e.selectors:
                base = self._lookup(e.name, frame)
                return base.get() if base.__class__ is LRef else base.value
            return self._place(e, frame).get()
        if cls is _NUM:
            return e.value
        if cls is _BINOP:
            return self._binop(e, frame)
        if cls is _STR:
            return e.value
        if isinstance(e, ast.UnOp):
            v = self.eval(e.operand, frame)
            if e.op == "not":
                if not isinstance(v, bool):
                    raise RapidError("ERR_ARGVALUE", f"NOT needs a bool, got {type_of(v)}")
                return not v
            if isinstance(v, float):
                return -v if e.op == "-" else v
            if isinstance(v, V.Rec) and v.type == "pos":
                return V.Rec("pos", [-x if e.op == "-" else x for x in v.values])
            raise RapidError("ERR_ARGVALUE", f"unary {e.op} needs a num, got {type_of(v)}")
        if isinstance(e, ast.Aggregate):
            return [self.eval(x, frame) for x in e.items]
        if isinstance(e, ast.Call):
            v = self._call_function(e, frame)
            if e.selectors:  # CRobT().trans.x: the components of the value returned
                return self._select(Cell(v, "", "var", e.name), [], e.selectors, frame, e.name).get()
            return v
        raise RapidError("ERR_ARGVALUE", f"cannot evaluate {type(e).__name__}")

    @staticmethod
    def _num(v, what: str) -> float:
        if isinstance(v, bool) or not isinstance(v, float):
            raise RapidError("ERR_ARGVALUE", f"{what} must be a num, got {type_of(v)}")
        return v

    def _binop(self, e: ast.BinOp, frame):
        op = e.op
        a = self.eval(e.left, frame)
        if a.__class__ is float:  # two nums (a bool is not a float's class): the common case, decided at once
            b = self.eval(e.right, frame)
            if b.__class__ is float:
                r = _NUM_OPS.get(op)
                if r is not None:
                    r = r(a, b)
                    if r.__class__ is bool:
                        return r
                    if r != r or not -NUM_MAX <= r <= NUM_MAX:  # NaN or beyond: as `_binop_general` says
                        raise RapidError("ERR_OVERFLOW", f"{V.format_num(a)} {op} {V.format_num(b)} is beyond "
                                         "RAPID's num range")
                    return r
            return self._binop_general(op, a, b)
        if op in ("and", "or", "xor"):
            b = self.eval(e.right, frame)
            if not (isinstance(a, bool) and isinstance(b, bool)):
                raise RapidError("ERR_ARGVALUE", f"{op.upper()} needs two bools")
            return (a and b) if op == "and" else (a or b) if op == "or" else (a != b)
        b = self.eval(e.right, frame)
        return self._binop_general(op, a, b)

    def _binop_general(self, op: str, a, b):
        if op in ("and", "or", "xor"):
            if not (isinstance(a, bool) and isinstance(b, bool)):
                raise RapidError("ERR_ARGVALUE", f"{op.upper()} needs two bools")
            return (a and b) if op == "and" else (a or b) if op == "or" else (a != b)
        if op in ("=", "<>"):
            eq = equal(a, b)
            return eq if op == "=" else not eq
        if isinstance(a, str) and isinstance(b, str) and op == "+":
            s = a + b
            if len(s) > V.STRING_MAX:
                raise RapidError("ERR_STRTOOLONG", f"the joined string has {len(s)} characters; at most {V.STRING_MAX}")
            return s
        if isinstance(a, V.Rec) or isinstance(b, V.Rec):
            return pos_op(op, a, b)
        a = self._num(a, f"the left operand of {op.upper()}")
        b = self._num(b, f"the right operand of {op.upper()}")
        if op == "+":
            r = a + b
        elif op == "-":
            r = a - b
        elif op == "*":
            r = a * b
        elif op == "/":
            if b == 0:
                raise RapidError("ERR_DIVZERO", f"division by zero ({V.format_num(a)} / 0)")
            r = a / b
        elif op in ("div", "mod"):
            if a != int(a) or b != int(b):
                raise RapidError("ERR_NOTINTVAL", f"{op.upper()} needs whole numbers, got {V.format_num(a)} and {V.format_num(b)}")
            if b == 0:
                raise RapidError("ERR_DIVZERO", f"division by zero ({V.format_num(a)} {op.upper()} 0)")
            q = abs(int(a)) // abs(int(b)) * (1 if (a >= 0) == (b > 0) else -1)  # truncated [assumed]
            r = float(q) if op == "div" else float(int(a) - q * int(b))
        elif op in ("<", ">", "<=", ">="):
            return {"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b}[op]
        else:
            raise RapidError("ERR_ARGVALUE", f"unknown operator {op}")
        if not math.isfinite(r) or abs(r) > NUM_MAX:
            raise RapidError("ERR_OVERFLOW", f"{V.format_num(a)} {op} {V.format_num(b)} is beyond RAPID's num range")
        return r


def type_of(v) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, float):
        return "num"
    if isinstance(v, str):
        return "string"
    if isinstance(v, V.Rec):
        return v.type
    if isinstance(v, list):
        return "an aggregate"
    if isinstance(v, V.ObjectValue):
        return v.type
    return type(v).__name__


def equal(a, b) -> bool:
    if isinstance(a, V.Rec) and isinstance(b, list):
        b = V.Rec(a.type, b) if len(b) == len(a.values) else b
    if isinstance(a, V.Rec) and isinstance(b, V.Rec):
        return a.type == b.type and len(a.values) == len(b.values) and all(equal(x, y) for x, y in zip(a.values, b.values))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(equal(x, y) for x, y in zip(a, b))
    if type(a) is not type(b):
        raise RapidError("ERR_ARGVALUE", f"comparing a {type_of(a)} with a {type_of(b)}")
    return a == b


def orient_product(a, b):
    """``a * b``: the rotation b, then a (the quaternions' product), normalised, q1 >= 0."""
    from controller.rapid.lang.builtins.strings import _orient, _quat

    return _orient(_quat(a) * _quat(b))


def pos_op(op, a, b):
    def is_pos(x):
        return isinstance(x, V.Rec) and x.type == "pos"

    if op in ("+", "-") and is_pos(a) and is_pos(b):
        return V.Rec("pos", [x + y if op == "+" else x - y for x, y in zip(a.values, b.values)])
    if op == "*" and is_pos(a) and isinstance(b, float):
        return V.Rec("pos", [x * b for x in a.values])
    if op == "*" and isinstance(a, float) and is_pos(b):
        return V.Rec("pos", [a * y for y in b.values])
    if op == "*" and is_pos(a) and is_pos(b):  # the vector product [doc: RAPID's pos * pos]
        x1, y1, z1 = a.values
        x2, y2, z2 = b.values
        return V.Rec("pos", [y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2])
    if op == "*" and all(isinstance(x, V.Rec) and x.type == "orient" for x in (a, b)):
        return orient_product(a, b)  # linking of rotations [doc: RAPID's orient * orient]
    raise RapidError("ERR_ARGVALUE", f"{op} is not defined for {type_of(a)} and {type_of(b)}")
