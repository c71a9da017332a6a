"""Controller room (RAPID language): multitasking and the system — ``GetTaskName``, ``WaitSyncTask``,
``ExitCycle``, ``BookErrNo``, ``ErrRaise``, ``SkipWarn``, ``GetSysInfo``, ``Dim``, ``TestAndSet``/
``WaitTestAndSet``, ``TaskRunMec``/``TaskRunRob``.

Semantics [doc: the kernel facts, section 2]: every task has its own program pointer and data; PERS of the same
name and type are one datum for all tasks; ``WaitSyncTask s, tasks`` waits until every task of the list has
reached a WaitSyncTask with the same sync identity (ERR_WAITSYNCTASK after \\TimeOut).
"""

from __future__ import annotations

from controller.irc5.controller import RapidError, Wait
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import P, builtin

POLL_S = 0.004
#: GetSysInfo's answers for the twin [assumed: a virtual controller answers "VC" for \LanIp, per the kernel facts]
SYSINFO = {"serialno": "TWIN-0001", "swversion": "6.08.00.00", "robottype": "IRB 120-3/0.6", "ctrlid": "twin",
           "lanip": "VC", "ctrllang": "en", "systemname": "twin"}


class ExitCycle(Exception):
    """ExitCycle: the cycle ends here and the next one starts at main (unless the cycle is 'once')."""


@builtin("GetTaskName", "func", [P("TaskNo", "num", "var", optional=True), P("MecTaskNo", "num", "var", optional=True)],
         "string")
def _get_task_name(task, a):
    names = task.shared.task_order
    if "taskno" in a:
        a["taskno"].set(float(next((i + 1 for i, n in enumerate(names) if n.upper() == task.name.upper()), 1)))
    if "mectaskno" in a:
        a["mectaskno"].set(1.0 if task.is_motion else 0.0)
    return task.name


@builtin("TaskRunMec", "func", [], "bool")
def _task_run_mec(task, a):
    return task.is_motion


builtin("TaskRunRob", "func", [], "bool")(lambda task, a: task.is_motion)


def _task_list(value) -> list[str]:
    vals = value.values if isinstance(value, V.Arr) else value
    return [v.values[0] if isinstance(v, V.Rec) else str(v) for v in vals]


@builtin("WaitSyncTask", "proc", [P("InPos", "switch", optional=True, switch=True), P("SyncID", "syncident", "var"),
                                  P("TaskList", "anytype"), P("TimeOut", "num", optional=True)], waits=True)
def _wait_sync_task(task, a):
    """Every task of the list waits here until all of them have come to the same sync point [doc]."""
    names = _task_list(a["tasklist"])
    for n in names:
        task.shared.task(n)  # ERR_TASKNAME
    if task.name.upper() not in (n.upper() for n in names):
        raise RapidError("ERR_TASKNAME", f"WaitSyncTask: task {task.name} is not in its own task list {names}")
    ident = a["syncid"].cell.name.lower()
    meet = task.shared.__dict__.setdefault("sync_points", {})
    key = (ident, tuple(sorted(n.upper() for n in names)))
    arrived = meet.setdefault(key, {})
    generation = arrived.get("_gen", 0)
    arrived[task.name.upper()] = generation
    start = task.c.now
    timeout = a.get("timeout")
    while True:
        if arrived.get("_gen", 0) != generation:
            return  # all came: a later arrival moved the generation on
        if all(arrived.get(n.upper()) == generation for n in names):
            arrived["_gen"] = generation + 1
            return
        if timeout is not None and task.c.now - start >= timeout:
            arrived.pop(task.name.upper(), None)
            raise RapidError("ERR_WAITSYNCTASK", f"WaitSyncTask: not every task of {names} came within "
                             f"{V.format_num(timeout)} s")
        yield Wait(task.c.now + POLL_S)


@builtin("ExitCycle", "proc", [])
def _exit_cycle(task, a):
    raise ExitCycle()


@builtin("BookErrNo", "proc", [P("ErrorName", "errnum", "var")])
def _book_err_no(task, a):
    a["errorname"].set(task.shared.book_errno())


@builtin("ErrRaise", "proc", [P("W", "switch", optional=True, switch=True), P("ErrorName", "string"),
                              P("ErrorNo", "errnum"), P("Message", "string"), P("Arg1", "anytype", optional=True),
                              P("Arg2", "anytype", optional=True), P("Arg3", "anytype", optional=True),
                              P("Arg4", "anytype", optional=True), P("Arg5", "anytype", optional=True)])
def _err_raise(task, a):
    """An error of the program's own, raised as RAISE would and logged [doc]."""
    from controller.irc5.events import EventCode
    from controller.rapid.lang.errors import ERR_BY_NUMBER

    task.c.events.add(task.c.now, EventCode.USER_WARNING if "w" in a else EventCode.USER_ERROR, a["errorname"],
                      a["message"], "warning" if "w" in a else "error", args=(a["errorname"], a["message"]))
    n = a["errorno"]
    err = RapidError(ERR_BY_NUMBER.get(int(n), a["errorname"]), a["message"])
    err.errno = n
    raise err


@builtin("SkipWarn", "proc", [])
def _skip_warn(task, a):
    """The error being handled leaves no warning in the event log [doc]: the twin logs handled errors nowhere."""


@builtin("GetSysInfo", "func", [P(k, "switch", optional=True, switch=True) for k in
                                ("SerialNo", "SWVersion", "RobotType", "CtrlId", "LanIp", "CtrlLang", "SystemName")],
         "string")
def _get_sys_info(task, a):
    keys = [k for k in SYSINFO if k in a]
    if len(keys) != 1:
        raise RapidError("ERR_ARGVALUE", "GetSysInfo takes one of \\SerialNo, \\SWVersion, \\RobotType, \\CtrlId, "
                         "\\LanIp, \\CtrlLang, \\SystemName")
    return SYSINFO[keys[0]]


@builtin("RobOS", "func", [], "bool")
def _rob_os(task, a):
    """Whether the program runs on a real controller's RobotWare [doc: FALSE on a virtual controller]: the twin is
    a virtual controller (GetSysInfo \\LanIp answers "VC"), so FALSE [assumed]."""
    return False


@builtin("Dim", "func", [P("ArrPar", "anytype"), P("DimNo", "num")], "num")
def _dim(task, a):
    v = a["arrpar"]
    n = a["dimno"]
    for _ in range(int(n) - 1):
        if not isinstance(v, V.Arr) or not v.values:
            raise RapidError("ERR_NOTARR", f"Dim: the array has fewer than {V.format_num(n)} dimensions")
        v = v.values[0] if isinstance(v.values[0], V.Arr) else V.Arr(v.type, v.values[0]) \
            if isinstance(v.values[0], list) else None
    if not isinstance(v, V.Arr) or n < 1 or n != int(n):
        raise RapidError("ERR_NOTARR", "Dim: the argument is not an array of that many dimensions")
    return float(len(v.values))


@builtin("TestAndSet", "func", [P("Object", "bool", "inout")], "bool")
def _test_and_set(task, a):
    """TRUE and the object set when it was FALSE (a task switch never comes between the two) [doc]."""
    ref = a["object"]
    if ref.get():
        return False
    ref.set(True)
    return True


@builtin("WaitTestAndSet", "proc", [P("Object", "bool", "inout")], waits=True)
def _wait_test_and_set(task, a):
    ref = a["object"]
    while ref.get():
        yield Wait(task.c.now + POLL_S)
    ref.set(True)
