"""Example 3: a scenario written as a TOML file, run in simulated time, with its summary.

    uv run python examples/03_scenario_file.py [--scenario examples/03_scenario.toml] [--out DIR]

The same file runs with ``uv run twin run --scenario examples/03_scenario.toml``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from twin.cli.run import print_summary
from twin.experiment.loop import run
from twin.experiment.scenario import load_toml


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(Path(__file__).with_name("03_scenario.toml")), help="scenario TOML")
    ap.add_argument("--out", default=None, help="output folder (default: a temporary one)")
    args = ap.parse_args()
    sc = load_toml(args.scenario)
    with tempfile.TemporaryDirectory() as tmp:
        m = run(sc, Path(args.out or tmp), record=False, make_plots=False)
    print_summary(m)


if __name__ == "__main__":
    main()
