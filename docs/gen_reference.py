"""The documentation's reference pages, generated at build time (mkdocs-gen-files runs this script) from the code
itself, so that they cannot drift from it: the command line from its parser, the vision presets from `PRESETS`, the
RAPID coverage from the built-ins' registry and the manuals' table, the transports from their registry, and the
benchmarks from the JSON files the benchmark scripts write. ``tests/test_docs.py`` calls `pages` to check that every
command and preset is there."""

from __future__ import annotations

import json
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _subcommands(parser):
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


def cli_page() -> str:
    """Every command's ``--help``, as the parser prints it (80 columns)."""
    os.environ["COLUMNS"] = "100"
    from twin.cli.main import build_parser

    parser = build_parser()
    out = ["# Command line", "", "Generated from the parser (`twin.cli.main.build_parser`): what `twin COMMAND --help` "
           "prints. Every command ends a bad argument with one line saying what was wrong and what is accepted.", "",
           "```text", parser.format_help().rstrip(), "```", ""]
    for name, sub in _subcommands(parser).items():
        out += [f"## twin {name}", "", "```text", sub.format_help().rstrip(), "```", ""]
        inner = [a for a in sub._actions if a.__class__.__name__ == "_SubParsersAction"]
        for action in inner:
            for name2, sub2 in action.choices.items():
                out += [f"### twin {name} {name2}", "", "```text", sub2.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def presets_page() -> str:
    """Every named preset: its main choices in a table, and its whole settings as the TOML a user can edit."""
    from vision.config import dumps_toml, to_dict
    from vision.presets import PRESETS

    out = ["# Vision presets", "", "Generated from `vision.presets.PRESETS`. A preset is a `PipelineSettings`; "
           "`--vision-preset NAME` picks one, `--vision-preset FILE.toml` reads one a user wrote (the TOML below is "
           "each preset's own, a starting point).", "",
           "| preset | triangulation | smoother | absolute | skew compensation (s) | pose target |",
           "|---|---|---|---|---|---|"]
    for name, s in PRESETS.items():
        smoother = s.smoother.kind if s.smoother is not None else "thesis band"
        out.append(f"| `{name}` | {s.triangulation} | {smoother} | {'yes' if s.absolute else 'no'} | "
                   f"{s.skew_compensation_s:g} | {'yes' if s.pose is not None else 'no'} |")
    out.append("")
    for name, s in PRESETS.items():
        out += [f"## {name}", "", "```toml", dumps_toml(to_dict(s)).rstrip(), "```", ""]
    return "\n".join(out)


def rapid_page() -> str:
    """The RAPID coverage: the line the README carries, then every name of the manuals' table, emulated or only
    recognised (loads, and raises ERR_NOT_EMULATED when it runs)."""
    from controller.rapid.lang.builtins import BUILTINS
    from controller.rapid.lang.reference import coverage, reference
    from controller.rapid.lang.values import held_types
    from twin.cli.rapid import coverage_line

    cov = coverage(BUILTINS, {t for t in reference().types if t not in held_types()})
    out = ["# RAPID coverage", "", "Generated from the built-ins' registry (`controller.rapid.lang.builtins`) and the "
           "manuals' table (`controller/rapid/lang/reference.toml`); `twin rapid list --coverage --names` prints the "
           "same.", "", coverage_line() + ".", ""]
    for kind in ("instructions", "functions", "types"):
        out += [f"## {kind.capitalize()}", ""]
        for state in ("emulated", "recognised"):
            names = cov[kind][state]
            out += [f"**{state}** ({len(names)}): " + (", ".join(f"`{n}`" for n in names) or "none"), ""]
    for kind in ("errors", "constants", "reserved"):
        names = sorted(cov[kind])
        out += [f"## {dict(errors='Error names', constants='Enumeration constants', reserved='Reserved words')[kind]}",
                "", ", ".join(f"`{n}`" for n in names), ""]
    return "\n".join(out)


def transports_page() -> str:
    from controller.transport.registry import DEFAULT, TRANSPORTS

    out = ["# Transports", "", "Generated from `controller.transport.registry.TRANSPORTS`: how frames go from the vision "
           "to the controller. `--transport NAME` on `twin run`, `twin producer` and `twin consumer`; "
           f"`[controller] transport` in a scenario (default `{DEFAULT}`).", "",
           "| transport | what it is | carries the robot's position | default program (ball / pose) |",
           "|---|---|---|---|"]
    for t in TRANSPORTS.values():
        out.append(f"| `{t.name}` | {t.help} | {'yes' if t.feedback else 'no'} | "
                   f"`{t.default_program()}` / `{t.default_program(pose=True)}` |")
    out += ["", "## The two commands joined", "", "The options that join `twin consumer` and `twin producer` over each "
            "(`Transport.command_options`; PORT a free port of the kind it needs):", ""]
    for t in TRANSPORTS.values():
        cons, prod = t.command_options(Path("DIR"), "PORT" if t.port_kind else None)
        out += [f"- `{t.name}`: `twin consumer {' '.join(cons)}` and `twin producer {' '.join(prod)}`"]
    return "\n".join(out) + "\n"


def benchmarks_page() -> str:
    """The benchmark scripts' last results, from their JSON (`benchmarks/results/*.json`), where there are any."""
    out = ["# Benchmarks", "", "Each script in `benchmarks/` prints a table and writes its figures as JSON in "
           "`benchmarks/results/`; this page shows the JSON files present when the site was built. Figures depend on "
           "the machine: compare ratios on one machine (old commit in a worktree beside the new, "
           "`PYTHONPATH=<worktree>`), never absolute numbers across machines.", ""]
    files = sorted((ROOT / "benchmarks" / "results").glob("*.json"))
    if not files:
        out += ["No results in this checkout: run a script (e.g. `uv run python benchmarks/bench_rapid.py`) and build "
                "the site again.", ""]
    for f in files:
        try:
            data = json.loads(f.read_text())
        except (OSError, ValueError) as exc:
            out += [f"## {f.stem}", "", f"(unreadable: {exc})", ""]
            continue
        out += [f"## {f.stem}", "", "```json", json.dumps(data, indent=1, sort_keys=True)[:6000], "```", ""]
    return "\n".join(out)


#: page (under docs/) -> what writes it
PAGES = {"reference/cli.md": cli_page, "reference/presets.md": presets_page, "reference/rapid.md": rapid_page,
         "reference/transports.md": transports_page, "reference/benchmarks.md": benchmarks_page}


def pages() -> dict[str, str]:
    return {path: make() for path, make in PAGES.items()}


if __name__ in ("__main__", "<run_path>"):
    import mkdocs_gen_files

    for path, text in pages().items():
        with mkdocs_gen_files.open(path, "w") as fh:
            fh.write(text)
