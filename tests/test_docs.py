"""The README and the documentation site (issue 37): the README short, every `twin` command they show accepted by the
parser as written, the cell's two commands run as the README gives them on a fresh folder, the generated reference
naming every command, preset and transport, and the site built with ``mkdocs build --strict``."""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _documents() -> list[Path]:
    """The README and the docs' pages; the extension guides' commands need their guide applied first, and
    tests/test_guides.py runs them so."""
    return [ROOT / "README.md", *sorted(p for p in (ROOT / "docs").rglob("*.md") if not p.name.startswith("add-"))]


def commands(text: str) -> list[str]:
    """The ``uv run twin ...`` lines of a page's code blocks, without their comments and ``[optional]`` parts."""
    from tests.test_guides import blocks

    out = []
    for _, block in blocks(text):
        for line in block.splitlines():
            line = line.strip()
            if line.startswith("uv run twin "):
                line = re.sub(r"\s+#.*$", "", line)
                line = re.sub(r"\s*\[[^\]]*\]", "", line)
                out.append(line)
    return out


def _reference():
    spec = importlib.util.spec_from_file_location("gen_reference", ROOT / "docs" / "gen_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_readme_is_what_a_newcomer_reads_first():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) < 150, f"the README has {len(lines)} lines: the rest belongs in docs/"
    text = "\n".join(lines)
    for must in ("uv run twin run", "uv run pytest", "uv run mkdocs serve", "![", "## The main commands"):
        assert must in text, must
    image = re.search(r"!\[[^\]]*\]\(([^)]+)\)", text).group(1)
    assert (ROOT / image).is_file(), image


def test_every_twin_command_of_the_readme_and_the_docs_is_accepted_as_written(capsys):
    from twin.cli.main import build_parser

    parser = build_parser()
    found, bad = 0, []
    for doc in _documents():
        for line in commands(doc.read_text()):
            found += 1
            try:
                parser.parse_args(shlex.split(line)[3:])
            except SystemExit:
                bad.append(f"{doc.relative_to(ROOT)}: {line}: {capsys.readouterr().err.strip()}")
    assert found > 30, found
    assert not bad, "commands the parser refuses:\n" + "\n".join(bad)


def test_the_readme_s_cell_commands_run_on_a_fresh_folder(tmp_path):
    """`twin consumer --dir out/cell --at-home` and `twin producer --dir out/cell` as the README gives them, in a folder
    where ``out/cell`` does not exist yet; bounded here by a number of frames (the README's run until Ctrl-C)."""
    text = (ROOT / "README.md").read_text()
    consumer = next(c for c in commands(text) if c.startswith("uv run twin consumer --dir out/cell"))
    producer = next(c for c in commands(text) if c.startswith("uv run twin producer --dir out/cell"))
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    twin = [sys.executable, "-m", "twin.cli"]
    cons = subprocess.Popen([*twin, *shlex.split(consumer)[3:], "--max-frames", "3"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "emulated IRC5" in cons.stdout.readline()  # its banner: the folder is ready
        prod = subprocess.run([*twin, *shlex.split(producer)[3:], "--max-frames", "3", "--width", "320",
                               "--calibration", "truth"], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=600)
        assert prod.returncode == 0, prod.stderr[-1500:]
        assert "3 frame(s) sent" in prod.stdout, prod.stdout[-800:]
        out, err = cons.communicate(timeout=300)
        assert cons.returncode == 0, err[-1500:]
    finally:
        if cons.poll() is None:
            cons.kill()
            cons.communicate()
    assert (tmp_path / "out" / "cell" / "events.log").is_file()


def test_the_generated_reference_names_every_command_preset_and_transport():
    from controller.transport.registry import TRANSPORTS
    from twin.cli.main import build_parser
    from vision.presets import PRESETS

    pages = _reference().pages()
    cli = pages["reference/cli.md"]
    action = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for name in action.choices:
        assert f"## twin {name}\n" in cli, name
    assert "--transport" in cli and "--vision-preset" in cli
    for name in PRESETS:
        assert f"## {name}\n" in pages["reference/presets.md"] and f"| `{name}` |" in pages["reference/presets.md"]
    for name in TRANSPORTS:
        assert f"| `{name}` |" in pages["reference/transports.md"], name
    from twin.cli.rapid import coverage_line

    assert coverage_line() in pages["reference/rapid.md"] and "`MoveJ`" in pages["reference/rapid.md"]


def test_the_site_builds_with_no_warning(tmp_path):
    pytest.importorskip("mkdocs", reason="the docs dependency group is not installed (uv sync installs it)")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1", "DISABLE_MKDOCS_2_WARNING": "true"})
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "site" / "reference" / "cli" / "index.html").is_file()
