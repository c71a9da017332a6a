"""Vision room: one reader and one writer between frozen dataclasses and TOML (presets here; scenarios and
sweeps in `twin` use the same two functions).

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
from functools import lru_cache
from pathlib import Path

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


@lru_cache(maxsize=None)
def _hints(cls) -> dict:
    """The fields' types; a type named only for type checkers (not importable at run time) is left out."""
    try:
        return typing.get_type_hints(cls)
    except NameError:
        import sys

        ns = vars(sys.modules[cls.__module__])
        out = {}
        for f in dataclasses.fields(cls):
            try:
                out[f.name] = eval(f.type, ns) if isinstance(f.type, str) else f.type  # noqa: S307 (annotations)
            except NameError:
                continue
        return out


def _dataclass_of(tp):
    """The dataclass a field holds (``X`` or ``X | None``), or None."""
    if dataclasses.is_dataclass(tp):
        return tp
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        for a in typing.get_args(tp):
            if dataclasses.is_dataclass(a):
                return a
    return None


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


_NAMES = {bool: "true or false", int: "an integer", float: "a number", str: "a string in quotes"}


def _type_problem(v, tp) -> str | None:
    """Why the TOML value ``v`` is not a ``tp`` (what is accepted), or None when it is (or when ``tp`` is
    not one this reader checks). A string is never a boolean, a boolean never a number, a float never
    silently an integer; an integer is a float."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type) and isinstance(v, tp):
        return None  # a value already made (a caller's, not a file's)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        problems = [_type_problem(v, a) for a in args]
        if any(pr is None for pr in problems):
            return None
        return " or ".join(pr for pr in problems if pr)
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        return None if v in allowed else "one of " + ", ".join(repr(a) for a in allowed)
    if tp is bool:
        return None if isinstance(v, bool) else _NAMES[bool]
    if tp is int:
        return None if isinstance(v, numbers.Integral) and not isinstance(v, bool) else _NAMES[int]
    if tp is float:
        return None if isinstance(v, numbers.Real) and not isinstance(v, bool) else _NAMES[float]
    if tp is str:
        return None if isinstance(v, str) else _NAMES[str]
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            return "a list [...]"
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            pairs = [(x, args[0]) for x in v]
        elif args:
            if len(v) != len(args):
                return f"a list of {len(args)} values"
            pairs = list(zip(v, args))
        else:
            return None
        bad = next((pr for pr in (_type_problem(x, a) for x, a in pairs) if pr), None)
        return None if bad is None else f"a list whose items are each {bad}"
    if dataclasses.is_dataclass(tp):
        return None if isinstance(v, dict) else "a table"
    return None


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


def from_dict(cls, data: dict, where: str, base=None, error: type[Exception] = SettingsError):
    """``data`` onto ``base`` (default: ``cls()``) as a new frozen value of ``cls``; see the module docstring."""
    if not isinstance(data, dict):
        raise error(f"{where} must be a table, got {type(data).__name__}")
    names = {f.name: f for f in dataclasses.fields(cls) if f.init}
    extra = set(data) - set(names)
    if extra:
        raise error(unknown_keys_message(extra, names, where))
    hints = _hints(cls)
    values = {}
    for key, v in data.items():
        if key in hints:
            problem = _type_problem(v, hints[key])
            if problem is not None:
                raise error(f"{where}: {key} must be {problem}, got {_shown(v)}")
        sub = _dataclass_of(hints.get(key))
        if sub is not None and isinstance(v, dict):
            current = getattr(base, key, None) if base is not None else None
            values[key] = from_dict(sub, v, f"{where} [{key}]", current if isinstance(current, sub) else None, error)
        else:
            values[key] = _tuples(v)
    try:
        return dataclasses.replace(base, **values) if base is not None else cls(**values)
    except VisionError as exc:
        raise error(f"{where}: {exc}") from exc
    except (TypeError, ValueError) as exc:
        raise error(f"{where}: {exc}") from exc


def to_dict(value) -> dict:
    """A dataclass value as nested dicts and lists (None fields left out: TOML has no null)."""
    out = {}
    for f in dataclasses.fields(value):
        v = getattr(value, f.name)
        if v is None:
            continue
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = [to_dict(x) if dataclasses.is_dataclass(x) else _lists(x) for x in v]
        else:
            out[f.name] = v
    return out


def _lists(v):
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
