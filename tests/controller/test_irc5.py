"""The emulated IRC5 running the thesis's RAPID program against real files, in simulated time."""

from __future__ import annotations

import os

import numpy as np
import pytest
import simpy

from controller import irc5 as ir
from controller.irc5 import IRC5, run_simpy
from controller.irc5 import RapidFileSource
from controller.programs import thesis, thesis_strict
from controller.transport.files import LinkNames
from controller.rapid import RobTarget
from controller.programs.thesis_data import thesis_phome

Q_HOME = np.array([-1.0511856959, 0.0372526128, 0.1363677781, 0.0001622365, 1.3960249144, 0.9375421358])
N = LinkNames()


def _controller(tmp_path, q0, strict: bool = False):
    """The emulated IRC5 and the thesis's program (faithful or strict) on the files of ``tmp_path``."""
    c = IRC5(q0=q0)
    link = RapidFileSource(tmp_path)
    link.bootstrap()
    return c, (thesis_strict if strict else thesis)(c, link)


def _handover(d, env, setup):
    """Wait for semaphoreB as the producer does, remove it, let ``setup`` lay the buffer, create semaphoreA."""
    while not os.path.exists(d / N.semaphore_b):
        yield env.timeout(0.1)
    os.remove(d / N.semaphore_b)
    setup(d / N.buffer)
    (d / N.semaphore_a).write_bytes(b"")


def _raw(data: bytes):
    def setup(path):
        if path.is_symlink() or path.is_file():
            path.unlink()
        path.write_bytes(data)
    return setup


def run_case(tmp_path, setup, strict: bool, first=b"4:5:6\n", until=4.0):
    c, program = _controller(tmp_path, Q_HOME, strict)
    env = simpy.Environment()
    env.process(run_simpy(env, c, program))
    seen = {}

    def producer(env):
        yield env.timeout(0.3)
        yield from _handover(tmp_path, env, _raw(first))
        yield env.timeout(1.5)
        seen["before"] = c.crobt()
        yield from _handover(tmp_path, env, setup)

    env.process(producer(env))
    env.run(until=until)
    after = c.crobt()
    moved = np.array(after.trans) - np.array(seen["before"].trans)
    return c, moved


OLD = (4.0, 5.0, 6.0)
# raw bytes -> what the thesis program does with them (faithful): the vector it moves by
BAD_FRAMES = {
    "empty": (b"", OLD),
    "two fields": (b"1:2", (1, 2, 6)),
    "four fields": (b"1:2:3:4", (1, 2, 3)),
    "words": (b"a:b:c", OLD),
    "nan": (b"nan:0:0", (4, 0, 0)),
    "inf": (b"inf:0:0", (4, 0, 0)),
    "1e309": (b"1e309:0:0", (4, 0, 0)),
    "beyond float32": (b"1e39:0:0", (4, 0, 0)),
    "decimal commas": (b"1,5:2,5:3,5", OLD),
    "CRLF": (b"1:2:3\r\n", (1, 2, 6)),
    "byte-order mark": (b"\xef\xbb\xbf1:2:3", (4, 2, 3)),
    "unicode minus": ("\u22121:2:3".encode(), (4, 2, 3)),
    "blanks": (b" 1 : 2 : 3 ", OLD),
    "oversized": (b"1:2:3" + b"0" * 5000, (1, 2, 6)),
    "binary bytes": (b"\x00\x01\xff\xfe:\x10:\x80", OLD),
    "trailing colon": (b"1:2:3:", (1, 2, 3)),
    "leading colon": (b":1:2", (4, 1, 2)),
    "only a newline": (b"\n", OLD),
    "hexadecimal": (b"0x10:0:0", (4, 0, 0)),
    "NUL separators": (b"1\x002\x003", OLD),
    "semicolons": (b"1;2;3", OLD),
    "double minus": (b"--1:2:3", (4, 2, 3)),
}


@pytest.mark.parametrize("name", sorted(BAD_FRAMES))
def test_bad_frame_in_the_faithful_program(tmp_path, name):
    data, vector = BAD_FRAMES[name]
    c, moved = run_case(tmp_path, _raw(data), strict=False)
    assert c.fault is None, "the thesis program keeps running"
    assert np.allclose(moved, vector, atol=0.01), f"{name}: moved {moved}, the thesis program moves by {vector}"
    if tuple(vector) != (1, 2, 3):
        assert c.events.count(ir.EventCode.STRTOVAL_FAILED) >= 1, "each failed StrToVal is an event"


@pytest.mark.parametrize("name", sorted(set(BAD_FRAMES) - {"CRLF"}))
def test_bad_frame_in_strict_mode_never_moves_the_robot(tmp_path, name):
    data, _ = BAD_FRAMES[name]
    c, moved = run_case(tmp_path, _raw(data), strict=True)
    assert c.fault is None
    assert np.allclose(moved, 0.0, atol=1e-6), f"{name}: strict mode moved {moved}"
    assert c.counters["frames_skipped"] == 1 and c.events.count(ir.EventCode.FRAME_SKIPPED) == 1
    skip = next(e for e in c.events.events if e.code == ir.EventCode.FRAME_SKIPPED)
    assert any(w in skip.description for w in ("field", "frame", "byte-order")), skip.description


def test_strict_mode_reads_crlf_frames(tmp_path):
    c, moved = run_case(tmp_path, _raw(b"1:2:3\r\n"), strict=True)
    assert np.allclose(moved, (1, 2, 3), atol=0.01)


def _symlink(path):
    target = path.with_name("elsewhere.txt")
    target.write_text("7:7:7")
    path.unlink()
    path.symlink_to(target)


def _missing(path):
    path.unlink()


def _directory(path):
    path.unlink()
    path.mkdir()


@pytest.mark.parametrize("setup", [_symlink, _missing, _directory], ids=["symlink", "missing", "directory"])
def test_unreadable_buffer(tmp_path, setup):
    c, moved = run_case(tmp_path, setup, strict=False)
    assert c.fault is not None and c.fault.name == "ERR_FILEOPEN", "faithful: an unhandled error stops the program"
    assert c.program_pointer.startswith("Open"), "the program pointer stays on the faulty instruction"
    assert np.allclose(moved, 0.0, atol=1e-6)


@pytest.mark.parametrize("setup", [_symlink, _missing, _directory], ids=["symlink", "missing", "directory"])
def test_unreadable_buffer_strict(tmp_path, setup):
    c, moved = run_case(tmp_path, setup, strict=True)
    assert c.fault is None and c.counters["frames_skipped"] == 1
    assert np.allclose(moved, 0.0, atol=1e-6)


def test_copyfile_onto_an_existing_semaphore_b_stops_the_program(tmp_path):
    def setup(path):
        path.write_bytes(b"1:1:1\n")
        (path.parent / N.semaphore_b).write_bytes(b"")  # a second producer, or a stale file
    c, moved = run_case(tmp_path, setup, strict=False)
    assert c.fault is not None and c.fault.name == "ERR_FILEEXIST"
    assert c.program_pointer.startswith("CopyFile")
    assert np.allclose(moved, 0.0, atol=1e-6)


def test_movel_phome_ends_on_phome(tmp_path):
    q0 = np.array([-0.8, 0.2, 0.3, 0.0, 1.0, 0.5])
    c, program = _controller(tmp_path, q0)
    env = simpy.Environment()
    env.process(run_simpy(env, c, program))
    env.run(until=6.0)
    T = c.wobj.to_base(thesis_phome())
    err = np.linalg.norm(np.array(c.kin.forward(c.q_ref(6.0)).translation) - np.array(T.translation)) * 1000
    assert err < 0.01
    assert c.crobt().robconf == thesis_phome().robconf


def test_unreachable_offs_target_gives_50050_and_no_jump(tmp_path):
    c, program = _controller(tmp_path, Q_HOME)
    env = simpy.Environment()
    env.process(run_simpy(env, c, program))
    q_log = []

    def producer(env):
        yield env.timeout(0.3)
        yield from _handover(tmp_path, env, _raw(b"0:800:0\n"))  # 0.8 m along the base x: out of reach

    def sampler(env):
        while True:
            q_log.append(c.q_ref(env.now))
            yield env.timeout(0.001)

    env.process(producer(env))
    env.process(sampler(env))
    env.run(until=2.0)
    assert c.events.count(ir.EventCode.OUTSIDE_REACH) == 1
    assert c.fault is not None and c.fault.name == "ERR_OUTSIDE_REACH"
    q_log = np.array(q_log)
    assert np.max(np.abs(q_log - Q_HOME)) < 1e-9, "the robot stays where it was"


def test_a_frame_that_arrives_in_time_is_blended(tmp_path):
    """Frames every 50 ms (faster than each 10 mm move): corner paths, no stop points."""
    c, program = _controller(tmp_path, Q_HOME)
    env = simpy.Environment()
    env.process(run_simpy(env, c, program))

    def producer(env):
        yield env.timeout(0.3)
        for _ in range(10):
            yield from _handover(tmp_path, env, _raw(b"10:0:0\n"))
            yield env.timeout(0.01)

    env.process(producer(env))
    env.run(until=4.0)
    assert c.counters["frames"] == 10
    assert c.planner.corner_paths >= 5
    assert c.motion_pointer == "standstill"


def test_thesis_program_generator_is_the_documented_api():
    assert thesis.__doc__ and "CRobT" in thesis.__doc__
    assert RobTarget is not None


def test_the_polling_wait_is_the_transports_setting(tmp_path):
    """timing.consumer_poll_s reaches the program: the WaitTime of the polling loop is the configured one."""
    c = IRC5(q0=Q_HOME)
    link = RapidFileSource(tmp_path, poll_s=0.05)
    link.bootstrap()
    env = simpy.Environment()
    env.process(run_simpy(env, c, thesis(c, link)))
    env.run(until=3.0)
    assert c.program_pointer == "WaitTime 0.05"


def test_crobt_and_moves_honour_the_tool(tmp_path):
    """A tool 100 mm along the flange's z: CRobT reports its TCP, and a move puts that TCP on the target."""
    from controller.rapid import Pose, ToolData, speed, zone

    tool = ToolData(tframe=Pose((0.0, 0.0, 100.0)))
    c = IRC5(q0=Q_HOME)
    flange = c.crobt()
    tcp = c.crobt(tool=tool)
    T = c.kin.forward(Q_HOME)
    expected = c.wobj.from_base(T * tool.tframe.to_se3()).trans
    assert np.allclose(tcp.trans, expected, atol=1e-9)
    assert abs(np.linalg.norm(np.array(tcp.trans) - np.array(flange.trans)) - 100.0) < 1e-9
    c.set_motors(True)
    target = RobTarget(tuple(np.array(tcp.trans) + [10.0, 0.0, 0.0]), tcp.rot, tcp.robconf)
    env = simpy.Environment()

    def program():
        yield from c.move_j(target, speed("v100"), zone("fine"), tool=tool)

    env.process(run_simpy(env, c, program()))
    env.run(until=3.0)
    assert np.allclose(c.crobt(tool=tool).trans, target.trans, atol=1e-6)
