"""Issue 35, item 9: Ctrl-C or SIGTERM at any instant ends a `twin` command with one line and code 130 — here at
the worst instants, made exact rather than hoped for: the signal is sent by an import hook when the command's
first heavy module (numpy) begins to import, and when its parser is built, as the console script runs it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BOUND_S = 120.0  # a bound on a hang only

CHILD = """
import os, signal, sys
SIG = getattr(signal, {sig!r})
class Hook:
    def find_spec(self, name, path, target=None):
        if name == {module!r}:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), SIG)
        return None
sys.meta_path.insert(0, Hook())
from twin.cli import main   # what the console script `twin` does
sys.exit(main({argv!r}))
"""


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("module", ["numpy", "argparse", "controller.irc5"])
def test_a_signal_while_the_command_imports_ends_it_in_one_line(tmp_path, sig, module):
    argv = ["consumer", "--dir", str(tmp_path / "cell"), "--at-home", "--seconds", "30"]
    r = subprocess.run([sys.executable, "-c", CHILD.format(sig=sig, module=module, argv=argv)], capture_output=True,
                       text=True, cwd=ROOT, timeout=BOUND_S)
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.returncode == 130, (r.returncode, r.stderr[-500:])
    assert "interrupted" in r.stderr.strip().splitlines()[-1]
