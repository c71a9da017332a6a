"""The transport seam (issue 37): every command and the loop read the transports from one registry
(`controller.transport.registry`), so that a new transport is one file and its line there. A transport's name
compared with, or listed beside another's, anywhere else in the package, the benchmarks or the examples fails here."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from controller.transport.base import Transport
from controller.transport.registry import TRANSPORTS, transport

ROOT = Path(__file__).resolve().parent.parent
SCANNED = ("controller", "twin", "vision", "benchmarks", "examples")


def _defines_a_transport(tree) -> bool:
    return any(isinstance(n, ast.ClassDef) and any(ast.unparse(b) == "Transport" for b in n.bases)
               for n in ast.walk(tree))


def spellings(tree, names) -> list[tuple[int, str]]:
    """Where ``tree`` compares a value with a transport's name, or lists two transports' names together."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            literal_in = any(isinstance(op, (ast.In, ast.NotIn)) and isinstance(c, (ast.Tuple, ast.List, ast.Set))
                             for op, c in zip(node.ops, node.comparators))
            if not literal_in and not any(isinstance(op, (ast.Eq, ast.NotEq)) for op in node.ops):
                continue  # "egm" in parts: a name looked up in something else, not a transport told apart
            for side in [node.left, *node.comparators]:
                consts = [side] if isinstance(side, ast.Constant) else (
                    side.elts if isinstance(side, (ast.Tuple, ast.List, ast.Set)) else [])
                if any(isinstance(c, ast.Constant) and c.value in names for c in consts):
                    found.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            if sum(isinstance(c, ast.Constant) and c.value in names for c in node.elts) >= 2:
                found.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.Dict):
            if sum(isinstance(k, ast.Constant) and k.value in names for k in node.keys) >= 2:
                found.append((node.lineno, ast.unparse(node)[:80]))
    return found


def test_the_check_finds_what_it_looks_for():
    names = set(TRANSPORTS)
    tree = ast.parse('if t == "egm": pass\nx = choices=("files", "socket")\ny = {"files": 1, "egm": 2}\n'
                     'if t not in ("socket",): pass\nz = "socket"\nif t in TRANSPORTS: pass\nif "egm" in parts: pass\n')
    assert [line for line, _ in spellings(tree, names)] == [1, 2, 3, 4]


def test_no_transport_is_named_outside_the_registry():
    names = set(TRANSPORTS)
    bad = []
    for folder in SCANNED:
        for p in sorted((ROOT / folder).rglob("*.py")):
            tree = ast.parse(p.read_text())
            if p.name == "registry.py" and p.parent.name == "transport" or _defines_a_transport(tree):
                continue
            bad += [f"{p.relative_to(ROOT)}:{line}: {text}" for line, text in spellings(tree, names)]
    assert not bad, "a transport named outside controller/transport/registry.py:\n" + "\n".join(bad)


def test_every_transport_is_whole():
    assert list(TRANSPORTS)[0] == "files"  # the thesis's first: the default, the first in --help
    for name, t in TRANSPORTS.items():
        assert isinstance(t, Transport) and t.name == name and t.help
        assert set(t.programs) == {"ball", "strict", "pose"}
        for method in ("simulated", "producer_sink", "consumer_link"):
            assert getattr(type(t), method) is not getattr(Transport, method), f"{name} lacks {method}"
    from controller.programs import program_names

    assert {p for t in TRANSPORTS.values() for p in t.programs.values()} <= set(program_names())


def test_an_unknown_transport_is_named_with_the_ones_there_are():
    from controller.transport.safedir import LinkError

    with pytest.raises(LinkError, match="unknown transport 'pigeon': valid are files, socket, egm"):
        transport("pigeon")


@pytest.mark.parametrize("command", ["run", "producer", "consumer"])
def test_every_command_offers_the_registry_s_transports(command):
    from twin.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction").choices[command]
    option = next(a for a in sub._actions if "--transport" in a.option_strings)
    assert list(option.choices) == list(TRANSPORTS)
    assert all(t.name in option.help for t in TRANSPORTS.values())
