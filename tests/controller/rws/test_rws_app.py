"""The RWS application without a socket: `RwsApp.handle(Request) -> Response` for both backends (the one
program's controller and a system folder's) through the one route table; no route shadowed by another."""

from __future__ import annotations

import json
import re

import pytest

from controller.irc5 import IRC5
from controller.irc5.system import System, load_system
from controller.programs.modules import mounts_for
from controller.rapid.lang.interp import Mounts, bind, load
from controller.rws.app import ROUTES, Request, RwsApp
from controller.rws.server import RwsController
from tests.controller.rapid.test_tasks_and_interrupts import TWO_MODULES, TWO_TASKS, make_system
from tests.controller.test_irc5 import Q_HOME

MODULE = """MODULE shown
  PERS num count := 3;
  CONST num fixed := 1;
  PROC main()
    count := count + 1;
  ENDPROC
ENDMODULE
"""


def call(app, method, target, body=b"", session="s1"):
    r = app.handle(Request(method, target, body if isinstance(body, bytes) else body.encode(), "127.0.0.1:80",
                           session))
    return r.status, (json.loads(r.body()) if r.content_type == "application/json" and r.body() else r.body())


def message(payload) -> str:
    return payload["_embedded"]["status"]["msg"]


@pytest.fixture
def program(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    c = IRC5(q0=Q_HOME)
    c.rapid_task = bind(load([(MODULE, "shown.mod")]), c, mounts_for(home), out=[])
    ctrl = RwsController(c, home)
    yield RwsApp(ctrl), ctrl, home
    c.rapid_task.close()


def test_the_one_programs_controller_answers_through_the_table(program):
    app, ctrl, home = program
    status, p = call(app, "GET", "/rw/rapid/execution?json=1")
    assert (status, p["_embedded"]["_state"][0]["ctrlexecstate"]) == (200, "stopped")
    assert call(app, "POST", "/rw/rapid/execution?action=start", "regain=continue")[0] == 204
    assert ctrl.requests == ["start"]  # queued for the wall-clock driver
    assert call(app, "GET", "/rw/rapid/symbol/data/RAPID/T_ROB1/count?json=1")[1]["_embedded"]["_state"][0][
        "value"] == "3"
    assert call(app, "POST", "/rw/rapid/symbol/data/RAPID/T_ROB1/count?action=set", "value=7")[0] == 204
    assert ctrl.task.globals["count"].value == 7
    status, p = call(app, "POST", "/rw/rapid/symbol/data/RAPID/T_ROB1/fixed?action=set", "value=2")
    assert status == 400 and "CONST" in message(p)
    status, p = call(app, "POST", "/rw/rapid/symbol/data/RAPID/T_ROB1/count?action=set", "value=count%2B1")
    assert status == 400 and "not an expression" in message(p)
    assert call(app, "POST", "/rw/iosystem/signals/Local/DRV_1/DO_Gripper?action=set", "lvalue=1")[0] == 204
    assert ctrl.signals["DO_Gripper"] == 1.0
    status, p = call(app, "GET", "/rw/iosystem/signals/nope")
    assert status == 404 and "DO_Gripper" in message(p)
    status, p = call(app, "POST", "/rw/rapid/tasks/T_ROB1?action=deactivate")
    assert status == 400 and "system folder" in message(p)
    status, p = call(app, "PATCH", "/rw/rapid/execution")
    assert status == 404 and message(p) == "no resource PATCH /rw/rapid/execution"


def test_the_file_service_reaches_plain_names_of_home_only(program):
    app, ctrl, home = program
    assert call(app, "PUT", "/fileservice/$HOME/a.txt", b"hello")[0] == 201
    assert (home / "a.txt").read_bytes() == b"hello"
    assert call(app, "GET", "/fileservice/$HOME/a.txt") == (200, b"hello")
    status, p = call(app, "GET", "/fileservice/$HOME/?json=1")
    assert [i["_title"] for i in p["_embedded"]["_state"]] == ["a.txt"]
    for target, code in (("/fileservice/$HOME/..%2Fx", 403), ("/fileservice/$HOME/.hidden", 403),
                         ("/fileservice/$TEMP/a.txt", 403), ("/fileservice", 403), ("/fileservice/$HOME/b", 404)):
        assert call(app, "GET", target)[0] == code, target
    assert call(app, "DELETE", "/fileservice/$HOME/a.txt")[0] == 204 and not (home / "a.txt").exists()


def test_a_subscription_opens_polls_and_is_freed(program):
    app, ctrl, home = program
    status, page = call(app, "POST", "/subscription", "resources=1&1=/rw/rapid/execution;ctrlexecstate")
    assert status == 201
    sid = re.search(rb"poll/(\d+)", page).group(1).decode()
    r = app.handle(Request("GET", f"/poll/{sid}", session="s1"))
    assert r.websocket == sid  # the adapter serves the WebSocket on this connection
    status, p = call(app, "POST", "/subscription", "resources=1&1=/etc/passwd")
    assert status == 400 and "the twin subscribes to" in message(p)
    many = "&".join(f"resources={k}&{k}=/rw/elog/0" for k in range(65))
    status, p = call(app, "POST", "/subscription", many)
    assert status == 400 and message(p) == "at most 64 resources in one subscription"
    assert call(app, "DELETE", f"/subscription/{sid}")[0] == 200
    assert call(app, "DELETE", f"/subscription/{sid}")[0] == 404
    assert call(app, "GET", f"/poll/{sid}")[0] == 404
    sids = [call(app, "POST", "/subscription", "resources=1&1=/rw/elog/0", session="s2") for _ in range(3)]
    assert all(s == 201 for s, _ in sids)
    app.subs.free_session("s2")  # logout ends a session's subscriptions with it
    assert all(app.subs.get(re.search(rb"poll/(\d+)", p).group(1).decode()) is None for _, p in sids)


def test_a_system_folders_controller_answers_through_the_same_table(tmp_path):
    a = "MODULE a\n  PROC main()\n    WaitTime 0.1;\n  ENDPROC\nENDMODULE\n"
    b = "MODULE b\n  PROC helper_main()\n    WaitTime 0.1;\n  ENDPROC\nENDMODULE\n"
    shared = "MODULE shared\n  PERS num counter := 0;\nENDMODULE\n"
    folder = make_system(tmp_path, TWO_TASKS, TWO_MODULES, {"shared.sys": shared, "a.mod": a, "b.mod": b},
                         signals='      -Name "go" -SignalType "DO" -Access "All"\n\n'
                                 '      -Name "locked" -SignalType "DO"\n')
    cfg = load_system(folder)
    c = IRC5(q0=Q_HOME)
    ramdisk = folder / "RAMDISK"
    ramdisk.mkdir()
    system = System(cfg, c, Mounts({"HOME:": cfg.home, "RAMDISK:": ramdisk}), out=c.tp)
    try:
        app = RwsApp(RwsController(c, cfg.home, system=system, devices={"$RAMDISK": ramdisk}))
        status, p = call(app, "GET", "/rw/rapid/tasks?json=1")
        assert [t["name"] for t in p["_embedded"]["_state"]] == ["T_ROB1", "helper"]
        assert call(app, "POST", "/rw/rapid/tasks/helper?action=deactivate")[0] == 204
        assert not system.run("helper").active
        status, p = call(app, "POST", "/rw/rapid/tasks/nobody?action=activate")
        assert status == 404 and "T_ROB1, helper" in message(p)
        status, p = call(app, "POST", "/rw/rapid/execution?action=start", "cycle=twice")
        assert status == 400 and "once, forever or asis" in message(p)
        assert call(app, "POST", "/rw/rapid/execution?action=start", "cycle=once")[0] == 204
        assert call(app, "GET", "/rw/rapid/execution?json=1")[1]["_embedded"]["_state"][0]["ctrlexecstate"] == \
            "running"
        assert call(app, "POST", "/rw/rapid/execution?action=resetpp")[0] == 409  # stop first
        assert call(app, "POST", "/rw/rapid/execution?action=stop")[0] == 204
        assert call(app, "POST", "/rw/iosystem/signals/Local/DRV_1/go?action=set", "lvalue=1")[0] == 204
        assert call(app, "GET", "/rw/iosystem/signals/go?json=1")[1]["_embedded"]["_state"][0]["lvalue"] == "1"
        assert call(app, "POST", "/rw/iosystem/signals/locked?action=set", "lvalue=1")[0] == 403
        assert call(app, "GET", "/ctrl/$RAMDISK?json=1")[1]["_embedded"]["_state"][0]["_value"] == "$RAMDISK"
        assert call(app, "PUT", "/fileservice/$RAMDISK/prog.bin", b"\x01\x02")[0] == 201
        assert (ramdisk / "prog.bin").read_bytes() == b"\x01\x02"
        assert call(app, "GET", "/fileservice/$TEMP/x")[0] == 404  # a device the system does not have
        assert call(app, "GET", "/fileservice/$ELSEWHERE/x")[0] == 403
    finally:
        system.close()


@pytest.mark.parametrize("route", ROUTES, ids=lambda r: f"{r.method} {r.pattern} {r.action}")
def test_every_route_is_reached_by_its_own_request(route):
    """No route is shadowed by one before it in the table."""
    path = route.pattern.replace("{rest*}", "T_ROB1/x").replace("{sid}", "1").replace("{var}", "$TEMP")
    method = "PUT" if route.method == "*" else route.method
    found, _ = RwsApp(None).route(method, path, route.action)
    assert found is route
