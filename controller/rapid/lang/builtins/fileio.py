"""Controller room (RAPID language): files — ``IsFile``, ``RemoveFile``, ``CopyFile``, ``Open`` (``\\Read``,
``\\Write``, ``\\Append``, ``\\Bin``), ``Close``, ``Write``, ``ReadStr``, ``ReadNum`` on the controller's devices
(`controller.irc5.files`; moved from `controller.rapid.lang.builtins`, a chapter of its own)."""

from __future__ import annotations

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import P, builtin


# ---------------------------------------------------------------------- files
@builtin("IsFile", "func", [P("Path", "string"), P("Directory", "switch", optional=True, switch=True),
                            P("Fifo", "switch", optional=True, switch=True),
                            P("RegFile", "switch", optional=True, switch=True)], "bool")
def _is_file(task, a):
    files, name = task.resolve(a["path"])
    found = files.is_file(name)
    task.on_is_file(name, found)
    return found


@builtin("RemoveFile", "proc", [P("Path", "string")])
def _remove_file(task, a):
    files, name = task.resolve(a["path"])
    files.remove_file(name)


@builtin("CopyFile", "proc", [P("OldPath", "string"), P("NewPath", "string")])
def _copy_file(task, a):
    src_files, src = task.resolve(a["oldpath"])
    dst_files, dst = task.resolve(a["newpath"])
    if src_files.dir != dst_files.dir:
        raise RapidError("ERR_FILEACC", "CopyFile between two devices is not emulated [assumed]")
    src_files.copy_file(src, dst)


@builtin("Open", "proc", [P("Object", "string"), P("File", "string", optional=True), P("IODevice", "iodev", "var"),
                          P("Read", "switch", optional=True, switch=True), P("Write", "switch", optional=True, switch=True),
                          P("Append", "switch", optional=True, switch=True), P("Bin", "switch", optional=True, switch=True)])
def _open(task, a):
    path = a["object"] + ("/" + a["file"] if "file" in a else "")
    files, name = task.resolve(path)
    if "write" in a or "append" in a:
        dev = task.open_write(files, name, append="append" in a, binary="bin" in a)
    elif "bin" in a:
        from controller.irc5.files import MAX_BIN_BYTES, BinDev

        task.may_open("file")
        dev = files.open_bin(name)
        held = sum(len(o.data) for o in task.open_objects if isinstance(o, BinDev))
        if held + len(dev.data) > MAX_BIN_BYTES:  # what all the task's open binary reads hold, not each of them
            dev.close()
            raise RapidError("ERR_FILEOPEN", f"Open {name} \\Bin: the task's open binary files hold {held} bytes; "
                             f"with this one they would pass {MAX_BIN_BYTES} (close one first)")
        task.open_objects.append(dev)
    else:
        task.may_open("file")
        dev = files.open(name)
        task.open_objects.append(dev)
        task.on_open(files, name, dev)
    a["iodevice"].set(V.ObjectValue("iodev", dev))


@builtin("Close", "proc", [P("IODevice", "iodev", "var")])
def _close(task, a):
    ref = a["iodevice"]
    dev = ref.get().obj
    if dev is None:
        raise RapidError("ERR_FILEACC", "Close: the iodev is not open")
    task.on_close(dev)
    if hasattr(dev, "close"):
        dev.close()
    task.forget(dev)
    ref.set(V.ObjectValue("iodev"))


def _dev(a):
    dev = a["iodevice"].get().obj  # a VAR parameter: always a place
    if dev is None:
        raise RapidError("ERR_FILEACC", "the iodev is not open (Open it first)")
    return dev


@builtin("Write", "proc", [P("IODevice", "iodev", "var"), P("String", "string"), P("Num", "num", optional=True),
                           P("Bool", "bool", optional=True), P("Pos", "pos", optional=True),
                           P("Orient", "orient", optional=True), P("NoNewLine", "switch", optional=True, switch=True)])
def _write(task, a):
    dev = _dev(a)
    s = a["string"]
    for k in ("num", "bool", "pos", "orient"):
        if k in a:
            s += V.format_value(a[k])
    if not hasattr(dev, "write"):
        raise RapidError("ERR_FILEACC", "Write: the file was opened \\Read")
    dev.write(s + ("" if "nonewline" in a else "\n"))


@builtin("ReadStr", "func", [P("IODevice", "iodev", "var"), P("Time", "num", optional=True),
                             P("Delim", "string", optional=True), P("RemoveCR", "switch", optional=True, switch=True),
                             P("DiscardHeaders", "switch", optional=True, switch=True)], "string")
def _read_str(task, a):
    from controller.irc5.files import read_str

    dev = _dev(a)
    return read_str(dev, a.get("delim", "\n"), remove_cr="removecr" in a)


@builtin("ReadNum", "func", [P("IODevice", "iodev", "var"), P("Time", "num", optional=True),
                             P("Delim", "string", optional=True)], "num")
def _read_num(task, a):
    from controller.irc5.files import EOF, read_str

    s = read_str(_dev(a), a.get("delim", "\n"))
    if s == EOF:
        return 9.998e36  # EOF_NUM [doc]
    ok, v = task.c.str_to_val(s.strip(), 0.0)
    if not ok:
        raise RapidError("ERR_RCVDATA", f"ReadNum: {s[:30]!r} is not a number")
    return v
