"""The acceptance case of a controller configured like a real one: abb-motion-program-exec, unmodified.

Its robot-side files (RAPID modules in ``HOME/``, SYS.cfg and EIO.cfg in ``config_params/``, that project's
code: never in this repository) come from the folder named by ``TWIN_AMPE_SYSTEM`` (the test skips, with its
reason, where it is not set); they are the system of ``twin consumer --system ... --rws``, in another process; its Python
client (the PyPI package, as its users call it) uploads a binary motion program to RAMDISK:, starts the task
T_ROB1 with the cycle "once", waits, reads the event log and downloads the joint log that the logger task wrote
every 4 ms. Oracles: the client's own log against the commanded targets — joint targets to float32's rounding,
cartesian ones through pinocchio's forward kinematics (`controller.kinematics`) within 0.01 mm, the MoveC's
samples on the circle through its three points; an unreachable target comes back as the client's exception,
written by the error_reporter task's trap.
"""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests.controller.rws.serving import ROOT, start_rws_consumer

ENV = "TWIN_AMPE_SYSTEM"
AMPE = Path(os.environ.get(ENV, "")) if os.environ.get(ENV) else None
# the modules in HOME/ beside config_params/ (the layout the thirdparty README gives), or beside it (the system
# loader takes both)
MODULES = None if AMPE is None else (AMPE / "HOME" if (AMPE / "HOME").is_dir() else AMPE)
pytestmark = pytest.mark.skipif(AMPE is None or not (AMPE / "config_params" / "SYS.cfg").is_file(),
                                reason=f"{ENV} does not name a system folder of abb_motion_program_exec's robot files "
                                       "(HOME/*.mod, HOME/motion_program_shared.sys, config_params/SYS.cfg and "
                                       "EIO.cfg, read from its public repository): they are that project's code, "
                                       "not in this repository")
abb = pytest.importorskip("abb_motion_program_exec")

TOOL = abb.tooldata(True, abb.pose([0, 0, 40.0], [1, 0, 0, 0]), abb.loaddata(0.2, [0, 0, 20.0], [1, 0, 0, 0], 0, 0, 0))
WOBJ = abb.wobjdata(False, True, "", abb.pose([300.0, 0, 100.0], [1, 0, 0, 0]), abb.pose([0, 0, 0], [1, 0, 0, 0]))
DOWN = [0.0, 0.0, 1.0, 0.0]  # the tool pointing down (as the client's examples)
CONF = abb.confdata(0, 0, 0, 0)


def rt(x, y, z):
    return abb.robtarget([x, y, z], DOWN, CONF, [0] * 6)


J1 = abb.jointtarget([10.0, 15.0, 20.0, 5.0, 30.0, -10.0], [0] * 6)
J2 = abb.jointtarget([-5.0, 10.0, 25.0, 0.0, 40.0, 15.0], [0] * 6)
P1, P2 = rt(50.0, -50.0, 250.0), rt(50.0, 50.0, 250.0)
CIR, P3 = rt(80.0, 80.0, 250.0), rt(110.0, 50.0, 250.0)


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    out = tmp_path_factory.mktemp("ampe")
    proc, port = start_rws_consumer(out, "--system", str(AMPE))
    try:
        yield abb.MotionProgramExecClient(base_url=f"http://127.0.0.1:{port}"), out
    finally:
        proc.send_signal(signal.SIGTERM)  # stops as Ctrl-C does, also where a script started the tests in the background
        try:
            proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def _tcp_in_wobj(q_deg: np.ndarray) -> np.ndarray:
    """The tool's TCP in the work object (mm), by pinocchio's forward kinematics of the logged joints."""
    from controller.kinematics import Kinematics

    kin = _tcp_in_wobj.kin = getattr(_tcp_in_wobj, "kin", None) or Kinematics()
    T = kin.forward(np.radians(q_deg.astype(float)))
    p = np.array(T.translation) * 1000.0 + T.rotation @ np.array([0.0, 0.0, 40.0])
    return p - np.array([300.0, 0.0, 100.0])


def test_the_clients_program_runs_and_its_log_holds_the_targets(controller):
    client, out = controller
    mp = abb.MotionProgram(tool=TOOL, wobj=WOBJ)
    mp.MoveAbsJ(J1, abb.v1000, abb.fine)
    mp.WaitTime(0.02)  # a fine point is passed at rest for an instant only: the log samples every 4 ms
    mp.MoveJ(P1, abb.v1000, abb.fine)
    mp.WaitTime(0.02)  # each cartesian target held an instant too, so that the 4 ms log samples it at rest
    mp.MoveL(P2, abb.v500, abb.fine)
    mp.WaitTime(0.02)
    mp.MoveC(CIR, P3, abb.v100, abb.fine)  # 0.9 s on the arc: a pause of the loaded machine still leaves samples on it
    mp.WaitTime(0.1)
    mp.MoveAbsJ(J2, abb.v1000, abb.fine)
    mp.WaitTime(0.05)  # the logger samples the robot at rest there (the log closes when the program ends)
    log = client.execute_motion_program(mp)
    assert log.column_headers == ["timestamp", "cmdnum", "J1", "J2", "J3", "J4", "J5", "J6"]
    d = log.data
    assert len(d) > 50
    assert np.all(np.diff(d[:, 0]) >= 0), "the logger's clock never goes back"
    # the command numbers as the module reports them: a Trigg move's at its start, a WaitTime's at its start, a
    # MoveAbsJ's never (its history entry is -1 in motion_program_exec.mod)
    assert set(d[:, 1].tolist()) == {-1.0, *map(float, range(2, 9)), 10.0} and np.all(np.diff(d[:, 1]) >= 0)
    q = d[:, 2:]
    for j in (J1, J2):  # joint targets: reached to float32's rounding of the log
        want = np.array(j.robax, dtype=np.float32)
        assert np.min(np.max(np.abs(q - want), axis=1)) <= 2e-5, f"{j.robax} is not in the log"
    tcp = np.array([_tcp_in_wobj(row) for row in q])
    for p in (P1, P2, P3):  # cartesian targets, through the controller's kinematics
        err = np.min(np.linalg.norm(tcp - np.array(p.trans), axis=1))
        assert err < 0.01, f"{p.trans}: the TCP came no nearer than {err:.4f} mm"
    # the MoveC's samples (command 7) on the circle through P2, CIR, P3: center (80, 50), radius 30 in z = 250
    arc = tcp[d[:, 1] == 7.0]
    assert len(arc) > 10
    r = np.linalg.norm(arc[:, :2] - [80.0, 50.0], axis=1)
    assert np.max(np.abs(r - 30.0)) < 0.05 and np.max(np.abs(arc[:, 2] - 250.0)) < 0.05
    assert np.max(arc[:, 1]) > 79.0, "the arc passes through the circle point (80, 80), not the chord"
    events = client.abb_client.read_event_log()
    begun = [e for e in events if e.code == 80003 and e.args and e.args[0] == "Motion Program Begin"]
    assert begun and begun[0].args[1] == "Motion Program Begin", "ErrWrite's header and reason are its arguments"


def test_an_unreachable_target_comes_back_as_the_clients_error_and_the_next_program_runs(controller):
    client, _ = controller
    mp = abb.MotionProgram(tool=TOOL, wobj=WOBJ)
    mp.MoveJ(P1, abb.v1000, abb.fine)
    mp.MoveL(rt(2500.0, 0.0, 250.0), abb.v1000, abb.fine)
    with pytest.raises(Exception, match=r"Motion Program Failed at command number .*error title 'ERR_") as info:
        client.execute_motion_program(mp)
    assert "OUTSIDE_REACH" in str(info.value) or "ROBLIMIT" in str(info.value) or "WORLDZONE" in str(info.value)
    ok = abb.MotionProgram(tool=TOOL, wobj=WOBJ)
    ok.MoveAbsJ(J1, abb.v1000, abb.fine)
    ok.WaitTime(0.05)
    log = client.execute_motion_program(ok)
    assert np.min(np.max(np.abs(log.data[:, 2:] - np.array(J1.robax, dtype=np.float32)), axis=1)) <= 2e-5


def test_every_thirdparty_module_checks_without_an_error():
    """``twin rapid check`` on the system (three tasks) and on the optional EGM module in T_ROB1."""
    import sys

    for extra in ([], [str(MODULES / "motion_program_exec_egm.mod")]):
        r = subprocess.run([sys.executable, "-m", "twin.cli", "rapid", "check", "--system", str(AMPE), *extra],
                           capture_output=True, text=True, cwd=ROOT, timeout=120)
        assert r.returncode == 0, r.stdout + r.stderr
        errors = [ln for ln in r.stdout.splitlines() if ln and not ln.startswith("ok:") and "warning:" not in ln]
        assert errors == [], errors
    assert Path(MODULES / "motion_program_logger.mod").is_file()


def test_rws_serves_the_systems_tasks_and_signals_with_their_access(controller):
    """abb-robot-client's RWS class (the client's own transport) on the resources of a system."""
    client, _ = controller
    rws = client.abb_client
    tasks = rws.get_tasks()
    assert set(tasks) == {"T_ROB1", "logger", "error_reporter"}
    assert tasks["T_ROB1"].motiontask and tasks["T_ROB1"].type_ == "norm"
    assert tasks["logger"].type_ == "semi" and tasks["logger"].excstate == "started", "a background task runs"
    assert rws.get_execution_state().ctrlexecstate == "stopped" and rws.get_controller_state() == "motoron"
    # -Access "All": a client writes it; the default access: only RAPID does (403 from the twin, one line)
    rws.set_analog_io("motion_program_seqno_command", 7)
    assert rws.get_analog_io("motion_program_seqno_command") == 7.0
    rws.set_analog_io("motion_program_seqno_command", 0)
    with pytest.raises(Exception, match="Access"):
        rws.set_analog_io("motion_program_current_cmd_num", 5)
    with pytest.raises(Exception, match="digital signal: 0 or 1"):
        rws.set_digital_io("motion_program_log_motion", 1) or rws._do_post(
            "rw/iosystem/signals/Local/DRV_1/motion_program_log_motion?action=set", {"lvalue": "2"})
    assert rws.get_digital_io("motion_program_log_motion") == 1, "EIO.cfg's -Default 1"
    with pytest.raises(Exception, match="not found"):
        rws.get_analog_io("no_such_signal")
    with pytest.raises(Exception, match="only NORMAL tasks"):
        rws.deactivate_task("logger")
    assert rws.get_ramdisk_path() == "$RAMDISK"
