"""Controller room: transports between a producer and the controller — the thesis's files (room for socket, EGM)."""
