"""Controller room (RAPID language): interrupts — ``CONNECT``, ``IDelete``, ``ISleep``/``IWatch``,
``IDisable``/``IEnable``, ``ITimer``, ``ISignalDI/DO/AI/AO/GI/GO``, ``IError``, ``GetTrapData``,
``ReadErrData``, and the triggers on the path (``TriggInt``, ``TriggIO``, ``TriggEquip``; the moves
``TriggL``/``TriggJ``/``TriggC`` are in `controller.rapid.lang.builtins.motion`).

Semantics [doc: RAPID overview, "Interrupts"; kernel facts section 3]: ``CONNECT i WITH t`` gives the intnum
variable a new interrupt number bound to TRAP t (ERR_ALRDYCNT when the variable is connected already, at most
100 per task: ERR_INOMAX); an interrupt raised while the task's interrupts are disabled (IDisable, or a
trap running) is queued and its trap runs when they are enabled, in the order raised; one raised while it
sleeps (ISleep) is dropped; IDelete forgets it (raised and not yet served ones too). A trap runs between two
instructions of its task, or during a wait or a move. An interrupt number never connected is ERR_UNKINO.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

import numpy as np

from controller.irc5.controller import RapidError
from controller.irc5.events import EventCode
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import PREDEFINED, ChapterState, P, builtin
from controller.rapid.lang.shared import INTERRUPTS_PER_TASK

#: interrupts waiting for their traps in one task, at most: more are lost and named [assumed: the manuals name
#: no number; a queue without a bound grows for ever while IDisable holds it]
MAX_PENDING = 1000

#: errdomain [doc: the event log's domains]; COMMON_ERR is every domain
ERR_DOMAINS = {"common_err": 0.0, "op_state": 1.0, "system_err": 2.0, "hardware_err": 3.0, "program_err": 4.0,
               "motion_err": 5.0, "operator_err": 6.0, "io_com_err": 7.0, "user_def_err": 8.0,
               "optional_prod_err": 9.0, "internal_err": 10.0, "process_err": 11.0, "cfg_err": 12.0}
#: errtype [doc]: TYPE_ALL any; state changes, warnings, errors
ERR_TYPES = {"type_all": 0.0, "type_state": 1.0, "type_warn": 2.0, "type_err": 3.0}
ERR_LINE = 50
SEVERITY_TYPE = {"info": 1.0, "warning": 2.0, "error": 3.0}
EDGE = 2.0  # ISignalDI's TriggValue: any change [doc: 0, 1 or EDGE]
AIO_TRIGG = {"aio_above_high": 1.0, "aio_below_high": 2.0, "aio_above_low": 3.0, "aio_below_low": 4.0,
             "aio_between": 5.0, "aio_outside": 6.0, "aio_always": 7.0}

PREDEFINED.update({k: ("errdomain", v) for k, v in ERR_DOMAINS.items()})
PREDEFINED.update({k: ("errtype", v) for k, v in ERR_TYPES.items()})
PREDEFINED.update({k: ("aiotrigg", v) for k, v in AIO_TRIGG.items()})
PREDEFINED["edge"] = ("dionum", EDGE)


@dataclass
class ErrInfo:
    """What a trap of IError reads (GetTrapData, ReadErrData)."""

    domain: float
    number: float
    type: float
    title: str = ""
    strs: tuple = ()


# ---------------------------------------------------------------------- the task's side
def connect(task, ref, trap_name: str) -> None:
    """``CONNECT ref WITH trap``."""
    cur = ref.get()
    if cur in task.irq.traps:
        raise RapidError("ERR_ALRDYCNT", f"the interrupt variable is connected already (to {task.irq.traps[cur]}): "
                         "IDelete it first")
    key = trap_name.lower()
    r = task.routines.get(key)
    if r is None or r[0].kind != "trap":
        raise RapidError("ERR_REFUNKTRP", f"CONNECT ... WITH {trap_name}: the task has no TRAP {trap_name}")
    if len(task.irq.traps) >= INTERRUPTS_PER_TASK:
        raise RapidError("ERR_INOMAX", f"more than {INTERRUPTS_PER_TASK} interrupts in task {task.name}")
    n = task.shared.new_intno()
    task.irq.traps[n] = key
    ref.set(n)


def post(task, intno: float, data=None) -> None:
    """Raise interrupt ``intno`` of ``task``: queued for its trap, unless it sleeps or is unknown."""
    if intno not in task.irq.traps or intno in task.irq.asleep:
        return
    if len(task.pending) >= MAX_PENDING:  # disabled, or its traps slower than the signals: the queue is bounded
        task.irq.lost += 1
        if task.irq.lost in (1, 10, 100, 1000, 10000):
            task.c.events.add(task.c.now, EventCode.EXECUTION_ERROR, "Interrupt queue full",
                              f"task {task.name}: {MAX_PENDING} interrupts wait for their traps; {task.irq.lost} "
                              "lost so far [assumed bound]", "warning")
        return
    task.pending.append((intno, data))


#: a task timer's number that is no interrupt: the World Zones' look at the TCP (`poll_world_zones`)
WORLD_ZONE_POLL = -2.0


#: a task timer's number that is no interrupt: IPers's look at its persistents (`poll_pers`)
PERS_POLL = -3.0
#: how often IPers looks at its persistents [assumed: a controller raises the interrupt on the write itself; a
#: value changed and changed back within this time raises none]
PERS_POLL_S = 0.004


class PersWatch(ChapterState):
    """IPers's persistents of a task: intno -> [the persistent's place, its value when last looked at]."""

    def __init__(self):
        self.subs: dict = {}

    def forget(self, intno: float) -> None:
        self.subs.pop(intno, None)


def poll_pers(task) -> None:
    for intno, sub in list(task.state(PersWatch).subs.items()):
        place, last = sub
        now = place.get()
        if not _same(now, last):
            sub[1] = V.copy_value(now)
            post(task, intno)


def _same(a, b) -> bool:
    from controller.rapid.lang.evaluate import equal

    try:
        return equal(a, b)
    except RapidError:
        return False


@builtin("IPers", "proc", [P("Name", "anytype", "inout"), P("Interrupt", "intnum")])
def _ipers(task, a):
    """An interrupt each time the persistent Name changes [doc], from any task (the twin looks every
    `PERS_POLL_S` of the controller's time)."""
    place, n = a["name"], _intno(task, a)
    if place.cell.storage not in ("pers", "task pers"):
        raise RapidError("ERR_ARGVALUE", f"IPers: {place.cell.name} is a {place.cell.storage.upper()}; IPers watches a "
                         "PERS")
    task.state(PersWatch).subs[n] = [place, V.copy_value(place.get())]
    if not any(tm[1] == PERS_POLL for tm in task.timers):
        task.timers.append([task.c.now + PERS_POLL_S, PERS_POLL, PERS_POLL_S])


def poll_world_zones(task, now: float) -> None:
    c = task.c
    c.world_zones.poll(c.tcp_mm(c.planner.sample(now)[0]), lambda name, v: task.shared.io.set(name, v, by="system"))


def fire_timers(task, now: float) -> None:
    """Raise the timed interrupts that are due (ITimer, triggers on the path)."""
    if not task.timers:
        return
    fire_outputs(task, now)
    keep = []
    for tm in sorted(task.timers, key=lambda x: x[0]):
        t, intno, period = tm[0], tm[1], tm[2]
        if t <= now:
            if intno == WORLD_ZONE_POLL:  # World Zones' outputs follow the TCP (controller.irc5.worldzones)
                poll_world_zones(task, now)
            elif intno == PERS_POLL:
                poll_pers(task)
            else:
                post(task, intno)
            if period:
                tm[0] = t + period * max(1.0, np.floor((now - t) / period) + 1.0)
                keep.append(tm)
        else:
            keep.append(tm)
    task.timers[:] = keep


def _intno(task, a, key="interrupt") -> float:
    n = a[key]
    if n not in task.irq.traps:
        raise RapidError("ERR_UNKINO", f"interrupt number {V.format_num(n)} is not connected (CONNECT it first)")
    return n


def _forget(task, n: float) -> None:
    task.irq.traps.pop(n, None)
    task.pending[:] = [p for p in task.pending if p[0] != n]
    task.timers[:] = [t for t in task.timers if t[1] != n]
    task.irq.error_subs.pop(n, None)
    for off in task.irq.signal_subs.pop(n, []):
        off()
    for st in task.chapter_states.values():
        st.forget(n)
    task.irq.asleep.discard(n)


# ---------------------------------------------------------------------- instructions
@builtin("IDelete", "proc", [P("Interrupt", "intnum")])
def _idelete(task, a):
    """Forget an interrupt; one not connected is ignored [assumed: abb_motion_program_exec deletes its
    interrupt before each CONNECT, on a fresh variable too]."""
    _forget(task, a["interrupt"])


@builtin("ISleep", "proc", [P("Interrupt", "intnum")])
def _isleep(task, a):
    task.irq.asleep.add(_intno(task, a))


@builtin("IWatch", "proc", [P("Interrupt", "intnum")])
def _iwatch(task, a):
    task.irq.asleep.discard(_intno(task, a))


@builtin("IDisable", "proc", [])
def _idisable(task, a):
    task.int_enabled = False


@builtin("IEnable", "proc", [])
def _ienable(task, a):
    task.int_enabled = True


@builtin("ITimer", "proc", [P("Single", "switch", optional=True, switch=True),
                            P("SingleSafe", "switch", optional=True, switch=True), P("Time", "num"),
                            P("Interrupt", "intnum")])
def _itimer(task, a):
    n = _intno(task, a)
    t = a["time"]
    if not t > 0:
        raise RapidError("ERR_ARGVALUE", f"ITimer's Time must be > 0 s, got {V.format_num(t)}")
    task.timers[:] = [x for x in task.timers if x[1] != n]
    single = "single" in a or "singlesafe" in a
    task.timers.append([task.c.now + t, n, None if single else t])


def _isignal(kind: str):
    def impl(task, a):
        n = _intno(task, a)
        sig = a["signal"]
        single = "single" in a or "singlesafe" in a
        subs = task.irq.signal_subs
        if kind in ("di", "do", "gi", "go"):
            want = a["triggvalue"] if kind in ("di", "do") else None

            def on_change(s, old, new, n=n, want=want):
                if want is None or want == EDGE or new == want:
                    post(task, n)
                    if single:
                        _unsubscribe(task, n)
        else:
            hi, lo = a["highvalue"], a["lowvalue"]
            cond = a["triggcond"]

            def on_change(s, old, new, n=n, hi=hi, lo=lo, cond=cond):
                tests = {1.0: new > hi, 2.0: new < hi, 3.0: new > lo, 4.0: new < lo, 5.0: lo <= new <= hi,
                         6.0: new < lo or new > hi, 7.0: True}
                if tests.get(cond, False):
                    post(task, n)
                    if single:
                        _unsubscribe(task, n)
        _unsubscribe(task, n)
        subs.setdefault(n, []).append(task.shared.io.listen(sig.name, on_change))
    return impl


def _unsubscribe(task, n):
    for off in task.irq.signal_subs.pop(n, []):
        off()


_SINGLE = [P("Single", "switch", optional=True, switch=True), P("SingleSafe", "switch", optional=True, switch=True)]
for _k in ("di", "do"):
    builtin(f"ISignal{_k.upper()}", "proc", [*_SINGLE, P("Signal", f"signal{_k}"), P("TriggValue", "num"),
                                             P("Interrupt", "intnum")])(_isignal(_k))
for _k in ("gi", "go"):
    builtin(f"ISignal{_k.upper()}", "proc", [*_SINGLE, P("Signal", f"signal{_k}"), P("Interrupt", "intnum")])(_isignal(_k))
for _k in ("ai", "ao"):
    builtin(f"ISignal{_k.upper()}", "proc", [*_SINGLE, P("Signal", f"signal{_k}"), P("Condition", "aiotrigg"),
                                             P("HighValue", "num"), P("LowValue", "num"), P("DeltaValue", "num"),
                                             P("DPos", "switch", optional=True, switch=True),
                                             P("DNeg", "switch", optional=True, switch=True),
                                             P("Interrupt", "intnum")])(
        lambda task, a, f=_isignal(_k): f(task, {**a, "triggcond": a["condition"]}))


@builtin("IError", "proc", [P("ErrorDomain", "errdomain"), P("ErrorId", "num", optional=True),
                            P("ErrorType", "errtype"), P("Interrupt", "intnum")])
def _ierror(task, a):
    """An interrupt for each event of the domain and type the controller logs (an error that stops a task, an
    ErrWrite) [doc: IError]."""
    n = _intno(task, a)
    task.irq.error_subs[n] = (a["errordomain"], a["errortype"], a.get("errorid"))


def on_event(shared, ev) -> None:
    """The controller logged ``ev``: raise the IError interrupts that want it."""
    domain, number = float(ev.code // 10000), float(ev.code % 10000)
    etype = SEVERITY_TYPE.get(ev.severity, 1.0)
    # the description's lines, as ReadErrData's \\Str1..\\Str5 give them: at most ERR_LINE characters each
    # [assumed: the controller's lines are short; a module joins them with its own text into 80 characters]
    lines = tuple(textwrap.wrap(ev.description, ERR_LINE)[:5])
    for task in list(shared.tasks.values()):
        for n, (d, t, eid) in list(task.irq.error_subs.items()):
            if (d == 0.0 or d == domain) and (t == 0.0 or t == etype) and (eid is None or eid == number):
                post(task, n, ErrInfo(domain, number, etype, ev.title[:ERR_LINE], lines))


@builtin("GetTrapData", "proc", [P("TrapEvent", "trapdata", "var")])
def _get_trap_data(task, a):
    if not task.in_trap:
        raise RapidError("ERR_ARGVALUE", "GetTrapData is used in a TRAP routine")
    a["trapevent"].set(V.ObjectValue("trapdata", task.irq.trap_data))


@builtin("ReadErrData", "proc", [P("TrapEvent", "trapdata"), P("ErrorDomain", "errdomain", "var"),
                                 P("ErrorId", "num", "var"), P("ErrorType", "errtype", "var"),
                                 P("Title", "string", "var", optional=True), P("Str1", "string", "var", optional=True),
                                 P("Str2", "string", "var", optional=True), P("Str3", "string", "var", optional=True),
                                 P("Str4", "string", "var", optional=True), P("Str5", "string", "var", optional=True)])
def _read_err_data(task, a):
    info = a["trapevent"].obj if isinstance(a["trapevent"], V.ObjectValue) else None
    if not isinstance(info, ErrInfo):
        raise RapidError("ERR_ARGVALUE", "ReadErrData: the trapdata is not an error's (GetTrapData in an IError trap)")
    a["errordomain"].set(info.domain)
    a["errorid"].set(info.number)
    a["errortype"].set(info.type)
    if "title" in a:
        a["title"].set(info.title[:V.STRING_MAX])
    for i in range(1, 6):
        if f"str{i}" in a:
            a[f"str{i}"].set(str(info.strs[i - 1])[:V.STRING_MAX] if i <= len(info.strs) else "")


# ---------------------------------------------------------------------- triggers on the path
@dataclass
class Trigger:
    kind: str  # int, io, equip
    distance: float  # mm, or s with \Time
    start: bool = False
    time: bool = False
    intno: float = 0.0
    signal: object = None
    value: float = 0.0
    lag_s: float = 0.0


def _trigg(kind):
    def impl(task, a):
        d = a["distance"]
        if d < 0:
            raise RapidError("ERR_ARGVALUE", f"the trigger's Distance must be >= 0, got {V.format_num(d)}")
        t = Trigger(kind, d, "start" in a, "time" in a)
        if kind == "int":
            t.intno = _intno(task, a)
        else:
            sig = a.get("dop") or a.get("gop") or a.get("aop")
            if sig is None:
                raise RapidError("ERR_ARGVALUE", f"Trigg{'IO' if kind == 'io' else 'Equip'} needs \\DOp, \\GOp or \\AOp")
            t.signal, t.value = sig, a.get("setvalue", a.get("setdvalue", 0.0))
            t.lag_s = a.get("equiplag", 0.0) if kind == "equip" else a.get("dodelay", 0.0)
        a["triggdata"].set(V.ObjectValue("triggdata", t))
    return impl


_TR = [P("TriggData", "triggdata", "var"), P("Distance", "num"), P("Start", "switch", optional=True, switch=True),
       P("Time", "switch", optional=True, switch=True)]
_OUT = [P("DOp", "signaldo", optional=True), P("GOp", "signalgo", optional=True), P("AOp", "signalao", optional=True),
        P("ProcID", "num", optional=True)]
builtin("TriggInt", "proc", [*_TR, P("Interrupt", "intnum"), P("Inpos", "switch", optional=True, switch=True)])(_trigg("int"))
builtin("TriggIO", "proc", [*_TR, *_OUT, P("SetValue", "num"), P("DODelay", "num", optional=True)])(_trigg("io"))
builtin("TriggEquip", "proc", [*_TR, *_OUT, P("SetValue", "num"), P("EquipLag", "num", optional=True)])(_trigg("equip"))


def arm_triggers(task, triggers, seg) -> None:
    """The moment the TCP passes each trigger's point on the move just planned (``seg``): an interrupt or an
    output set then. The distance is along the TCP's path from the start (``\\Start``) or before the end
    point; ``\\Time`` is seconds before the end point [doc: TriggInt]."""
    if seg is None:
        return
    t0, t1 = seg.t0, seg.t_end
    ts = np.linspace(t0, t1, 65)
    pl = task.c.planner
    ps = np.array([pl.tcp(pl._eval(seg, t)[0]) for t in ts]) * 1000.0
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ps, axis=0), axis=1))])
    total = along[-1]
    for tr in triggers:
        if tr.time:
            at = max(t0, t1 - tr.distance)
        else:
            s = tr.distance if tr.start else max(0.0, total - tr.distance)
            at = float(np.interp(min(s, total), along, ts)) if total > 0 else t0
        at = max(at - tr.lag_s, task.c.now) if tr.kind == "equip" else at + (tr.lag_s if tr.kind == "io" else 0.0)
        if tr.kind == "int":
            task.timers.append([at, tr.intno, None])
        else:
            _schedule_output(task, at, tr.signal, tr.value)


def _schedule_output(task, at, sig, value) -> None:
    """An output set at time ``at`` by the path (TriggIO): a timer of the task's own that sets it."""
    outs = task.irq.timed_outputs
    outs.append((at, sig, value))
    task.timers.append([at, -1.0, None])  # wakes the task at ``at``; the set is done by fire_outputs


def fire_outputs(task, now: float) -> None:
    outs = task.irq.timed_outputs
    if not outs:
        return
    due = [o for o in outs if o[0] <= now]
    outs[:] = [o for o in outs if o[0] > now]
    for _, sig, value in due:
        task.shared.io.set(sig.name, value, by="system")
