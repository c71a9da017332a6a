"""Controller room (RAPID language): rawbytes and binary I/O — ``PackRawBytes``, ``UnpackRawBytes``,
``CopyRawBytes``, ``ClearRawBytes``, ``RawBytesLen``, ``ReadRawBytes``, ``WriteRawBytes``, ``WriteBin``,
``ReadBin``, ``WriteStrBin``.

After the RAPID reference manual (Instructions, PackRawBytes/UnpackRawBytes): a rawbytes holds at most 1024
bytes and a valid length; StartIndex is 1-based; ``\\Network`` is big-endian, little-endian otherwise, and
matters for ``\\IntX`` (UINT, UDINT, ULINT, INT, DINT, LINT) and ``\\Float4``; ``\\Hex1`` packs a byte (0-255);
``\\ASCII`` a string (1-80 characters, no NUL added) or one byte. After a pack, the valid length is
StartIndex + the bytes packed - 1, or unchanged when the write lies inside it [doc]. Reading past the valid
length is ERR_OUTOFBND, and so is a pack beyond 1024 bytes or after a gap [assumed].
"""

from __future__ import annotations

import math
import struct

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import PREDEFINED, P, builtin, not_emulated

RAWBYTES_MAX = 1024
#: inttypes (\IntX:=...): name -> (bytes, signed) [doc: the eight integer types]; their values as RAPID
#: constants are the twin's [assumed]
INTTYPES = {"usint": (1, False), "uint": (2, False), "udint": (4, False), "ulint": (8, False),
            "sint": (1, True), "int": (2, True), "dint": (4, True), "lint": (8, True)}
INTTYPE_BY_NUM = {float(i + 1): name for i, name in enumerate(INTTYPES)}
INTTYPE_CONSTS = {name: float(i + 1) for i, name in enumerate(INTTYPES)}
PREDEFINED.update({name: ("inttypes", v) for name, v in INTTYPE_CONSTS.items()})
PREDEFINED["eof_bin"] = ("num", -1.0)  # ReadBin's value at the end of the file [doc]


class RawBytes:
    """The bytes of a rawbytes variable (its valid length is ``len(data)``)."""

    def __init__(self):
        self.data = bytearray()


def raw(ref) -> RawBytes:
    v = ref.get()
    if not isinstance(v, V.ObjectValue) or v.type != "rawbytes":
        raise RapidError("ERR_ARGVALUE", "a rawbytes variable was expected")
    if v.obj is None:
        v.obj = RawBytes()
    return v.obj


def _index(x: float, what: str) -> int:
    if x != int(x) or not 1 <= x <= RAWBYTES_MAX:
        raise RapidError("ERR_OUTOFBND", f"{what} {V.format_num(x)} is outside 1..{RAWBYTES_MAX}")
    return int(x)


def _one_format(a) -> str:
    kinds = [k for k in ("hex1", "intx", "float4", "ascii") if k in a]
    if len(kinds) != 1:
        raise RapidError("ERR_ARGVALUE", "give exactly one of \\Hex1, \\IntX, \\Float4, \\ASCII")
    return kinds[0]


def encode(value, kind: str, a, network: bool) -> bytes:
    """The bytes of ``value`` packed as ``kind`` (one of hex1, intx, float4, ascii)."""
    order = ">" if network else "<"
    if kind == "float4":
        if not isinstance(value, float) or isinstance(value, bool):
            raise RapidError("ERR_ARGVALUE", "\\Float4 packs a num")
        if math.isfinite(value) and abs(value) > 3.4028234663852886e38:
            raise RapidError("ERR_OVERFLOW", "the value does not fit a 4-byte float")
        return struct.pack(order + "f", value)
    if kind == "hex1":
        if not isinstance(value, float) or value != int(value) or not 0 <= value <= 255:
            raise RapidError("ERR_ARGVALUE", f"\\Hex1 packs a byte (0-255), got {V.format_value(value)}")
        return bytes([int(value)])
    if kind == "intx":
        name = INTTYPE_BY_NUM.get(a["intx"])
        if name is None:
            raise RapidError("ERR_ARGVALUE", "\\IntX is one of USINT, UINT, UDINT, ULINT, SINT, INT, DINT, LINT")
        n, signed = INTTYPES[name]
        if not isinstance(value, float) or value != int(value):
            raise RapidError("ERR_ARGVALUE", f"\\IntX:={name.upper()} packs a whole num, got {V.format_value(value)}")
        lo, hi = (-(1 << (8 * n - 1)), (1 << (8 * n - 1)) - 1) if signed else (0, (1 << (8 * n)) - 1)
        if not lo <= value <= hi:
            raise RapidError("ERR_ARGVALUE", f"{V.format_num(value)} is outside {name.upper()}'s {lo}..{hi}")
        return int(value).to_bytes(n, "big" if network else "little", signed=signed)
    # ascii
    if isinstance(value, str):
        if not 1 <= len(value) <= V.STRING_MAX:
            raise RapidError("ERR_ARGVALUE", "\\ASCII packs a string of 1 to 80 characters")
        return value.encode("latin-1", errors="replace")
    if isinstance(value, float) and value == int(value) and 0 <= value <= 255:
        return bytes([int(value)])
    raise RapidError("ERR_ARGVALUE", "\\ASCII packs a string or a byte")


def decode(data: bytes, start: int, kind: str, a, network: bool, want):
    """The value of type ``want``'s Python type read at ``start`` (1-based); ERR_OUTOFBND past the data."""
    order = ">" if network else "<"
    if kind == "float4":
        n = 4
    elif kind == "hex1":
        n = 1
    elif kind == "intx":
        name = INTTYPE_BY_NUM.get(a["intx"])
        if name is None:
            raise RapidError("ERR_ARGVALUE", "\\IntX is one of USINT, UINT, UDINT, ULINT, SINT, INT, DINT, LINT")
        n = INTTYPES[name][0]
    else:
        n = a["ascii"]
        if n != int(n) or not 0 <= n <= V.STRING_MAX:  # 0: an empty string [code: abb_motion_program_exec sends them]
            raise RapidError("ERR_ARGVALUE", "\\ASCII:= is a number of characters, 0 to 80")
        n = int(n)
    if start - 1 + n > len(data):
        raise RapidError("ERR_OUTOFBND", f"reading {n} byte(s) at {start}: the rawbytes holds {len(data)}")
    chunk = bytes(data[start - 1:start - 1 + n])
    if kind == "float4":
        return float(struct.unpack(order + "f", chunk)[0])
    if kind == "hex1":
        return float(chunk[0])
    if kind == "intx":
        return float(int.from_bytes(chunk, "big" if network else "little", signed=INTTYPES[name][1]))
    if isinstance(want, float) and not isinstance(want, bool):
        if n != 1:
            raise RapidError("ERR_ARGVALUE", "\\ASCII into a num reads one byte")
        return float(chunk[0])
    return chunk.decode("latin-1")


def _fmt_params():
    return [P("Hex1", "switch", optional=True, switch=True), P("IntX", "inttypes", optional=True),
            P("Float4", "switch", optional=True, switch=True)]


@builtin("PackRawBytes", "proc", [P("Value", "anytype"), P("RawData", "rawbytes", "var"),
                                  P("Network", "switch", optional=True, switch=True), P("StartIndex", "num"),
                                  *_fmt_params(), P("ASCII", "switch", optional=True, switch=True)])
def _pack(task, a):
    r = raw(a["rawdata"])
    start = _index(a["startindex"], "StartIndex")
    b = encode(a["value"], _one_format(a), a, "network" in a)
    if start > len(r.data) + 1:
        raise RapidError("ERR_OUTOFBND", f"StartIndex {start} leaves a gap after the {len(r.data)} valid byte(s)")
    if start - 1 + len(b) > RAWBYTES_MAX:
        raise RapidError("ERR_OUTOFBND", f"packing {len(b)} byte(s) at {start} passes {RAWBYTES_MAX} bytes")
    r.data[start - 1:start - 1 + len(b)] = b


@builtin("UnpackRawBytes", "proc", [P("RawData", "rawbytes", "var"), P("Network", "switch", optional=True, switch=True),
                                    P("StartIndex", "num"), P("Value", "anytype", "var"), *_fmt_params(),
                                    P("ASCII", "num", optional=True)])
def _unpack(task, a):
    r = raw(a["rawdata"])
    start = _index(a["startindex"], "StartIndex")
    ref = a["value"]
    old = ref.get()
    kind = _one_format(a)
    v = decode(r.data, start, kind, a, "network" in a, old)
    if isinstance(old, str) and not isinstance(v, str) or isinstance(old, float) and isinstance(v, str):
        raise RapidError("ERR_ARGVALUE", f"UnpackRawBytes: a {kind} value does not go into a "
                         f"{'string' if isinstance(old, str) else 'num'}")
    ref.set(v)


@builtin("CopyRawBytes", "proc", [P("FromRawData", "rawbytes", "var"), P("FromIndex", "num"),
                                  P("ToRawData", "rawbytes", "var"), P("ToIndex", "num"),
                                  P("NoOfBytes", "num", optional=True)])
def _copy(task, a):
    src, dst = raw(a["fromrawdata"]), raw(a["torawdata"])
    i, j = _index(a["fromindex"], "FromIndex"), _index(a["toindex"], "ToIndex")
    n = a.get("noofbytes", float(len(src.data) - i + 1))
    if n != int(n) or n < 0 or i - 1 + n > len(src.data):
        raise RapidError("ERR_OUTOFBND", f"copying {V.format_num(n)} byte(s) from {i}: the source holds {len(src.data)}")
    if j > len(dst.data) + 1 or j - 1 + n > RAWBYTES_MAX:
        raise RapidError("ERR_OUTOFBND", f"copying to {j}: outside the destination")
    chunk = bytes(src.data[i - 1:i - 1 + int(n)])
    dst.data[j - 1:j - 1 + int(n)] = chunk


@builtin("ClearRawBytes", "proc", [P("RawData", "rawbytes", "var"), P("FromIndex", "num", optional=True)])
def _clear(task, a):
    r = raw(a["rawdata"])
    i = _index(a["fromindex"], "FromIndex") if "fromindex" in a else 1
    del r.data[i - 1:]


@builtin("RawBytesLen", "func", [P("RawData", "rawbytes", "var")], "num")
def _len(task, a):
    return float(len(raw(a["rawdata"]).data))


def _bin_dev(a, write: bool):
    dev = a["iodevice"].get().obj
    if dev is None:
        raise RapidError("ERR_FILEACC", "the iodev is not open (Open it first)")
    if write and not hasattr(dev, "write_bytes"):
        raise RapidError("ERR_FILEACC", "the iodev was not opened \\Write\\Bin or \\Append\\Bin")
    if not write and not hasattr(dev, "read_bytes"):
        raise RapidError("ERR_FILEACC", "the iodev was not opened \\Read\\Bin")
    return dev


@builtin("WriteRawBytes", "proc", [P("IODevice", "iodev", "var"), P("RawData", "rawbytes", "var"),
                                   P("NoOfBytes", "num", optional=True)])
def _write_raw(task, a):
    r = raw(a["rawdata"])
    n = a.get("noofbytes", float(len(r.data)))
    if n != int(n) or not 0 <= n <= len(r.data):
        raise RapidError("ERR_OUTOFBND", f"\\NoOfBytes {V.format_num(n)}: the rawbytes holds {len(r.data)}")
    _bin_dev(a, True).write_bytes(bytes(r.data[:int(n)]))


@builtin("ReadRawBytes", "proc", [P("IODevice", "iodev", "var"), P("RawData", "rawbytes", "var"),
                                  P("NoOfBytes", "num", optional=True), P("Time", "num", optional=True)])
def _read_raw(task, a):
    """Up to 1024 bytes (or \\NoOfBytes) from a binary file into the rawbytes (its old content replaced);
    ERR_RANYBIN_EOF at the end of the file [code: abb_motion_program_exec handles it so]."""
    dev = _bin_dev(a, False)
    n = a.get("noofbytes", float(RAWBYTES_MAX))
    if n != int(n) or not 1 <= n <= RAWBYTES_MAX:
        raise RapidError("ERR_OUTOFBND", f"\\NoOfBytes is 1..{RAWBYTES_MAX}")
    chunk = dev.read_bytes(int(n))
    if not chunk:
        raise RapidError("ERR_RANYBIN_EOF", "ReadRawBytes: the end of the file")
    r = raw(a["rawdata"])
    r.data[:] = chunk


@builtin("WriteBin", "proc", [P("IODevice", "iodev", "var"), P("Buffer", "num", "var"), P("NChar", "num")])
def _write_bin(task, a):
    dev = _bin_dev(a, True)
    buf = a["buffer"].get()
    vals = buf.values if isinstance(buf, V.Arr) else [buf]
    n = int(a["nchar"])
    if n < 0 or n > len(vals):
        raise RapidError("ERR_OUTOFBND", f"WriteBin: NChar {n} and the buffer holds {len(vals)}")
    if any(not (isinstance(x, float) and x == int(x) and 0 <= x <= 255) for x in vals[:n]):
        raise RapidError("ERR_ARGVALUE", "WriteBin writes bytes (0-255)")
    dev.write_bytes(bytes(int(x) for x in vals[:n]))


@builtin("WriteStrBin", "proc", [P("IODevice", "iodev", "var"), P("Str", "string")])
def _write_str_bin(task, a):
    _bin_dev(a, True).write_bytes(a["str"].encode("latin-1", errors="replace"))


@builtin("ReadBin", "func", [P("IODevice", "iodev", "var"), P("Time", "num", optional=True)], "num")
def _read_bin(task, a):
    """One byte, or EOF_BIN (-1) at the end of the file [doc]."""
    b = _bin_dev(a, False).read_bytes(1)
    return float(b[0]) if b else -1.0


not_emulated("WriteAnyBin", "proc", [P("IODevice", "iodev", "var"), P("Data", "anytype")],
             why="its byte format is the controller's own and not documented; use PackRawBytes and WriteRawBytes")
not_emulated("ReadAnyBin", "proc", [P("IODevice", "iodev", "var"), P("Data", "anytype", "var"),
                                    P("Time", "num", optional=True)],
             why="its byte format is the controller's own and not documented; use ReadRawBytes and UnpackRawBytes")
