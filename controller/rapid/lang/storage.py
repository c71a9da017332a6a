"""Controller room (RAPID language, interpreter): where values live — a data object's cell, a reference to a
place in one (a component, an array element: VAR/INOUT arguments), a signal read as a value."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V


class Cell:
    __slots__ = ("value", "type", "storage", "name")

    def __init__(self, value, type_: str, storage: str, name: str):
        self.value, self.type, self.storage, self.name = value, type_, storage, name


class LRef:
    """A place a value can be written: a cell and a path of components / indices."""

    __slots__ = ("cell", "path")

    def __init__(self, cell: Cell, path=()):
        self.cell, self.path = cell, tuple(path)

    def get(self):
        v = self.cell.value
        for kind, k in self.path:
            v = v.values[k] if kind == "f" else index_value(v, k)
        return v

    def set(self, value) -> None:
        if not self.path:
            self.cell.value = value
            return
        v = self.cell.value
        for kind, k in self.path[:-1]:
            v = v.values[k] if kind == "f" else index_value(v, k)
        kind, k = self.path[-1]
        if kind == "f":
            v.values[k] = value
        else:
            set_index(v, k, value)


def index_value(arr, idx):
    v = arr
    for i in idx:
        if not isinstance(v, V.Arr) and not isinstance(v, list):
            raise RapidError("ERR_NOTARR", "indexing a value that is not an array")
        vals = v.values if isinstance(v, V.Arr) else v
        if not (i == int(i) and 1 <= i <= len(vals)):
            raise RapidError("ERR_OUTOFBND", f"index {V.format_num(i)} is outside 1..{len(vals)}")
        v = vals[int(i) - 1]
    return v


def set_index(arr, idx, value):
    parent = index_value(arr, idx[:-1]) if len(idx) > 1 else arr
    vals = parent.values if isinstance(parent, V.Arr) else parent
    i = idx[-1]
    if not (i == int(i) and 1 <= i <= len(vals)):
        raise RapidError("ERR_OUTOFBND", f"index {V.format_num(i)} is outside 1..{len(vals)}")
    vals[int(i) - 1] = value


class SignalCell:
    """A configured signal named in an expression: it reads as its value (a num) and cannot be assigned."""

    __slots__ = ("sig",)
    storage = "signal"

    def __init__(self, sig):
        self.sig = sig

    @property
    def value(self) -> float:
        return self.sig.value

    @property
    def type(self) -> str:
        return "num"

    @property
    def name(self) -> str:
        return self.sig.name
