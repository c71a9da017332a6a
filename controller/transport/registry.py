"""Controller room: the transports, one entry each — what every command and the closed loop read to know which
exist, what each carries and how its ends are made (`controller.transport.base.Transport`).

A new transport is a `Transport` subclass in a file of its own and its line here; nothing else names it
(``tests/test_transport_registry.py`` fails where a transport's name is spelled outside this module and the
transport's own)."""

from __future__ import annotations

from controller.transport.base import Transport
from controller.transport.egm import EGM
from controller.transport.sockets import SOCKET
from controller.transport.safedir import LinkError
from controller.transport.thesis_files import FILES

#: name -> transport, in the order --help lists them
TRANSPORTS: dict[str, Transport] = {t.name: t for t in (FILES, SOCKET, EGM)}
#: the thesis's
DEFAULT = FILES.name


def transport(name: str) -> Transport:
    """The transport called ``name``, or a `LinkError` naming the ones there are."""
    try:
        return TRANSPORTS[name]
    except (KeyError, TypeError):
        raise LinkError(f"unknown transport {name!r}: valid are {', '.join(TRANSPORTS)}") from None


def help_text() -> str:
    """One line per transport for an option's --help."""
    return "; ".join(f"{t.name}: {t.help}" for t in TRANSPORTS.values())
