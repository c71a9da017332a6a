"""Controller room (RAPID language, interpreter): what the task does for the station around it — the teach
pendant's output, the files and sockets it holds (bounded), and the transport's hooks (a frame read, a
semaphore seen, a socket's line, CRobT's report)."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.irc5.devices import WriteDev
from controller.irc5.files import RapidFiles

#: files and sockets a task may hold open at once [assumed: the manuals name no number the twin could find; a
#: module that opens one per cycle and never closes it gets ERR_FILEOPEN / ERR_SOCK_UNSPEC, not the host's limit]
MAX_OPEN = {"file": 64, "socket": 64}
#: the part of a socket frame kept before its line feed: a frame module takes lines of at most 80 characters
#: (SocketReceive \\Str), so a longer line is kept only this far (and dropped by the module as before)
SOCKET_PARTIAL_MAX = 1024


class Hooks:
    """The task's side of the station (a part of `controller.rapid.lang.interp.Task`)."""

    def tpwrite(self, s: str | None) -> None:
        if s is None:
            return
        if callable(self.out):
            self.out(s)
        else:
            self.out.append(s)
            if self.out is self.c.tp and self.c.tp_echo is not None:
                self.c.tp_echo(s)

    def close(self) -> None:
        """Close what the program left open (files it writes, sockets)."""
        for obj in self.open_objects:
            try:
                obj.close()
            except Exception:  # noqa: BLE001 - closing at the end: nothing to report
                pass
        self.open_objects.clear()

    def resolve(self, path: str):
        return self.mounts.resolve(path)

    def open_write(self, files: RapidFiles, name: str, append: bool, binary: bool = False):
        self.may_open("file")
        dev = WriteDev(files.open_write(name, append), binary, files)
        self.open_objects.append(dev)
        return dev

    def may_open(self, kind: str) -> None:
        """Refuse a file or a socket beyond the task's bound (`MAX_OPEN`): the RAPID error the module's handler
        takes, never the host's descriptors exhausted (which would starve RWS and the other tasks)."""
        n = sum(1 for o in self.open_objects if getattr(o, "open_kind", "file") == kind)
        if n >= MAX_OPEN[kind]:
            raise RapidError("ERR_FILEOPEN" if kind == "file" else "ERR_SOCK_UNSPEC",
                             f"the task has {n} {kind}s open, the most it may (close one first) [assumed bound]")

    def forget(self, obj) -> None:
        """A file or socket the program closed: no longer held by the task (its memory freed)."""
        for i, o in enumerate(self.open_objects):
            if o is obj:
                del self.open_objects[i]
                return

    def on_open(self, files, name, dev) -> None:
        link = self.link
        if link.names is not None and name == link.names.buffer:
            link.received.append(dev.text)
            dev.is_frame = True

    def on_close(self, dev) -> None:
        if getattr(dev, "is_frame", False):
            self.c.frame_read()

    def on_is_file(self, name: str, found: bool) -> None:
        link = self.link
        if found and link.names is not None and name == link.names.semaphore_a:
            self.c.stamp("semaphore seen")

    def link_expects(self, what: str) -> float:
        """How long (real s) a socket poll may block because the link knows data is on its way (a frame the
        producer sent under the simulated clock), else 0: the simulated run stays deterministic."""
        return self.link.expects(what)

    def on_socket_send(self, text: str) -> None:
        self.link.on_ack(text)

    def on_socket_receive(self, text: str | None) -> None:
        """What SocketReceive gave; a frame is counted at its line feed (TCP may split it). None: the connection
        closed, and a part of a frame it carried is dropped (the frame modules drop it too)."""
        if not self.link.socket_frames:
            return
        if text is None:
            self.socket_partial = ""
            return
        if "\n" not in text:  # linear in the bytes: only the new text is searched, and the part kept is bounded
            if len(self.socket_partial) < SOCKET_PARTIAL_MAX:
                self.socket_partial = (self.socket_partial + text)[:SOCKET_PARTIAL_MAX]
            return
        self.socket_partial += text
        while "\n" in self.socket_partial:
            frame, _, self.socket_partial = self.socket_partial.partition("\n")
            self.link.received.append(frame[:SOCKET_PARTIAL_MAX] + "\n")
            self.c.frame_read()  # counted, and stamped as the files' buffer read is
        self.socket_partial = self.socket_partial[:SOCKET_PARTIAL_MAX]

    def on_crobt(self, p) -> None:
        self.c.record_shortfall(self.last_target, p)
        self.link.report(self.c, p, self.c.counters["frames"])
