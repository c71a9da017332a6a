"""Vision room: one reader and one writer between frozen dataclasses and TOML (presets here; scenarios and
sweeps in `twin` use the same two functions), on one `cattrs` converter with strict hooks for TOML's scalars.

- `from_dict(cls, data, where, base=None)`: a nested dict (a TOML document) onto a dataclass value. Every
  key must be a field (an unknown key is named, with the closest valid one); a table goes into a nested
  dataclass field (onto the base's value, or the field type's defaults); lists become tuples; the
  dataclass's own ``__post_init__`` validates the values. A wrong type or value raises ``error`` (the
  caller's root error class) naming the file and the table.
- `to_dict(value)` and `dumps_toml(dict)`: the reverse, for files a user reads and edits.
"""

from __future__ import annotations

import dataclasses
import difflib
import numbers
import tomllib
import types
import typing
from pathlib import Path

import cattrs
from cattrs.errors import ClassValidationError, ForbiddenExtraKeysError, IterableValidationError
from cattrs.gen import make_dict_structure_fn

from vision.errors import SettingsError, VisionError


def read_toml(path: Path | str, what: str, error: type[Exception] = SettingsError) -> dict:
    """A TOML file as a dict, or ``error`` saying which file and what is wrong with it."""
    p = Path(path)
    if not p.is_file():
        raise error(f"{what} {p} not found")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p} is not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise error(f"{p} is not a UTF-8 text file (byte {exc.start}); save it as UTF-8") from exc


def unknown_keys_message(extra, allowed, where: str) -> str:
    """``where: unknown key(s) 'x' (did you mean 'y'?); valid are ...``."""
    allowed = sorted(allowed)
    hints = []
    for k in sorted(extra):
        close = difflib.get_close_matches(str(k), allowed, 1)
        hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    return f"{where}: unknown key(s) {', '.join(hints)}; valid are {', '.join(allowed)}"


_NAMES = {bool: "true or false", int: "an integer", float: "a number", str: "a string in quotes"}


class _Problem(ValueError):
    """A TOML value that is not of its field's type: ``what`` is accepted, ``v`` was given."""

    def __init__(self, what: str, v):
        super().__init__(what)
        self.what, self.v = what, v


def _shown(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v[:40]}"'
    if isinstance(v, float):
        return f"{v!r} (a number with a point)"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "a table"
    return repr(v)


# ---------------------------------------------------------------------- the converter (cattrs)
def _strict(tp):
    """TOML's scalars as they are: a string is never a boolean, a boolean never a number, a float never silently
    an integer; an integer is a float."""
    def check(v, _):
        if tp is bool:
            ok = isinstance(v, bool)
        elif tp is int:
            ok = isinstance(v, numbers.Integral) and not isinstance(v, bool)
        elif tp is float:
            ok = isinstance(v, numbers.Real) and not isinstance(v, bool)
        else:
            ok = isinstance(v, str)
        if not ok:
            raise _Problem(_NAMES[tp], v)
        return float(v) if tp is float and not isinstance(v, float) else v
    return check


def _kinded(tp) -> bool:
    """A base class whose subclasses are read by the table's ``kind`` (`vision.filters.SmootherSettings`)."""
    return isinstance(tp, type) and "KINDS" in tp.__dict__


def _make_converter() -> cattrs.Converter:
    c = cattrs.Converter(forbid_extra_keys=True, detailed_validation=True)
    # the catch-all first (cattrs tries the hooks registered last first): a type this reader does not check
    # (a callable, an array) takes the value as given
    c.register_structure_hook_func(lambda tp: True, lambda v, tp: v)

    def dataclass_hook(tp):
        inner = make_dict_structure_fn(tp, c, _cattrs_forbid_extra_keys=True)

        def structure(v, _):
            if isinstance(v, tp):
                return v  # a value already made (a caller's, not a file's)
            if not isinstance(v, dict):
                raise _Problem("a table", v)
            return inner(v, tp)
        return structure

    c.register_structure_hook_factory(lambda tp: dataclasses.is_dataclass(tp) and not _kinded(tp), dataclass_hook)

    def kinded(v, tp):
        if isinstance(v, tp):
            return v
        if not isinstance(v, dict):
            raise _Problem("a table", v)
        v = dict(v)
        kind = v.pop("kind", tp.DEFAULT_KIND)
        if kind not in tp.KINDS:
            raise SettingsError(f"unknown {tp.__name__.removesuffix('Settings').lower()} {kind!r}: valid are "
                                f"{', '.join(sorted(tp.KINDS))}")
        return c.structure(v, tp.KINDS[kind])

    c.register_structure_hook_func(_kinded, kinded)

    def literal(v, tp):
        allowed = typing.get_args(tp)
        if v not in allowed or isinstance(v, bool) != any(isinstance(a, bool) for a in allowed if a == v):
            raise _Problem("one of " + ", ".join(repr(a) for a in allowed), v)
        return v

    c.register_structure_hook_func(lambda tp: typing.get_origin(tp) is typing.Literal, literal)

    def union(v, tp):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if v is None and len(args) < len(typing.get_args(tp)):
            return None
        problems = []
        for a in args:
            try:
                return c.structure(v, a)
            except _Problem as exc:
                problems.append(exc.what)
        raise _Problem(" or ".join(problems), v)

    c.register_structure_hook_func(lambda tp: typing.get_origin(tp) in (typing.Union, types.UnionType), union)

    def tuple_(v, tp):
        if not isinstance(v, (list, tuple)):
            raise _Problem("a list [...]", v)
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            pairs = [(x, args[0]) for x in v]
        elif args:
            if len(v) != len(args):
                raise _Problem(f"a list of {len(args)} values", v)
            pairs = list(zip(v, args))
        else:
            return tuple(_tuples(x) for x in v)
        out = []
        for x, a in pairs:
            try:
                out.append(c.structure(x, a))
            except _Problem as exc:
                raise _Problem(f"a list whose items are each {exc.what}", v) from None
        return tuple(out)

    c.register_structure_hook_func(lambda tp: typing.get_origin(tp) is tuple or tp is tuple, tuple_)
    for tp in (bool, int, float, str):
        c.register_structure_hook(tp, _strict(tp))
    # a kinded value writes its kind first (the reader needs it to know the class)
    # (by the value's own class: a field declares the base)
    c.register_unstructure_hook_func(lambda tp: _kinded(tp) or _of_a_kind(tp),
                                     lambda v: {"kind": v.kind, **c.unstructure_attrs_asdict(v)})
    return c


def _of_a_kind(tp) -> bool:
    """A subclass of a kinded base (`KalmanSettings`: its table says ``kind = "kalman"``)."""
    return isinstance(tp, type) and dataclasses.is_dataclass(tp) and any(_kinded(t) for t in tp.__mro__[1:])


_CONVERTER: cattrs.Converter | None = None


def converter() -> cattrs.Converter:
    """The one converter between TOML documents and the settings dataclasses."""
    global _CONVERTER
    if _CONVERTER is None:
        _CONVERTER = _make_converter()
    return _CONVERTER


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def _onto(base, data: dict) -> dict:
    """``data`` with what it leaves out taken from ``base`` (a dataclass value), table by table: a table whose
    field holds a value of its own kind is read onto that value; a table of another kind starts from its class's
    defaults."""
    out = {f.name: getattr(base, f.name) for f in dataclasses.fields(base) if f.init}
    for key, v in data.items():
        current = out.get(key)
        if (isinstance(v, dict) and dataclasses.is_dataclass(current) and not isinstance(current, type)
                and v.get("kind", getattr(current, "kind", None)) == getattr(current, "kind", None)):
            merged = _onto(current, v)
            if _of_a_kind(type(current)):
                merged["kind"] = current.kind
            out[key] = merged
        else:
            out[key] = v
    return out


def _message(exc: Exception, where: str) -> str:
    """One line from cattrs's validation errors: the table (``where [detection]``), the key, what is accepted; an
    unknown key first (with the closest valid one)."""
    found: list[tuple[int, str]] = []

    def walk(e, path: list[str]):
        if isinstance(e, ClassValidationError):
            with_notes, others = e.group_exceptions()
            for sub, note in with_notes:
                walk(sub, path + [note.name])
            for sub in others:
                walk(sub, path)
            return
        if isinstance(e, IterableValidationError):
            for sub in e.exceptions:
                walk(sub, path)
            return
        tables = "".join(f" [{t}]" for t in path[:-1]) if isinstance(e, _Problem) else "".join(
            f" [{t}]" for t in path)
        here = where + tables
        if isinstance(e, ForbiddenExtraKeysError):
            allowed = [f.name for f in dataclasses.fields(e.cl) if f.init]
            if _of_a_kind(e.cl):
                allowed.append("kind")
            found.append((0, unknown_keys_message(e.extra_fields, allowed, here)))
        elif isinstance(e, _Problem):
            key = path[-1] if path else "value"
            found.append((1, f"{here}: {key} must be {e.what}, got {_shown(e.v)}"))
        else:
            found.append((2, f"{here}: {e}"))

    walk(exc, [])
    if not found:
        return f"{where}: {exc}"
    return min(found, key=lambda t: t[0])[1]


def from_dict(cls, data: dict, where: str, base=None, error: type[Exception] = SettingsError):
    """``data`` onto ``base`` (default: ``cls()``) as a new frozen value of ``cls``; see the module docstring."""
    if not isinstance(data, dict):
        raise error(f"{where} must be a table, got {type(data).__name__}")
    doc = _onto(base, data) if base is not None else data
    try:
        return converter().structure(doc, cls)
    except (ClassValidationError, IterableValidationError) as exc:
        raise error(_message(exc, where)) from None
    except _Problem as exc:
        raise error(f"{where}: must be {exc.what}, got {_shown(exc.v)}") from None
    except (VisionError, TypeError, ValueError) as exc:
        raise error(f"{where}: {exc}") from exc


def to_dict(value) -> dict:
    """A dataclass value as nested dicts and lists (None fields left out: TOML has no null); a smoother's
    table carries its ``kind``."""
    return _lists(converter().unstructure(value))


def _lists(v):
    if isinstance(v, dict):
        return {k: _lists(x) for k, x in v.items() if x is not None}
    return [_lists(x) for x in v] if isinstance(v, (tuple, list)) else v


def _plain(v):
    """Values as TOML holds them: tuples as lists (recursively); a type TOML has no value for is refused."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, int, float, str)):
        return v
    raise SettingsError(f"cannot write {type(v).__name__} {v!r} as TOML")


def dumps_toml(d: dict, comment: str = "") -> str:
    """A nested dict as TOML text (written by `tomli_w`: any string, any key, nan and inf quoted right), after
    a comment block."""
    import tomli_w

    head = "".join(f"# {line}\n" if line else "#\n" for line in comment.splitlines()) if comment else ""
    return head + tomli_w.dumps(_plain(d))
