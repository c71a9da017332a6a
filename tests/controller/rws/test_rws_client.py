"""Robot Web Services with a real client, unmodified: `abb_robot_client.rws.RWS` in this process, the emulated IRC5
(`twin consumer --rws 127.0.0.1:0`) in another, over real HTTP with digest authentication; and what a hostile or
careless client gets (401, 403, 413) without anything written."""

from __future__ import annotations

import time

import pytest
import requests

from tests.controller.rws.serving import start_rws_program
from tests.controller.waiting import wait_for

rws_mod = pytest.importorskip("abb_robot_client.rws")
BOUND_S = 60  # a bound on a hang: each wait below is for an event

MODULE = '''MODULE Counter
    PERS num counter := 0;
    PERS num target := 0;
    PERS string note := "hello";
    CONST num fixed := 3;
    PROC main()
        WHILE TRUE DO
            counter := counter + 1;
            IF target <> 0 THEN
                TPWrite "target " \\Num:=target;
                target := 0;
            ENDIF
            WaitTime 0.05;
        ENDWHILE
    ENDPROC
ENDMODULE
'''


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    proc, port, home = start_rws_program(tmp_path_factory.mktemp("rws"), "counter.mod", MODULE, "--seconds", "900")
    url = f"http://127.0.0.1:{port}"
    yield url, home, proc
    proc.kill()


def test_the_real_client_runs_the_controller(controller):
    url, home, proc = controller
    rws = rws_mod.RWS(url)
    assert rws.get_execution_state().ctrlexecstate == "running"
    assert rws.get_controller_state() == "motoron" and rws.get_operation_mode() == "AUTO"
    assert rws.get_tasks()["T_ROB1"].active
    a = rws.get_rapid_variable_num("counter")
    wait_for(lambda: rws.get_rapid_variable_num("counter") > a, BOUND_S, "the program to run")
    rws.set_rapid_variable_num("target", 7)
    wait_for(lambda: rws.get_rapid_variable_num("target") == 0, BOUND_S, "the program to see the value and clear it")
    assert rws.get_rapid_variable("note") == '"hello"'
    rws.set_rapid_variable("note", '"changed"')
    assert rws.get_rapid_variable("note") == '"changed"'
    names = {s["name"] for s in rws.get_rapid_variables()}
    assert {"counter", "target", "note", "fixed"} <= names
    # stop and start
    rws.stop()
    wait_for(lambda: rws.get_execution_state().ctrlexecstate == "stopped", BOUND_S, "the stop")
    c1 = rws.get_rapid_variable_num("counter")
    time.sleep(0.3)  # a non-event: nothing may change while stopped (a slower machine only makes this easier)
    assert rws.get_rapid_variable_num("counter") == c1, "stopped means stopped"
    rws.start()
    wait_for(lambda: rws.get_execution_state().ctrlexecstate == "running"
             and rws.get_rapid_variable_num("counter") > c1, BOUND_S, "the start")
    # the robot
    jt = rws.get_jointtarget()
    assert len(jt.robax) == 6
    rt = rws.get_robtarget()
    assert abs(sum(x * x for x in rt.rot) - 1.0) < 1e-6
    # the event log
    log = rws.read_event_log()
    assert any("Program started" in e.title for e in log) and any("stopped through RWS" in e.desc for e in log)
    # files in $HOME
    rws.upload_file("$HOME/frame.txt", b"12:-3.5:7\n")
    assert (home / "frame.txt").read_bytes() == b"12:-3.5:7\n"
    assert "frame.txt" in rws.list_files("$HOME")
    assert rws.read_file("$HOME/frame.txt") == b"12:-3.5:7\n"
    rws.delete_file("$HOME/frame.txt")
    assert not (home / "frame.txt").exists()
    with pytest.raises(Exception):
        rws.set_rapid_variable_num("fixed", 4)  # a CONST


RESOURCES = ["rw/rapid/execution", "rw/rapid/tasks", "rw/rapid/symbol/data/RAPID/T_ROB1/counter", "rw/panel/ctrlstate",
             "rw/panel/opmode", "rw/panel/speedratio", "rw/motionsystem/mechunits/ROB_1/jointtarget", "rw/elog/0",
             "fileservice/$HOME", "rw/iosystem/signals/Local/DRV_1/DO_Gripper"]


@pytest.mark.parametrize("resource", RESOURCES)
def test_no_or_wrong_credentials_get_401(controller, resource):
    url, _, _ = controller
    assert requests.get(f"{url}/{resource}?json=1", timeout=10).status_code == 401
    bad = requests.auth.HTTPDigestAuth("Default User", "wrong")
    assert requests.get(f"{url}/{resource}?json=1", auth=bad, timeout=10).status_code == 401
    intruder = requests.auth.HTTPDigestAuth("Admin", "robotics")
    assert requests.post(f"{url}/rw/rapid/execution?action=stop&json=1", auth=intruder, timeout=10).status_code == 401


@pytest.mark.parametrize("path", ["..%2F..%2Fetc%2Fpasswd", "../outside.txt", "%2Fetc%2Fpasswd", "sub/dir.txt",
                                  "link.txt", ".hidden", "a%00b"])
def test_the_file_service_stays_in_home(controller, path):
    url, home, _ = controller
    if path == "link.txt" and not (home / "link.txt").exists():
        (home / "link.txt").symlink_to("/etc/hostname")
    auth = requests.auth.HTTPDigestAuth("Default User", "robotics")
    for method in ("GET", "PUT", "DELETE"):
        r = requests.request(method, f"{url}/fileservice/$HOME/{path}", data=b"x", auth=auth, timeout=10)
        assert r.status_code in (403, 404), (method, path, r.status_code)
    assert not (home.parent / "outside.txt").exists() and not (home / "sub").exists()


def test_an_upload_beyond_the_bound_is_refused_without_writing(controller):
    url, home, _ = controller
    auth = requests.auth.HTTPDigestAuth("Default User", "robotics")
    r = requests.put(f"{url}/fileservice/$HOME/big.bin", data=b"\0" * 1_500_000, auth=auth, timeout=30)
    assert r.status_code == 413
    assert not (home / "big.bin").exists()


def test_subscriptions_push_a_variable_the_execution_state_and_the_event_log(controller):
    url, _, _ = controller
    rws = rws_mod.RWS(url)
    got = []
    T, P = rws_mod.SubscriptionResourceType, rws_mod.SubscriptionResourcePriority
    sub = rws.subscribe([rws_mod.SubscriptionResourceRequest(T.PersVar, P.High, "counter"),
                         rws_mod.SubscriptionResourceRequest(T.ExecutionState, P.Medium),
                         rws_mod.SubscriptionResourceRequest(T.Elog, P.Medium)], got.append)
    values = lambda: [g for g in list(got) if type(g).__name__ == "VariableValue"]  # noqa: E731
    states = lambda: [g.ctrlexecstate for g in list(got) if type(g).__name__ == "RAPIDExecutionState"]  # noqa: E731
    elog = lambda: [g for g in list(got) if type(g).__name__ == "EventLogEntryEvent"]  # noqa: E731
    try:
        wait_for(lambda: len(values()) >= 3, BOUND_S, "three pushed values of the counter")
        rws.stop()
        wait_for(lambda: "stopped" in states(), BOUND_S, "the pushed stop")
        rws.start()
        wait_for(lambda: states()[-1] == "running" and len(elog()) >= 2, BOUND_S, "the pushed start and its events")
    finally:
        sub.close()
    values, states, elog = values(), states(), elog()
    # (the client names the path's parts name=T_ROB1, task=counter: its own reading of RobotWare's path)
    assert len(values) >= 3 and "counter" in (values[0].name, values[0].task), got[:5]
    assert len({float(v.value) for v in values}) == len(values), "each push is a new value"
    assert "stopped" in states and states[-1] == "running", states
    assert len(elog) >= 2, "the stop and the start are events"


OTHER = '''MODULE Other
    PERS num marker := 41;
    PROC main()
        marker := marker + 1;
        WHILE TRUE DO
            WaitTime 0.1;
        ENDWHILE
    ENDPROC
ENDMODULE
'''


def test_a_module_uploaded_loaded_and_started_through_rws_runs_in_the_interpreter(controller):
    url, home, _ = controller
    rws = rws_mod.RWS(url)
    rws.upload_file("$HOME/broken.mod", b"MODULE Broken\nPROC main()\nMoveJJ p;\nENDPROC\nENDMODULE\n")
    rws.upload_file("$HOME/other.mod", OTHER.encode())
    rws.stop()
    wait_for(lambda: rws.get_execution_state().ctrlexecstate == "stopped", BOUND_S, "the stop")
    with pytest.raises(Exception, match="unknown instruction 'MoveJJ'"):
        rws._do_post("rw/rapid/tasks/T_ROB1?action=loadmod", {"modulepath": "$HOME/broken.mod"})
    rws._do_post("rw/rapid/tasks/T_ROB1?action=loadmod", {"modulepath": "$HOME/other.mod", "replace": "true"})
    wait_for(lambda: any("Module loaded" in e.title for e in rws.read_event_log()), BOUND_S, "the driver to take it")
    rws.start()

    def marker():
        try:
            return rws.get_rapid_variable_num("marker")
        except Exception:  # noqa: BLE001 - not there until the new module's task exists
            return None

    wait_for(lambda: marker() == 42, BOUND_S, "the uploaded module's main to run")
    assert rws.get_execution_state().ctrlexecstate == "running"
    assert any("Module loaded" in e.title for e in rws.read_event_log())


def test_the_file_service_refuses_a_fifo_and_a_hard_link_without_hanging(controller, tmp_path):
    import os

    url, home, _ = controller
    os.mkfifo(home / "pipe.txt")
    outside = tmp_path / "outside-secret.txt"
    outside.write_text("secret")
    os.link(outside, home / "hard.txt")
    auth = requests.auth.HTTPDigestAuth("Default User", "robotics")
    for method in ("GET", "PUT", "DELETE"):  # a FIFO is never opened (a GET would block), written or removed
        r = requests.request(method, f"{url}/fileservice/$HOME/pipe.txt", data=b"x", auth=auth, timeout=10)
        assert r.status_code == 403, (method, r.status_code)
    # a hard link to a file elsewhere is never read; PUT and DELETE change the name in $HOME, not the file
    assert requests.get(f"{url}/fileservice/$HOME/hard.txt", auth=auth, timeout=10).status_code == 403
    assert requests.put(f"{url}/fileservice/$HOME/hard.txt", data=b"x", auth=auth, timeout=10).status_code == 201
    assert (home / "hard.txt").read_bytes() == b"x" and outside.read_text() == "secret"
