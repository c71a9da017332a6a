"""Controller room (RAPID language): the manuals' names as one table (`reference.toml`) — instructions, functions,
data types, error numbers and reserved words — that the loader, the built-ins' registry and the coverage list
(`twin rapid list --coverage`, the README's coverage line) all read. It imports nothing of the interpreter."""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass
from importlib import resources


@dataclass(frozen=True)
class Reference:
    reserved: tuple
    instructions: tuple
    functions: tuple
    types: tuple
    errors: tuple
    constants: tuple  # ((name, type, number), ...): the enumeration types' symbolic constants


@functools.lru_cache(maxsize=1)
def reference() -> Reference:
    text = resources.files("controller.rapid.lang").joinpath("reference.toml").read_text(encoding="utf-8")
    raw = tomllib.loads(text)

    def names(key):
        return tuple(dict.fromkeys(raw[key].split()))
    constants = tuple((name, t, float(i)) for t, listed in raw.get("constants", {}).items()
                      for i, name in enumerate(listed.split()))
    return Reference(names("reserved"), names("instructions"), names("functions"), tuple(n.lower() for n in
                     names("types")), names("errors"), constants)


def coverage(builtins: dict, emulated_types) -> dict:
    """What of the manuals the twin emulates: name lists per kind (``emulated``, ``recognised``: loads and raises
    ERR_NOT_EMULATED when it runs) and the data types it models."""
    ref = reference()
    out = {}
    for kind, names in (("instructions", ref.instructions), ("functions", ref.functions)):
        emulated = [n for n in names if n.lower() in builtins and not builtins[n.lower()].recognised_only]
        out[kind] = {"emulated": emulated, "recognised": [n for n in names if n not in emulated]}
    out["types"] = {"emulated": [t for t in ref.types if t in emulated_types],
                    "recognised": [t for t in ref.types if t not in emulated_types]}
    out["errors"] = list(ref.errors)
    out["constants"] = [name for name, _, _ in ref.constants]
    out["reserved"] = list(ref.reserved)
    return out
