"""Issue 24, item 3: the thesis's MATLAB producer drives the default RAPID program through ``--buffer``.

Appendix A's ``Communication.m`` writes ``Coordenadas.txt``; appendix B's module opens ``Coordinates.txt``. The
built-in module takes the buffer's name as a parameter (``PERS string bufferFile``), so ``twin consumer
--buffer Coordenadas.txt`` runs the default program (the RAPID module) against the seed's own producer: the
literal model of ``Communication.m`` (`tests/controller/hostile_actors.py`) always, and the seed's own
``Communication.m`` run by GNU Octave where Octave is installed (its text read from the seed in ``shared/``, not
copied into the project). Both runs end on an event (``--max-frames 40``: every frame taken and the robot at rest),
not on a number of seconds; ``--seconds`` is only the bound on a hang.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SEED = ROOT.parent / "shared" / "seed" / "thesis-vision-guided-irb120.md"
FRAMES = 40
SCALE = 0.05  # frame k is SCALE * (k, 2k, 3k) mm: 41 mm, 82 mm, 123 mm in all, inside the cell
HANG_S = 240  # a bound on a hang, never reached by a run that works


def _consumer(d: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(d), "--buffer",
                             "Coordenadas.txt", "--max-frames", str(FRAMES), "--seconds", str(HANG_S), "--at-home",
                             "--idle-s", "0", "--lost-s", "0", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)


def _wait_ready(d: Path, proc: subprocess.Popen) -> None:
    """The consumer's first semaphoreB (its bootstrap) is the producer's turn: wait for that event."""
    from tests.controller.waiting import wait_for

    wait_for(lambda: (d / "semaphoreB.txt").exists() or proc.poll() is not None, HANG_S, "the consumer's semaphoreB")
    assert proc.poll() is None, proc.communicate()


def _triple(stdout: str, head: str) -> np.ndarray:
    line = next(ln for ln in stdout.splitlines() if ln.startswith(head))
    return np.array([float(x) for x in line[len(head):].split()[0].split(":")])


def _check(out: str, err: str, rc: int) -> None:
    from controller.programs import thesis_phome

    assert rc == 0, out + err
    assert f"{FRAMES} frame(s), {FRAMES + 1} move(s), 0 StrToVal failure(s)" in out, out
    assert " 90025 Frame limit" in out and "ERR_" not in out, out
    # every frame's relative move, summed, less what CRobT dropped of the moves it read unfinished (the thesis's
    # design: each move is relative to the position measured while the robot still moves): where the robot rests
    k = np.arange(1, FRAMES + 1)
    want = np.array(thesis_phome().trans) + SCALE * np.array([k.sum(), 2 * k.sum(), 3 * k.sum()])
    got = _triple(out, "robot TCP at ")
    assert np.max(np.abs(got - (want - _triple(out, "CRobT shortfall ")))) < 0.01, (got, want)


@pytest.mark.parametrize("program", ["thesis", "thesis-strict"])
def test_the_literal_matlab_model_drives_the_default_module_through_buffer(tmp_path, program):
    d = tmp_path / "hs"
    d.mkdir()
    cons = _consumer(d, "--program", program)
    try:
        _wait_ready(d, cons)
        prod = subprocess.run([sys.executable, "-m", "tests.controller.hostile_actors", "matlab", str(d), str(FRAMES),
                               "1", "Coordenadas.txt", str(SCALE)], capture_output=True, text=True, cwd=ROOT,
                              timeout=HANG_S)
        out, err = cons.communicate(timeout=HANG_S)
    finally:
        cons.kill()
    assert prod.returncode == 0, prod.stderr
    assert f"program {program})" in out and "buffer Coordenadas.txt" in out
    assert not (d / "Coordinates.txt").exists()  # the literal name of appendix B was never written nor read
    _check(out, err, cons.returncode)


def _communication_m() -> str:
    """The function of appendix A.5 as the seed prints it: its code blocks between the file's header and A.6."""
    text = SEED.read_text(encoding="utf-8")
    start = text.rindex("```", 0, text.index("NAME OF THE FILE: Communication.m"))  # the header's own block
    end = text.index("## A.6", start)
    blocks = re.findall(r"```[^\n]*\n(.*?)```", text[start:end], flags=re.S)
    code = "\n".join(b for b in blocks if not b.lstrip().startswith("====="))
    assert "function []=Communication(TRAMA)" in code and "dlmwrite('Coordenadas.txt', TRAMA, ':')" in code
    return code


@pytest.mark.skipif(shutil.which("octave") is None and shutil.which("octave-cli") is None,
                    reason="GNU Octave is not installed (apt-get install octave)")
@pytest.mark.skipif(not SEED.is_file(), reason="the seed (shared/seed/) is not beside the checkout")
def test_the_seeds_own_communication_m_run_by_octave_drives_the_default_module(tmp_path):
    d = tmp_path / "hs"
    d.mkdir()
    (d / "Communication.m").write_text(_communication_m())
    script = f"for k = 1:{FRAMES}\n  Communication({SCALE} * [k, 2*k, 3*k]);\nend\n"
    octave = shutil.which("octave-cli") or shutil.which("octave")
    cons = _consumer(d)
    try:
        _wait_ready(d, cons)
        prod = subprocess.run([octave, "--no-gui", "--norc", "--quiet", "--eval", script], capture_output=True,
                              text=True, cwd=d, timeout=HANG_S)
        out, err = cons.communicate(timeout=HANG_S)
    finally:
        cons.kill()
    assert prod.returncode == 0, prod.stdout + prod.stderr
    _check(out, err, cons.returncode)


LITERAL = """MODULE Literal
    PROC main()
        VAR iodev f;
        Open "HOME:" \\File:="Coordinates.txt", f\\Read;
        Close f;
    ENDPROC
ENDMODULE
"""


@pytest.mark.parametrize("extra, says", [
    (("--buffer", "Coordenadas.txt"), "opens the buffer by a literal name (Coordinates.txt, appendix B's) and cannot "
                                      "take buffer 'Coordenadas.txt'"),
    (("--feedback", "Feedback.txt"), "never reads the robot's position (CRobT)"),
])
def test_a_module_that_would_ignore_the_flag_is_refused_in_one_line(tmp_path, extra, says):
    mod = tmp_path / "literal.mod"
    mod.write_text(LITERAL)
    d = tmp_path / "hs"
    d.mkdir()
    r = subprocess.run([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(d), "--program", str(mod),
                        "--seconds", "30", *extra], capture_output=True, text=True, cwd=ROOT, timeout=HANG_S)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("twin consumer: ") and says in lines[0], r.stderr
    assert not any(d.iterdir())  # refused before the handshake was touched


def test_the_built_in_file_programs_take_any_buffer_and_feedback():
    from controller.programs import check_link, program
    from controller.transport.files import LinkNames

    for name in ("thesis", "thesis-strict", "thesis-python", "thesis-strict-python"):
        check_link(program(name), LinkNames(buffer="Coordenadas.txt"), "Feedback.txt")  # no refusal
