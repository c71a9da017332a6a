"""The extension guides, followed as a contributor would (issue 37): each how-to guide's steps — the files it says
to write and the lines it says to change, marked ``<!-- guide: new PATH -->`` and ``<!-- guide: edit PATH -->``
before their code blocks — are applied to a copy of the package and nothing else, and the guide's own commands run
against that copy (``uv run twin ...`` as ``python -m twin.cli ...``, ``uv run pytest ...`` as ``python -m pytest``)."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GUIDES = ROOT / "docs" / "how-to"
COPIED = ("controller", "twin", "vision", "assets", "tests")

STEP = re.compile(r"<!-- guide: (new|edit) (\S+) -->\s*\n```[a-z]*\n(.*?)\n```", re.S)
def blocks(text: str) -> list[tuple[str, str]]:
    """A page's fenced code blocks, in order: (language, body)."""
    out, lang, body = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if lang is None:
                lang, body = line[3:].strip(), []
            else:
                out.append((lang, "\n".join(body)))
                lang = None
        elif lang is not None:
            body.append(line)
    return out


def guide_commands(text: str) -> list[str]:
    """The ``uv run`` lines of a guide's plain code blocks, in order."""
    return [line.strip() for lang, body in blocks(text) if not lang for line in body.splitlines()
            if line.strip().startswith("uv run ")]


def steps(text: str) -> list[tuple[str, str, str]]:
    return [(m.group(1), m.group(2), m.group(3)) for m in STEP.finditer(text)]


def hunks(diff: str) -> list[tuple[str, str]]:
    """A guide's diff as (old lines, new lines) pairs: each run of '-' lines and the '+' lines after it."""
    out, old, new = [], [], []
    for line in diff.splitlines():
        if line.startswith("-"):
            if new:
                out.append(("\n".join(old), "\n".join(new)))
                old, new = [], []
            old.append(line[1:])
        elif line.startswith("+"):
            new.append(line[1:])
        else:
            raise AssertionError(f"a guide's diff has only - and + lines: {line!r}")
    if old or new:
        out.append(("\n".join(old), "\n".join(new)))
    return out


def apply_guide(text: str, root: Path) -> list[str]:
    """The guide's steps applied under ``root``: the paths it touched."""
    touched = []
    for kind, path, body in steps(text):
        target = root / path
        if kind == "new":
            assert not target.exists(), f"the guide's new file {path} exists already"
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(body + "\n")
        else:
            src = target.read_text()
            for old, new in hunks(body):
                assert src.count(old + "\n") == 1, f"{path}: the guide's lines are not there once: {old!r}"
                src = src.replace(old + "\n", new + "\n")
            target.write_text(src)
        touched.append(path)
    return touched


def run_command(line: str, root: Path) -> subprocess.CompletedProcess:
    args = shlex.split(line)
    assert args[:2] == ["uv", "run"], line
    args = args[2:]
    cmd = [sys.executable, "-m", "twin.cli", *args[1:]] if args[0] == "twin" else (
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args[1:]] if args[0] == "pytest" else None)
    assert cmd is not None, f"a guide's command runs twin or pytest: {line}"
    env = {**os.environ, "PYTHONPATH": str(root)}
    return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture
def copy(tmp_path):
    for name in COPIED:
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def test_the_diff_reader_and_the_marks():
    assert hunks("-a\n+a\n+b\n-c\n+d") == [("a", "a\nb"), ("c", "d")]
    text = "<!-- guide: new x/y.py -->\n```python\nprint(1)\n```\n"
    assert steps(text) == [("new", "x/y.py", "print(1)")]


@pytest.mark.parametrize("guide,expect", [
    ("add-transport.md", "memory"),
    ("add-rapid-instruction.md", "1 passed"),
    ("add-preset.md", "thesis-optimal"),
])
def test_a_guide_followed_to_the_letter_works(guide, expect, copy):
    text = (GUIDES / guide).read_text()
    touched = apply_guide(text, copy)
    assert touched, f"{guide} names no file to write or change"
    commands = guide_commands(text)
    assert commands, f"{guide} gives no command to run"
    said = ""
    for line in commands:
        r = run_command(line, copy)
        assert r.returncode == 0, f"{line}\n{r.stdout[-1500:]}\n{r.stderr[-1500:]}"
        said += r.stdout
    # what the guide added is there for the user: in --help, in the run, in the test's result
    helps = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--help"], cwd=copy, capture_output=True,
                           text=True, env={**os.environ, "PYTHONPATH": str(copy)}, timeout=300).stdout
    assert expect in helps or expect in said, (expect, said[-800:])
