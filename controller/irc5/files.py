"""Controller room: RAPID's file instructions on the controller's disk (IsFile, RemoveFile, CopyFile, Open, ReadStr)."""

from __future__ import annotations

#: RAPID's ReadStr returns at most this many characters per call.
READSTR_MAX = 80


EOF = "EOF"


class IODev:
    """An open file: a bounded prefix of its bytes as ISO-8859-1 text (RAPID's strings) and a read position."""

    def __init__(self, text: str, size: int):
        self.text = text
        self.size = size  # the file's size in bytes (the text holds at most MAX_FRAME_BYTES of them)
        self.pos = 0
