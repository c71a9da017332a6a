"""Appendix B as RAPID text: as printed it does not load (its two errors, with their lines); corrected, the
interpreter runs it and does exactly what the Python transcription does — same event log, same joints."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from controller.irc5 import IRC5, RapidFileSource, run_simpy
from controller.irc5.events import EventCode
from controller.programs import thesis, thesis_strict
from controller.programs.modules import module_path, module_program
from controller.rapid.lang.interp import load
from controller.rapid.lang.parser import LoadError
from tests.controller.test_irc5 import BAD_FRAMES, Q_HOME, _directory, _handover, _missing, _raw, _symlink


def test_the_printed_module_fails_with_its_two_errors_and_their_lines():
    with pytest.raises(LoadError) as exc:
        load([module_path("thesis-printed")])
    diags = exc.value.diagnostics
    delim = [d for d in diags if "missing ':='" in d.message]
    undeclared = [d for d in diags if "not declared" in d.message]
    assert len(diags) == len(delim) + len(undeclared), [str(d) for d in diags]
    assert [d.line for d in delim] == [82, 83, 84], "each ReadStr(File, \\delim=\":\") line"
    assert all('write \\Delim:=":"' in d.message for d in delim)
    assert [d.line for d in undeclared] == [102] and "'pActual'" in undeclared[0].message
    text = module_path("thesis-printed").read_text().splitlines()
    assert "ReadStr(File, \\delim" in text[81] and "pActual" in text[101]


def test_the_corrected_module_loads():
    prog = load([module_path("thesis")])
    assert prog.routine("main") is not None and prog.name == "MainModule"


def _run(program, d, frames, until):
    c = IRC5(q0=Q_HOME)
    c.latency = []  # the controller's stamps: each frame read and skipped, at its instant
    link = RapidFileSource(d)
    link.bootstrap()
    env = simpy.Environment()
    env.process(run_simpy(env, c, program(c, link), name="thesis"))

    def producer(env):
        yield env.timeout(0.3)
        for f in frames:
            yield from _handover(d, env, _raw(f) if isinstance(f, bytes) else f)
            yield env.timeout(0.4)

    qs = []

    def sampler(env):
        while True:
            qs.append(c.q_ref(env.now))
            yield env.timeout(0.01)

    env.process(producer(env))
    env.process(sampler(env))
    env.run(until=until)
    return c, np.array(qs), link


def _same(tmp_path, frames, until=6.0):
    a, qa, la = _run(thesis, tmp_path / "python", frames, until)
    b, qb, lb = _run(FAITHFUL, tmp_path / "rapid", frames, until)
    assert qa.shape == qb.shape and np.abs(qa - qb).max() <= 1e-9
    ea = [(e.t, int(e.code), e.title) for e in a.events.events]
    eb = [(e.t, int(e.code), e.title) for e in b.events.events]
    assert ea == eb
    assert a.counters == b.counters and la.received == lb.received
    assert np.array_equal(a.crobt_shortfall_mm, b.crobt_shortfall_mm)
    return a, b


FAITHFUL = module_program(["thesis"])
STRICT = module_program(["thesis-strict"])


@pytest.fixture
def dirs(tmp_path):
    for k in ("python", "rapid"):
        (tmp_path / k).mkdir()
    return tmp_path


def test_equivalent_on_good_and_bad_frames(dirs):
    frames = [b"4:5:6\n", b"10:-3:2", b"a:b:c", b"1:2", b"-20:0:15", b"1:2:3:4", b"", b"7:7:7"]
    a, b = _same(dirs, frames, until=8.0)
    assert a.counters["frames"] == len(frames) and a.counters["strtoval_failed"] > 0


@pytest.mark.parametrize("name", sorted(BAD_FRAMES))
def test_equivalent_on_every_bad_frame_of_the_corpus(dirs, name):
    _same(dirs, [b"4:5:6\n", BAD_FRAMES[name][0], b"1:1:1"], until=3.5)


def test_a_target_outside_the_world_zone_stops_both_with_the_same_event_and_a_source_position(dirs):
    a, b = _same(dirs, [b"4:5:6", b"5000:0:0"], until=4.0)
    assert a.fault is not None and b.fault is not None and a.fault.name == b.fault.name == "ERR_WORLDZONE"
    stop = [e for e in b.events.events if e.code == EventCode.PROGRAM_STOPPED][0]
    assert "MainModule/main line 107: MoveJ Offs(pCurrent, X, Y, Z)" in stop.description


@pytest.mark.parametrize("setup", [_symlink, _missing, _directory], ids=["symlink", "missing", "directory"])
def test_equivalent_on_an_unreadable_buffer(dirs, setup):
    a, b = _same(dirs, [b"4:5:6", setup], until=3.0)
    assert a.fault.name == b.fault.name == "ERR_FILEOPEN"


def _same_strict(tmp_path, frames, until=3.5):
    """The strict module against the strict Python transcription: the same joints and moves, a skipped frame
    at the same instant (ErrWrite's warning 80002 in RAPID, the twin's 90002 in Python), no fault."""
    a, qa, la = _run(thesis_strict, tmp_path / "python", frames, until)
    b, qb, lb = _run(STRICT, tmp_path / "rapid", frames, until)
    assert qa.shape == qb.shape and np.abs(qa - qb).max() <= 1e-9
    skips_a = [e.t for e in a.events.events if e.code == EventCode.FRAME_SKIPPED]
    skips_b = [e.t for e in b.events.events if e.code == EventCode.USER_WARNING and e.title == "Frame skipped"]
    assert skips_a == skips_b
    for c in (a, b):  # the stamps the recording plots are the skips and reads the counters count
        assert [t for st, t, _ in c.latency if st == "frame skipped"] == skips_a
        assert sum(st == "buffer read" for st, _, _ in c.latency) == c.counters["frames"]
    assert a.counters["moves"] == b.counters["moves"] and a.counters["frames_skipped"] == b.counters["frames_skipped"]
    assert a.fault is None and b.fault is None
    other = lambda c: [(e.t, int(e.code)) for e in c.events.events  # noqa: E731
                       if e.code not in (EventCode.FRAME_SKIPPED, EventCode.USER_WARNING, EventCode.STRTOVAL_FAILED)]
    assert other(a) == other(b)
    return a, b


@pytest.mark.parametrize("name", sorted(BAD_FRAMES))
def test_strict_equivalent_on_every_bad_frame_of_the_corpus(dirs, name):
    a, b = _same_strict(dirs, [b"4:5:6\n", BAD_FRAMES[name][0], b"1:1:1"])
    assert a.counters["frames_skipped"] == (0 if name == "CRLF" else 1)


@pytest.mark.parametrize("setup", [_symlink, _missing, _directory], ids=["symlink", "missing", "directory"])
def test_strict_equivalent_on_an_unreadable_buffer(dirs, setup):
    a, b = _same_strict(dirs, [b"4:5:6", setup])
    assert b.counters["frames_skipped"] == 1


@pytest.mark.parametrize("frame", [b"0" * 81 + b"5:0:0", b"0." + b"0" * 78 + b"9:0:0"],
                         ids=["81 zeros then 5", "a field worth 9e-79 spread over two reads"])
def test_the_strict_module_never_moves_by_a_field_split_across_readstr(dirs, frame):
    """Issue 15's first finding, for the RAPID strict module: a field longer than ReadStr's 80 characters must not
    spill into the next variable. The module reads the line and what follows it: a line over 80 characters is
    not one frame, and the robot does not move (the faithful program keeps ReadStr's behaviour)."""
    b, qb, _ = _run(STRICT, dirs / "rapid", [b"4:5:6\n", frame], until=2.5)
    assert b.fault is None and b.counters["frames_skipped"] == 1
    assert b.counters["moves"] == 2, "pHome and the first frame only"


@pytest.mark.parametrize("frame", [b"0" * 81 + b"5:0:0", b"0." + b"0" * 78 + b"9:0:0"],
                         ids=["81 zeros then 5", "a field worth 9e-79 spread over two reads"])
def test_the_strict_python_program_and_module_agree_on_a_field_split_across_readstr(dirs, frame):
    """The Python strict program (thesis-strict-python) refuses the long field as the module does."""
    a, b = _same_strict(dirs, [b"4:5:6\n", frame, b"1:1:1"])
    assert a.counters["frames_skipped"] == b.counters["frames_skipped"] == 1
