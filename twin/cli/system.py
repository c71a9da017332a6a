"""Twin room (cli): the emulated IRC5 built from a system folder — ``twin consumer --system DIR`` (served over
RWS, started by a client) and ``twin rapid run --system DIR`` / ``twin rapid check --system DIR``.

A system folder holds SYS.cfg and EIO.cfg (or a config_params/ folder with them) and the modules, in HOME/ or
beside them: the robot-side files of an integration as its users install them on a real controller.
"""

from __future__ import annotations

import sys
from pathlib import Path

from twin.cli.common import networks_of, read_password


def build(system_dir: str, out_dir: str | None, events: str | None, echo: bool = True, networks=None, options=None):
    """The controller, its system and its devices: ``(c, system, devices)``; `LoadError` on a bad folder."""
    from controller.irc5 import IRC5
    from controller.irc5.system import System, load_system
    from controller.kinematics import Kinematics
    from controller.rapid.lang.interp import Mounts

    cfg = load_system(system_dir)
    if options is not None:  # --options: what the user says is installed, over the folder's system.xml
        from controller.rapid.lang.options import installed

        cfg.options = installed(options.split(","))
    d = Path(out_dir) if out_dir else Path("out") / "system"
    ramdisk, temp = d / "RAMDISK", d / "TEMP"
    for f in (ramdisk, temp):
        if f.is_symlink() or (f.exists() and not f.is_dir()):
            from twin.errors import ConfigError

            raise ConfigError(f"{f} is a link or not a folder: the controller's {f.name}: is a folder of its own "
                              "(give another --dir)")
        f.mkdir(parents=True, exist_ok=True)
        for old in f.iterdir():  # a RAM disk does not survive a restart; nor does TEMP: [assumed for TEMP:]
            if old.is_file() and not old.is_symlink():
                old.unlink()
    ev = Path(events) if events else d / "events.log"
    kin = Kinematics()
    c = IRC5(kin=kin, event_file=ev)
    if networks is not None:
        c.networks = networks
    if echo:
        c.tp_echo = lambda s: print(s, flush=True)
    mounts = Mounts({"HOME:": cfg.home, "RAMDISK:": ramdisk, "TEMP:": temp}, follow=False)  # no link leads out
    system = System(cfg, c, mounts, out=(lambda s: print(s, flush=True)) if echo else None)
    return c, system, {"$RAMDISK": ramdisk, "$TEMP": temp}, ev


def describe(system) -> str:
    parts = []
    for r in system.runs:
        t = r.config
        parts.append(f"{t.name} ({t.type.lower()}{', motion' if t.motion else ''}, entry {t.entry}, "
                     f"{len(t.modules) + len(system.cfg.shared)} module(s))")
    return "; ".join(parts)


def _built(args):
    """`build` for a command, its load errors and warnings printed: ``(c, system, devices)`` or None."""
    from controller.rapid.lang.parser import LoadError

    try:
        c, system, devices, ev = build(args.system, args.dir, args.events, networks=networks_of(args),
                                   options=getattr(args, "options", None))
    except LoadError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        print(f"{len(exc.diagnostics)} error(s): the system does not load", file=sys.stderr)
        return None
    for w in system.warnings:
        print(w, file=sys.stderr)
    print(f"emulated IRC5 from {args.system}: {describe(system)}; {len(system.io.signals)} signal(s); "
          f"RAMDISK: {devices['$RAMDISK']}; events to {ev}; Ctrl-C stops", flush=True)
    return c, system, devices


def cmd_rapid_run_system(args) -> int:
    """``twin rapid run --system DIR``: the NORMAL tasks once, on the wall clock."""
    built = _built(args)
    if built is None:
        return 1
    c, system, _ = built
    system.cycle = "once"
    return _run(args, c, system, served=None)


def cmd_consumer_system(args) -> int:
    """``twin consumer --system DIR [--rws HOST:PORT]``."""
    built = _built(args)
    if built is None:
        return 1
    c, system, devices = built
    served = None
    if args.rws:
        from controller.rws.server import RwsController

        served = RwsController(c, system.cfg.home, system=system, devices=devices)
    return _run(args, c, system, served)


def _run(args, c, system, served) -> int:
    from controller.irc5 import EventCode
    from controller.irc5.drivers import run_system_wall

    rws = None
    try:
        if served is not None:
            from controller.rws.server import DEFAULT_PASSWORD, RwsServer

            password = read_password(args.rws_password_file) if args.rws_password_file else DEFAULT_PASSWORD
            rws = RwsServer(served, *args.rws, password=password, max_connections=args.rws_max_connections,
                            timeout_s=args.rws_timeout_s, idle_s=args.rws_idle_s).start()
            print(f"RWS on http://{rws.host}:{rws.port}/ (tasks {', '.join(r.config.name for r in system.runs)}; "
                  f"$HOME is {system.cfg.home})", flush=True)
            why = run_system_wall(system, seconds=args.seconds, served=served, start=getattr(args, "start", False))
        else:
            why = run_system_wall(system, seconds=args.seconds, start=True)
    except KeyboardInterrupt:
        c.events.add(c.now, EventCode.PROGRAM_STOPPED, "Program stopped", "stopped by the user (Ctrl-C)")
        why = "Ctrl-C"
    finally:
        if rws is not None:
            rws.close()
        system.close()
    print_system_summary(system, why)
    return 1 if any(r.state == "error" for r in system.runs) else 0


def print_system_summary(system, why: str) -> None:
    print(f"ended: {why}")
    print(f"{'task':16s} {'type':11s} {'state':8s} where")
    for r in system.runs:
        where = str(r.fault) if r.fault is not None else (r.task.pointer if not r.task.is_motion else
                                                         system.c.program_pointer)
        print(f"{r.config.name:16s} {r.config.type.lower():11s} {r.state:8s} {where[:90]}")
    c = system.c
    print(f"{c.counters['moves']} move(s), {c.planner.corner_paths} corner path(s), {c.planner.stop_points} stop point(s)")
    for e in c.events.events[-20:]:
        print(e.line())
