"""Controller room (RAPID language): what the tasks of one controller share — the I/O signals, the tasks by
name, interrupt numbers, the RAPID Message Queues, the persistent data (PERS) and the booked error numbers.

A single program (``twin rapid run file.mod``) has one of these with one task and no signals; a system
(``--system DIR``, `controller.irc5.system`) has one for all its tasks.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from controller.irc5.controller import RapidError
from controller.irc5.io import IOSystem

#: messages a task's queue holds [assumed: RmqMaxNoOfMsg's default is not in the files we have]
RMQ_MAX_MESSAGES = 5
#: bytes a message holds (RmqMaxMsgSize) [doc: the PC SDK's IPC_MAXMSGSIZE is 444]
RMQ_MAX_MSG_BYTES = 444
#: interrupts per task [doc: 100 per task in newer manuals]
INTERRUPTS_PER_TASK = 100


@dataclass
class RmqMessage:
    datatype: str  # RAPID type name, lower case
    dims: tuple  # () for a scalar, (n,) or (n, m) for arrays
    data: object  # the value, copied
    sender: float  # the sender's slot (0: a client outside the controller)
    userdef: float = -1.0
    nbytes: int = 0

    @property
    def key(self) -> tuple:
        return (self.datatype, self.dims)


@dataclass
class RmqQueue:
    name: str  # "RMQ_" + task name [code: abb_motion_program_exec, PC SDK clients]
    task: str
    slot: float
    max_messages: int = RMQ_MAX_MESSAGES
    max_bytes: int = RMQ_MAX_MSG_BYTES
    messages: deque = field(default_factory=deque)


class Shared:
    def __init__(self, io: IOSystem | None = None):
        self.io = io or IOSystem()
        self.tasks: dict = {}  # name (upper case) -> Task
        self.task_order: list[str] = []
        self.motion_task: str | None = None
        self.pers: dict = {}  # key -> Cell: PERS data shared by name between tasks
        self.queues: dict[str, RmqQueue] = {}  # name (upper case) -> queue
        self._next_intno = 1
        self.booked_errnos = 90  # BookErrNo books 90, 89, ... [assumed order; the range 1-90 is documented]

    # ------------------------------------------------------------------ tasks
    def add_task(self, name: str, task, motion: bool = False, rmq: bool = False) -> None:
        self.tasks[name.upper()] = task
        self.task_order.append(name)
        if motion and self.motion_task is None:
            self.motion_task = name
        if rmq:
            slot = float(len(self.queues) + 1)
            self.queues[f"RMQ_{name}".upper()] = RmqQueue(f"RMQ_{name}", name, slot)

    def task(self, name: str):
        t = self.tasks.get(name.upper())
        if t is None:
            raise RapidError("ERR_TASKNAME", f"no task {name!r}: the controller has {', '.join(self.task_order)}")
        return t

    # ------------------------------------------------------------------ interrupts
    def new_intno(self) -> float:
        n = float(self._next_intno)
        self._next_intno += 1
        return n

    # ------------------------------------------------------------------ message queues
    def queue_by_slot(self, slot: float) -> RmqQueue:
        for q in self.queues.values():
            if q.slot == slot:
                return q
        raise RapidError("ERR_RMQ_INVALID", f"rmqslot {slot:g} is not a queue (RMQFindSlot it first)")

    def queue_of(self, task_name: str) -> RmqQueue | None:
        return self.queues.get(f"RMQ_{task_name}".upper())

    def book_errno(self) -> float:
        if self.booked_errnos < 1:
            raise RapidError("ERR_ERRNO_BOOKED", "BookErrNo: the 90 user error numbers are all booked")
        n = float(self.booked_errnos)
        self.booked_errnos -= 1
        return n
