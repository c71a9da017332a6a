"""`twin consumer --rws 127.0.0.1:0` started for a test: the process and the port it announced."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
START_BOUND_S = 120  # a bound on a hang: the consumer announces its address within a few seconds


def start_rws_consumer(home: Path, *args: str) -> tuple[subprocess.Popen, int]:
    """Start the consumer on ``home`` with ``args`` beside ``--rws 127.0.0.1:0``; wait for its "RWS on" line."""
    proc = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(home), "--rws", "127.0.0.1:0",
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    t_end = time.monotonic() + START_BOUND_S
    while time.monotonic() < t_end:
        line = proc.stdout.readline()
        m = re.search(r"RWS on http://127\.0\.0\.1:(\d+)/", line)
        if m:
            return proc, int(m.group(1))
        if proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError("the consumer never announced its RWS address: " + proc.communicate()[1][-500:])


def start_rws_program(folder: Path, name: str, text: str, *args: str) -> tuple[subprocess.Popen, int, Path]:
    """`start_rws_consumer` on a module of the test's own: ``text`` written to ``folder/name``, the controller's
    home ``folder/home`` made; (process, port, home)."""
    (folder / name).write_text(text)
    home = folder / "home"
    home.mkdir()
    proc, port = start_rws_consumer(home, "--program", str(folder / name), *args)
    return proc, port, home
