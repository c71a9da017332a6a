"""The interpreter's layout (issue 36): one concern a module, no import circle in `controller.rapid`, no module
over about 600 lines, the built-ins' registry importing no chapter, every statement class of the tree in the
dispatch table."""

from __future__ import annotations

import ast as pyast
from pathlib import Path

import controller.rapid as pkg
from controller.rapid.lang import ast
from controller.rapid.lang.execute import EXECUTE

ROOT = Path(pkg.__file__).parent
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    out = {}
    for p in ROOT.rglob("*.py"):
        parts = ("controller", "rapid") + p.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def _imports_at_load(p: Path, mods: dict) -> set[str]:
    """The modules of `controller.rapid` that ``p`` imports when it is imported (its top level, not inside a
    function: a function's import runs when it is called)."""
    found = set()
    for node in pyast.parse(p.read_text()).body:
        if isinstance(node, pyast.ImportFrom) and node.module and node.module.startswith("controller.rapid"):
            for a in node.names:
                full = f"{node.module}.{a.name}"
                found.add(full if full in mods else node.module)
        elif isinstance(node, pyast.Import):
            found.update(a.name for a in node.names if a.name in mods)
    return {m for m in found if m in mods}


def test_no_import_circle_in_controller_rapid():
    mods = _modules()
    graph = {m: _imports_at_load(p, mods) for m, p in mods.items()}
    # a module imports its package first: a package's own imports of its modules are not a circle with them
    state, cycles = {}, []

    def visit(u, path):
        state[u] = 1
        for v in sorted(graph[u]):
            if v == u or u.startswith(v + "."):  # a module importing its own package's registry is the order
                continue
            if state.get(v) == 1:
                cycles.append(path[path.index(v):] + [v] if v in path else [u, v])
            elif v not in state:
                visit(v, path + [v])
        state[u] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_no_module_is_over_600_lines():
    long = {str(p.relative_to(ROOT)): n for p in ROOT.rglob("*.py") if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_the_registry_imports_no_chapter():
    from controller.rapid.lang.builtins import CHAPTERS

    mods = _modules()
    registry = _imports_at_load(ROOT / "lang" / "builtins" / "registry.py", mods)
    chapters = {c.__name__ for c in CHAPTERS}
    assert not registry & chapters and len(chapters) >= 10


def test_every_statement_of_the_tree_has_its_method():
    """The classes of `ast`'s statements section (between its "statements" and "declarations" headings) are the
    keys of the dispatch table: a statement added to the tree without its method fails here."""
    import inspect

    text = inspect.getsource(ast)
    section = text[text.index("# " + "-" * 70 + " statements"):text.index("# " + "-" * 70 + " declarations")]
    names = [line.split("(")[0][len("class "):] for line in section.splitlines() if line.startswith("class ")]
    assert len(names) >= 14
    assert {getattr(ast, n) for n in names} == set(EXECUTE)


def test_the_readme_carries_the_coverage_the_table_gives():
    from twin.cli.rapid import coverage_line

    readme = (ROOT.parent.parent / "README.md").read_text()
    assert coverage_line() in readme, "update the README's line with: uv run twin rapid list --coverage"


def test_a_routine_of_the_manuals_the_twin_does_not_emulate_loads_and_is_named_when_it_runs(tmp_path):
    from tests.controller.rapid.helpers import module, run_module

    text = module('VAR listitem items{2} := [["", "one"], ["", "two"]];\nTPWrite "before";\n'
                  'SpeedRefresh 50;\nTPWrite "after";\nERROR\nIF ERRNO = ERR_NOT_EMULATED TPWrite "not emulated";'
                  '\nTRYNEXT;')
    out, c = run_module(text, tmp_path)
    assert out == ["before", "not emulated", "after"], out


def test_the_manuals_enumeration_constants_are_predefined(tmp_path):
    from tests.controller.rapid.helpers import module, run_module

    text = module('VAR btnres answer := resOK;\nVAR exec_level here;\nIF answer = resOK TPWrite "ok";\n'
                  'IF resYes <> resNo TPWrite "distinct";')
    out, c = run_module(text, tmp_path)
    assert out == ["ok", "distinct"], out
