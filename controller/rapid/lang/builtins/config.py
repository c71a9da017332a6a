"""Controller room (RAPID language, built-ins): configuration and symbols at run time — ``ReadCfgData`` and
``WriteCfgData`` over the system's configuration topics (SYS.cfg, EIO.cfg, and MOC/PROC/SIO/MMC.cfg when the
system folder has them), ``GetDataVal``/``SetDataVal`` of a data object named by a string, and the symbol
search ``SetDataSearch``/``GetNextSym`` over the task's data (after the RAPID reference manual's instructions
of those names; details it leaves open are tagged [assumed]).

An instance is named as the manual has it: ``"/DOMAIN/TYPE/Name"`` (the instance whose ``-Name`` is Name), or
``"/DOMAIN/TYPE/Attribute/Value"`` with ``\\ListNo`` (the instances whose attribute has that value, the
ListNo-th of them, from 0; ListNo is then the next one's number, or -1 after the last [assumed]).
"""

from __future__ import annotations

import re

from controller.irc5.controller import RapidError
from controller.rapid.lang import values as V
from controller.rapid.lang.builtins.registry import P, builtin

#: the types a configuration value is read into [doc]
CFG_TYPES = ("num", "dnum", "bool", "string")


def _instance(task, path: str, listno):
    """``(CfgFile, Instance)`` of an instance path; ERR_CFG_NOTFND naming what is missing."""
    parts = [p for p in path.split("/") if p]
    if path[:1] != "/" or len(parts) not in (3, 4):
        raise RapidError("ERR_CFG_NOTFND", f"{path!r}: an instance path is \"/DOMAIN/TYPE/Name\" or "
                         "\"/DOMAIN/TYPE/Attribute/Value\" (with \\ListNo)")
    domain, type_name = parts[0].upper(), parts[1]
    topics = task.c.cfg
    if domain not in topics:
        why = task.c.cfg_problems.get(domain)
        have = ", ".join(sorted(topics)) or "none: a module run alone has no system folder (twin system run)"
        raise RapidError("ERR_CFG_NOTFND", f"{path!r}: {why + ' (it does not parse)' if why else f'no {domain}.cfg'}"
                         f"; the system's topics: {have}")
    cfg = topics[domain]
    found = cfg.instances(type_name)
    if not found:
        raise RapidError("ERR_CFG_NOTFND", f"{path!r}: {domain}.cfg has no type {type_name.upper()}")
    if len(parts) == 3:
        inst = next((i for i in found if str(i.get("Name", "")).lower() == parts[2].lower()), None)
        if inst is None:
            raise RapidError("ERR_CFG_NOTFND", f"{path!r}: no {type_name.upper()} instance -Name \"{parts[2]}\"")
        return cfg, inst, None
    attr, value = parts[2], parts[3]
    matches = [i for i in found if _text(i.get(attr)) is not None and _text(i.get(attr)).lower() == value.lower()]
    n = 0 if listno is None else int(listno.get())
    if not 0 <= n < len(matches):
        raise RapidError("ERR_CFG_OUTOFBOUNDS" if matches else "ERR_CFG_NOTFND",
                         f"{path!r}: instance {n} of {len(matches)} with -{attr} {value}")
    return cfg, matches[n], (n + 1 if n + 1 < len(matches) else -1)


def _text(v) -> str | None:
    if v is None:
        return None
    if v is True:
        return "TRUE"
    if isinstance(v, float):
        return V.format_num(v)
    return str(v)


@builtin("ReadCfgData", "proc", [P("InstancePath", "string"), P("Attribute", "string"),
                                  P("CfgData", "anytype", "var"), P("ListNo", "num", "var", optional=True)])
def _read_cfg_data(task, a):
    """One attribute of a configuration instance into CfgData, by its type: a num, a bool (a flag present is
    TRUE), a string [doc]. The twin knows what the file says, not the controller's defaults: an attribute the
    file leaves out is ERR_CFG_NOTFND [assumed]."""
    cfg, inst, nxt = _instance(task, a["instancepath"], a.get("listno"))
    attr = a["attribute"]
    v = inst.get(attr)
    ref = a["cfgdata"]
    old = ref.get()
    if v is None:
        if isinstance(old, bool):  # a flag not given is FALSE
            v = False
        else:
            raise RapidError("ERR_CFG_NOTFND", f"{a['instancepath']!r} has no -{attr} in {cfg.file} (the twin "
                             "knows no defaults but the file's)")
    want = "bool" if isinstance(old, bool) else "num" if isinstance(old, float) else "string" if isinstance(old, str) \
        else getattr(old, "type", "?")
    if want == "num" and isinstance(v, float):
        ref.set(v)
    elif want == "bool" and isinstance(v, bool):
        ref.set(v)
    elif want == "bool" and isinstance(v, str) and v.lower() in ("true", "false"):
        ref.set(v.lower() == "true")
    elif want == "string" and not isinstance(v, tuple):
        ref.set(_text(v)[:V.STRING_MAX])
    else:
        raise RapidError("ERR_CFG_ILLTYPE", f"-{attr} of {a['instancepath']!r} is {_text(v)!r}; it does not read "
                         f"into a {want} (CfgData is a {', '.join(CFG_TYPES)})")
    if nxt is not None:
        a["listno"].set(float(nxt))


@builtin("WriteCfgData", "proc", [P("InstancePath", "string"), P("Attribute", "string"), P("CfgData", "anytype"),
                                   P("ListNo", "num", "var", optional=True)])
def _write_cfg_data(task, a):
    """An attribute's new value, kept in the controller's configuration (ReadCfgData reads it back); the file is
    not written and nothing is restarted [assumed: a real controller stores it and most parameters take effect
    at the next restart]. The event log names the change."""
    from controller.irc5.events import EventCode

    cfg, inst, nxt = _instance(task, a["instancepath"], a.get("listno"))
    v = a["cfgdata"]
    if not isinstance(v, (bool, float, str)):
        raise RapidError("ERR_CFG_ILLTYPE", f"WriteCfgData writes a {', '.join(CFG_TYPES)}; this is a "
                         f"{getattr(v, 'type', type(v).__name__)}")
    key = a["attribute"].lower()
    old = inst.attrs.get(key)
    if old is not None and isinstance(old, float) != isinstance(v, float):
        raise RapidError("ERR_CFG_ILLTYPE", f"-{a['attribute']} of {a['instancepath']!r} is {_text(old)!r}; "
                         f"{_text(v)!r} is not of its kind")
    inst.attrs[key] = v
    inst.spelling.setdefault(key, a["attribute"])
    task.c.events.add(task.c.now, EventCode.CFG_WRITTEN, "WriteCfgData", f"{a['instancepath']} -{a['attribute']} "
                      f"{_text(v)} (kept in memory, {cfg.file} not written) [approximation]")
    if nxt is not None:
        a["listno"].set(float(nxt))


# ---------------------------------------------------------------------- symbols by name
def _symbol(task, name: str, block=None):
    """The cell of the data object ``name``: a module's data (its LOCAL ones too), the task's globals first;
    ``block`` (a datapos from GetNextSym) names the module to look in."""
    k = name.lower()
    module = getattr(block.obj, "module", None) if block is not None else None
    if module is not None:
        cell = task.scopes_by_name().get(module.lower(), {}).get(k)
        if cell is not None:
            return cell
    cell = task.globals.get(k)
    if cell is None:
        for names in task.scopes_by_name().values():
            if k in names:
                return names[k]
        raise RapidError("ERR_SYM_ACCESS", f"{name!r}: the task has no data object of that name")
    return cell


def _value_type(v) -> str:
    from controller.rapid.lang.evaluate import type_of

    return "array" if isinstance(v, V.Arr) else type_of(v)


@builtin("GetDataVal", "proc", [P("Object", "string"), P("Block", "datapos", optional=True),
                                 P("TaskRef", "num", optional=True), P("TaskName", "string", optional=True),
                                 P("Value", "anytype", "var"), P("Hidden", "switch", optional=True, switch=True)])
def _get_data_val(task, a):
    """The value of the data object named by Object into Value (of its type: ERR_SYMBOL_TYPE otherwise) [doc]."""
    src = _other_task(task, a)
    cell = _symbol(src, a["object"], a.get("block"))
    ref = a["value"]
    have, want = _value_type(cell.value), _value_type(ref.get())
    if have != want:
        raise RapidError("ERR_SYMBOL_TYPE", f"{a['object']} is a {have}; Value is a {want}")
    ref.set(V.copy_value(cell.value))


@builtin("SetDataVal", "proc", [P("Object", "string"), P("Block", "datapos", optional=True),
                                 P("TaskRef", "num", optional=True), P("TaskName", "string", optional=True),
                                 P("Value", "anytype")])
def _set_data_val(task, a):
    """The data object named by Object set to Value (a VAR or PERS of Value's type; a CONST is ERR_SYM_ACCESS
    [assumed])."""
    dst = _other_task(task, a)
    cell = _symbol(dst, a["object"], a.get("block"))
    if cell.storage not in ("var", "pers", "task pers"):
        raise RapidError("ERR_SYM_ACCESS", f"{a['object']} is a {cell.storage.upper()}: SetDataVal writes a VAR or "
                         "a PERS")
    have, want = _value_type(cell.value), _value_type(a["value"])
    if have != want and not (isinstance(a["value"], list) and isinstance(cell.value, V.Rec)):
        raise RapidError("ERR_SYMBOL_TYPE", f"{a['object']} is a {have}; Value is a {want}")
    cell.value = task._coerce(a["value"], cell.type) if not isinstance(cell.value, V.Arr) else V.copy_value(a["value"])


def _other_task(task, a):
    name = a.get("taskname")
    if name is None:
        return task
    other = task.shared.tasks.get(name.upper())
    if other is None:
        raise RapidError("ERR_TASKNAME", f"no task {name!r} (the controller has {', '.join(task.shared.tasks)})")
    return other


class _Search:
    """The state of a symbol search (a datapos of SetDataSearch): the names found, the next one, and the module
    of the name GetNextSym gave last."""

    def __init__(self, found):
        self.found, self.next, self.module = found, 0, None


@builtin("SetDataSearch", "proc", [
    P("Type", "string"), P("TypeMod", "string", optional=True), P("Object", "string", optional=True),
    P("PersSym", "switch", optional=True, switch=True), P("VarSym", "switch", optional=True, switch=True),
    P("ConstSym", "switch", optional=True, switch=True), P("InTask", "switch", optional=True, switch=True),
    P("InMod", "string", optional=True), P("InRout", "string", optional=True),
    P("GlobalSym", "switch", optional=True, switch=True), P("LocalSym", "switch", optional=True, switch=True),
    P("Sstate", "datapos", "var")])
def _set_data_search(task, a):
    """A search of the task's data objects of a type, by a regular expression on their names (\\Object), their
    storage (\\PersSym, \\VarSym, \\ConstSym: any without), their module (\\InMod) and scope (\\GlobalSym,
    \\LocalSym) [doc]; routine data (\\InRout) is not searched [assumed]. GetNextSym gives the names in turn."""
    want = a["type"].lower()
    storages = {s for s, flag in (("pers", "perssym"), ("var", "varsym"), ("const", "constsym")) if flag in a}
    try:
        pattern = re.compile(a["object"], re.IGNORECASE) if "object" in a else None
    except re.error as exc:
        raise RapidError("ERR_ARGVALUE", f"\\Object {a['object']!r} is not a regular expression ({exc})") from None
    found = []
    for m in task.program.modules:
        if "inmod" in a and m.name.lower() != a["inmod"].lower():
            continue
        for d in m.data:
            if V.canonical(d.type) != V.canonical(want) or (storages and d.storage.split()[-1] not in storages):
                continue
            if ("globalsym" in a and d.local) or ("localsym" in a and not d.local):
                continue
            if pattern is not None and not pattern.fullmatch(d.name) and not pattern.match(d.name):
                continue
            found.append((d.name, m.name))
    a["sstate"].set(V.ObjectValue("datapos", _Search(found)))


@builtin("GetNextSym", "func", [P("Object", "string", "var"), P("Block", "datapos", "var"),
                                 P("Recursive", "switch", optional=True, switch=True)], "bool")
def _get_next_sym(task, a):
    """The next name the search (Block, as SetDataSearch left it) found into Object, its module into Block for
    GetDataVal/SetDataVal: TRUE, or FALSE when there is none [doc]."""
    state = a["block"].get()
    search = state.obj if isinstance(state, V.ObjectValue) else None
    if not isinstance(search, _Search):
        raise RapidError("ERR_ARGVALUE", "GetNextSym: Block is not a search SetDataSearch began")
    if search.next >= len(search.found):
        return False
    name, module = search.found[search.next]
    search.next += 1
    a["object"].set(name)
    # the search goes on in the same datapos: GetDataVal's \Block reads the module of the name just given
    search.module = module
    return True
