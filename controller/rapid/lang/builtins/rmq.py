"""Controller room (RAPID language): the RAPID Message Queue — ``RMQFindSlot``, ``RMQSendMessage``,
``RMQSendWait``, ``RMQReadWait``, ``RMQGetMessage``, ``RMQGetMsgHeader``, ``RMQGetMsgData``,
``IRMQMessage``, ``RMQEmptyQueue``, ``RMQGetSlotName``.

Semantics [doc: the kernel facts, section 4; RAPID reference, RMQ instructions]: a task whose -RmqType is not
"None" has a queue named "RMQ_" + its name; a message is a copy of a RAPID value with a header (its data type
and dimensions); ``IRMQMessage x, i`` raises interrupt i for each message of x's type and dimensions that
comes, and the trap takes it with ``RMQGetMessage`` (ERR_RMQ_NOMSG when there is none); a full queue is
ERR_RMQ_FULL at the sender; a value of another type or shape is ERR_RMQ_VALUE / ERR_RMQ_DIM at
``RMQGetMsgData``; ``RMQReadWait`` and ``RMQSendWait`` time out (\\TimeOut, 60 s by default [assumed]) with
ERR_RMQ_TIMEOUT. The size of a message is its value written as RAPID text [assumed: the controller's
encoding is not documented]; more than the queue's RmqMaxMsgSize is ERR_RMQ_MSGSIZE.
"""

from __future__ import annotations

from controller.irc5.controller import RapidError, Wait
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.interrupts import post
from controller.rapid.lang.builtins.registry import ChapterState, P, builtin
from controller.rapid.lang.shared import RmqMessage

POLL_S = 0.004
DEFAULT_TIMEOUT_S = 60.0


def shape(value) -> tuple[str, tuple]:
    """A value's RMQ data type and dimensions."""
    dims = []
    v = value
    while isinstance(v, (V.Arr, list)):
        vals = v.values if isinstance(v, V.Arr) else v
        dims.append(len(vals))
        t = v.type if isinstance(v, V.Arr) else None
        v = vals[0] if vals else None
        if t is not None and not isinstance(v, (V.Arr, list)):
            return t, tuple(dims)
    if isinstance(v, bool):
        return "bool", tuple(dims)
    if isinstance(v, float):
        return "num", tuple(dims)
    if isinstance(v, str):
        return "string", tuple(dims)
    if isinstance(v, V.Rec):
        return v.type, tuple(dims)
    raise RapidError("ERR_RMQ_VALUE", f"a {type(v).__name__} cannot be sent in a message")


def _slot_name(task, slot: float) -> str:
    return task.shared.queue_by_slot(slot).name


@builtin("RMQFindSlot", "proc", [P("Slot", "rmqslot", "var"), P("Name", "string")])
def _find_slot(task, a):
    q = task.shared.queues.get(a["name"].upper())
    if q is None:
        names = ", ".join(x.name for x in task.shared.queues.values()) or "none (no task has -RmqType)"
        raise RapidError("ERR_RMQ_NAME", f"no message queue {a['name']!r}: the controller has {names}")
    a["slot"].set(q.slot)


@builtin("RMQGetSlotName", "func", [P("Slot", "rmqslot")], "string")
def _get_slot_name(task, a):
    return _slot_name(task, a["slot"])


def send(task, slot: float, value, userdef: float = -1.0) -> RmqMessage:
    q = task.shared.queue_by_slot(slot)
    datatype, dims = shape(value)
    nbytes = len(V.format_value(value))
    if nbytes > q.max_bytes:
        raise RapidError("ERR_RMQ_MSGSIZE", f"the message is {nbytes} bytes; {q.name} takes at most {q.max_bytes}")
    if len(q.messages) >= q.max_messages:
        raise RapidError("ERR_RMQ_FULL", f"{q.name} holds {q.max_messages} messages already")
    own = task.shared.queue_of(task.name)
    msg = RmqMessage(datatype, dims, V.copy_value(value), own.slot if own is not None else 0.0, userdef, nbytes)
    q.messages.append(msg)
    receiver = task.shared.tasks.get(q.task.upper())
    if receiver is not None:
        n = receiver.state(RmqState).subs.get(msg.key)
        if n is not None:
            post(receiver, n)
    return msg


@builtin("RMQSendMessage", "proc", [P("Slot", "rmqslot", "var"), P("SendData", "anytype"),
                                    P("UserDef", "num", optional=True)])
def _send_message(task, a):
    send(task, a["slot"].get(), a["senddata"], a.get("userdef", -1.0))


def _take(task, q, key=None):
    for i, m in enumerate(q.messages):
        if key is None or m.key == key:
            del q.messages[i]
            return m
    return None


def _wait_message(task, key, timeout: float, what: str):
    q = task.shared.queue_of(task.name)
    if q is None:
        raise RapidError("ERR_RMQ_INVALID", f"{what}: task {task.name} has no message queue (-RmqType \"None\")")
    start = task.c.now
    while True:
        m = _take(task, q, key)
        if m is not None:
            return m
        if task.c.now - start >= timeout:
            raise RapidError("ERR_RMQ_TIMEOUT", f"{what}: no message within {V.format_num(timeout)} s")
        yield Wait(min(task.c.now + POLL_S, start + timeout))


@builtin("RMQSendWait", "proc", [P("Slot", "rmqslot", "var"), P("SendData", "anytype"),
                                 P("UserDef", "num", optional=True), P("Message", "rmqmessage", "var"),
                                 P("ReceiveDataType", "anytype"), P("TimeOut", "num", optional=True)], waits=True)
def _send_wait(task, a):
    send(task, a["slot"].get(), a["senddata"], a.get("userdef", -1.0))
    key = shape(a["receivedatatype"])
    m = yield from _wait_message(task, key, a.get("timeout", DEFAULT_TIMEOUT_S), "RMQSendWait")
    a["message"].set(V.ObjectValue("rmqmessage", m))


@builtin("RMQReadWait", "proc", [P("Message", "rmqmessage", "var"), P("TimeOut", "num", optional=True)], waits=True)
def _read_wait(task, a):
    m = yield from _wait_message(task, None, a.get("timeout", DEFAULT_TIMEOUT_S), "RMQReadWait")
    a["message"].set(V.ObjectValue("rmqmessage", m))


class RmqState(ChapterState):
    """A task's message subscriptions (IRMQMessage: (datatype, dims) -> intno) and the message its trap took."""

    def __init__(self):
        self.subs: dict[tuple, float] = {}
        self.current = None

    def forget(self, intno: float) -> None:
        for k in [k for k, v in self.subs.items() if v == intno]:
            del self.subs[k]

    def trap_starts(self) -> None:
        self.current = None


@builtin("RMQGetMessage", "proc", [P("Message", "rmqmessage", "var")])
def _get_message(task, a):
    """In a trap of IRMQMessage: the message that raised it (the first in the queue)."""
    if not task.in_trap:
        raise RapidError("ERR_RMQ_INVALID", "RMQGetMessage is used in the TRAP of an IRMQMessage")
    q = task.shared.queue_of(task.name)
    m = _take(task, q) if q is not None else None
    if m is None:
        raise RapidError("ERR_RMQ_NOMSG", "RMQGetMessage: the queue is empty")
    task.state(RmqState).current = m
    a["message"].set(V.ObjectValue("rmqmessage", m))


def _msg(a) -> RmqMessage:
    v = a["message"].get()
    if not isinstance(v.obj, RmqMessage):
        raise RapidError("ERR_RMQ_INVMSG", "the rmqmessage holds no message (RMQGetMessage or RMQReadWait first)")
    return v.obj


@builtin("RMQGetMsgHeader", "proc", [P("Message", "rmqmessage", "var"), P("Header", "rmqheader", "var", optional=True),
                                     P("SenderId", "rmqslot", "var", optional=True),
                                     P("UserDef", "num", "var", optional=True)])
def _get_header(task, a):
    m = _msg(a)
    if "header" in a:
        dims = list(m.dims) + [0] * (5 - len(m.dims))
        a["header"].set(V.Rec("rmqheader", [m.datatype, float(len(m.dims))] + [float(d) for d in dims[:5]]))
    if "senderid" in a:
        a["senderid"].set(m.sender)
    if "userdef" in a:
        a["userdef"].set(m.userdef)


@builtin("RMQGetMsgData", "proc", [P("Message", "rmqmessage", "var"), P("Data", "anytype", "var")])
def _get_data(task, a):
    m = _msg(a)
    ref = a["data"]
    datatype, dims = shape(ref.get())
    if datatype != m.datatype:
        raise RapidError("ERR_RMQ_VALUE", f"the message holds a {m.datatype}; the variable is a {datatype}")
    if dims != m.dims:
        raise RapidError("ERR_RMQ_DIM", f"the message's dimensions are {list(m.dims)}; the variable's {list(dims)}")
    ref.set(V.copy_value(m.data) if not isinstance(m.data, list) else V.copy_value(m.data))


@builtin("RMQEmptyQueue", "proc", [])
def _empty(task, a):
    q = task.shared.queue_of(task.name)
    if q is not None:
        q.messages.clear()


@builtin("IRMQMessage", "proc", [P("InterruptDataType", "anytype", "var"), P("Interrupt", "intnum")])
def _irmq(task, a):
    from controller.rapid.lang.builtins.interrupts import _intno

    n = _intno(task, a)
    key = shape(a["interruptdatatype"].get())
    if task.shared.queue_of(task.name) is None:
        raise RapidError("ERR_RMQ_INVALID", f"IRMQMessage: task {task.name} has no message queue (-RmqType \"None\")")
    task.state(RmqState).subs[key] = n
    q = task.shared.queue_of(task.name)
    for m in q.messages:  # messages already waiting raise it too [doc: a message to a stopped task raises on start]
        if m.key == key:
            post(task, n)
