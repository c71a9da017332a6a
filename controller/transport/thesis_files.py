"""Controller room: the thesis's files as a transport — semaphoreA/semaphoreB and the buffer in one folder, the
producer's end `controller.transport.files.Producer`, the program's `controller.irc5.files.RapidFileSource`
(the one transport that carries the robot's position back: ``Feedback.txt`` beside the buffer)."""

from __future__ import annotations

from pathlib import Path

from controller.irc5.files import RapidFileSource
from controller.transport.base import Transport, WallOptions
from controller.transport.files import LinkNames, Producer, WallClock
from controller.transport.safedir import LinkError, SafeDir


class FilesTransport(Transport):
    name = "files"
    help = "the thesis's semaphores and buffer in a folder (program thesis; thesis-pose for the pose target)"
    feedback = True
    watched = True

    def simulated(self, directory, names, feedback, producer_poll_s, consumer_poll_s, digits):
        sink = Producer(directory, names=names, poll_s=producer_poll_s, timeout_s=None, feedback=feedback,
                        digits=digits)
        return sink, RapidFileSource(directory, names, poll_s=consumer_poll_s, feedback=feedback)

    def check_producer(self, o: WallOptions) -> None:
        super().check_producer(o)
        if o.directory is None:
            raise LinkError("the files' transport needs --dir (the handshake directory)")
        SafeDir(Path(o.directory)).close()  # the directory and the buffer's name, before any work
        LinkNames(buffer=o.buffer)

    def producer_sink(self, o: WallOptions, early):
        feedback = o.feedback or ("Feedback.txt" if o.absolute else None)
        sink = Producer(Path(o.directory), names=LinkNames(buffer=o.buffer), clock=WallClock(), poll_s=o.poll_s,
                        timeout_s=o.timeout_s, feedback=feedback, digits=o.digits)
        return sink, f"{o.directory}; waiting for {sink.names.semaphore_b} from the consumer", feedback

    def consumer_link(self, o: WallOptions):
        return RapidFileSource(o.directory, LinkNames(buffer=o.buffer), poll_s=o.poll_s, feedback=o.feedback)


FILES = FilesTransport()
