"""Twin room (cli): `twin rapid` — load, check and run RAPID modules on the emulated IRC5, without a controller,
RobotStudio or Windows.

- ``twin rapid check FILE...``: load the modules as one task and check them; one line per error
  (``file:line:column: message``); exit 1 on any error.
- ``twin rapid run FILE... [--dir D] [--seconds S] [--socket-port P]``: run PROC main on the wall clock
  against the emulated IRB 120; ``TPWrite`` lines go to standard output, events to ``D/events.log``. The
  devices ``HOME:`` and ``pc1:`` (and the thesis's shared folder) are the folder D.
- ``twin rapid list``: the built-in modules and programs.
"""

from __future__ import annotations

from twin.cli.common import SECONDS, add_network_option, networks_of, num

import sys
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("rapid", help="load, check and run RAPID modules on the emulated IRC5")
    rs = p.add_subparsers(dest="rapid_command", metavar="{check,run,list}", required=True)
    c = rs.add_parser("check", help="load and check RAPID modules (one task); one line per error, exit 1 on any")
    c.add_argument("files", nargs="*", help="module files (.mod, .sys, .prg) or built-in module names; with --system, "
                   "each is checked as a task of that system would hold it (its shared modules and signals)")
    c.add_argument("--system", default=None, metavar="DIR", help="a system folder (SYS.cfg, EIO.cfg, the modules): "
                   "check every task it configures")
    c.add_argument("--task", default=None, help="with --system and files: the task the files are added to (default "
                   "the motion task)")
    c.add_argument("--eio", default=None, metavar="FILE", help="an EIO.cfg to check the modules' signals against (a "
                   "name not in it is an error); without it, a name given where a signal is expected is taken as "
                   "that kind of signal, with a warning")
    _add_options(c)
    c.set_defaults(func=cmd_check)
    r = rs.add_parser("run", help="run PROC main on the wall clock against the emulated robot")
    r.add_argument("files", nargs="*", help="module files (.mod, .sys, .prg) or built-in module names")
    r.add_argument("--system", default=None, metavar="DIR", help="run a system folder's tasks (SYS.cfg, EIO.cfg, the "
                   "modules) until its NORMAL tasks end (cycle once); RAMDISK/ and TEMP/ are made in --dir")
    r.add_argument("--dir", default="out/rapid", help="the controller's file devices HOME: and pc1: (default out/rapid)")
    r.add_argument("--seconds", type=SECONDS, default=None, help="stop after S seconds (default: until the program ends)")
    r.add_argument("--socket-port", type=num(0, 65535, int), default=None,
                   help="the port every SocketBind/SocketConnect uses instead of the program's (default: the program's own)")
    r.add_argument("--events", default=None, help="event log file (default DIR/events.log)")
    add_network_option(r)
    _add_options(r)
    r.set_defaults(func=cmd_run)
    s = rs.add_parser("list", help="the built-in RAPID modules and programs; --coverage: what of RAPID is emulated")
    s.add_argument("--coverage", action="store_true", help="the manuals' instructions, functions and data types: "
                   "which the twin emulates and which it only recognises (they load, and raise ERR_NOT_EMULATED)")
    s.add_argument("--names", action="store_true", help="with --coverage: list the names, not only the counts")
    s.set_defaults(func=cmd_list)


def _sources(files):
    from controller.programs.modules import MODULES, module_paths

    paths = [p for f in files for p in (module_paths(f) if f in MODULES else [Path(f)])]
    return list(dict.fromkeys(paths))  # a module two built-ins are loaded with, once


def _check_system(args) -> int:
    from controller.irc5.system import System, check_names, load_system
    from controller.rapid.lang.interp import load
    from controller.rapid.lang.parser import LoadError

    try:
        cfg = load_system(args.system)
        if args.options is not None:
            cfg.options = _options(args)
        if not args.files:
            from controller.irc5 import IRC5

            system = System(cfg, IRC5(), mounts=None)
            for w in system.warnings:
                print(w)
            for r in system.runs:
                p = system.programs[r.config.name]
                print(f"ok: task {r.config.name}: {len(p.modules)} module(s) ({', '.join(m.name for m in p.modules)})")
            print(f"ok: {len(cfg.tasks)} task(s), {len(cfg.signals)} signal(s)")
            return 0
        extra = check_names(cfg)
        tname = args.task or next((t.name for t in cfg.tasks if t.motion), cfg.tasks[0].name)
        try:
            t = cfg.task(tname)
        except KeyError:
            print(f"--task {tname}: the system's tasks are {', '.join(x.name for x in cfg.tasks)}", file=sys.stderr)
            return 2
        mods = list(cfg.shared) + list(t.modules)
        have = {m.resolve() for m in mods}
        mods = cfg.sources(mods) + [f for f in _sources(args.files) if f.resolve() not in have]
        prog = load(mods, extra=extra, signals_known="EIO.cfg" in cfg.files, options=cfg.options)
        for w in prog.warnings or []:
            print(w)
        print(f"ok: task {t.name} with {', '.join(Path(f).name for f in args.files)}: {len(prog.modules)} module(s) "
              f"({', '.join(m.name for m in prog.modules)})")
        return 0
    except LoadError as exc:
        for d in exc.diagnostics:
            print(d)
        print(f"{len(exc.diagnostics)} error(s): it does not load", file=sys.stderr)
        return 1


def _add_options(p) -> None:
    p.add_argument("--options", default=None, metavar="LIST",
                   help="the RobotWare options installed, comma-separated (\"608-1 World Zones,633-4 Arc\"; \"\" for "
                   "none): a module using another option's types or routines does not load (default: a system "
                   "folder's BACKINFO/system.xml, else every option the twin emulates)")


def _options(args):
    from controller.rapid.lang.options import installed

    return None if getattr(args, "options", None) is None else installed(args.options.split(","))


def _eio_names(path: str) -> dict:
    """The signals of an EIO.cfg as the check's names (`LoadError` with its problems)."""
    from controller.irc5.cfg import read_cfg
    from controller.irc5.system import eio_signals
    from controller.rapid.lang.parser import Diagnostic, LoadError

    eio = read_cfg(path)
    diags: list = []
    if eio.domain != "EIO":
        diags.append(Diagnostic(path, 1, 1, f"--eio: the header says {eio.domain}; an EIO.cfg is EIO:CFG_1.0:..."))
    signals, _ = eio_signals(eio, diags)
    if diags:
        raise LoadError(diags)
    return {s.name.lower(): (s.rapid_type, "signal", s.name) for s in signals}


def cmd_check(args) -> int:
    from controller.rapid.lang.interp import load
    from controller.rapid.lang.parser import LoadError

    if args.system:
        return _check_system(args)
    if not args.files:
        print("twin rapid check: give module files, or --system DIR", file=sys.stderr)
        return 2
    try:
        extra = _eio_names(args.eio) if args.eio else None
        prog = load(_sources(args.files), extra=extra, signals_known=extra is not None, options=_options(args))
    except LoadError as exc:
        for d in exc.diagnostics:
            print(d)
        print(f"{len(exc.diagnostics)} error(s): the task does not load", file=sys.stderr)
        return 1
    for w in prog.warnings or []:
        print(w)
    n_r = sum(len(m.routines) for m in prog.modules)
    n_d = sum(len(m.data) for m in prog.modules)
    print(f"ok: {len(prog.modules)} module(s) ({', '.join(m.name for m in prog.modules)}), {n_r} routine(s), "
          f"{n_d} data declaration(s)")
    return 0


def cmd_run(args) -> int:
    from controller.irc5 import IRC5, EventCode, run_wall
    from controller.programs.modules import mounts_for
    from controller.rapid.lang.interp import bind, load
    from controller.rapid.lang.parser import LoadError

    if args.system:
        from twin.cli.system import cmd_rapid_run_system

        return cmd_rapid_run_system(args)
    if not args.files:
        print("twin rapid run: give module files, or --system DIR", file=sys.stderr)
        return 2

    try:
        prog = load(_sources(args.files), options=_options(args))
    except LoadError as exc:
        for d in exc.diagnostics:
            print(d, file=sys.stderr)
        return 1
    d = Path(args.dir)
    d.mkdir(parents=True, exist_ok=True)
    events = Path(args.events) if args.events else d / "events.log"
    c = IRC5(event_file=events)
    c.networks = networks_of(args)
    task = bind(prog, c, mounts_for(d), out=lambda s: print(s, flush=True))
    task.socket_port = args.socket_port
    print(f"emulated IRC5: {prog.name} on {d} (HOME:, pc1:), events to {events}; Ctrl-C stops", file=sys.stderr, flush=True)
    try:
        run_wall(c, task.run(), seconds=args.seconds, name=prog.name)
    except KeyboardInterrupt:
        c.events.add(c.now, EventCode.PROGRAM_STOPPED, "Program stopped", "stopped by the user (Ctrl-C)")
    finally:
        task.close()
    if c.fault is not None:
        print(f"stopped: {c.fault} (at {c.program_pointer})", file=sys.stderr)
        return 1
    if args.seconds is not None and c.now >= args.seconds:
        print(f"stopped after {args.seconds:g} s (--seconds); the program was still running at {c.program_pointer}",
              file=sys.stderr)
    return 0


def _coverage() -> dict:
    """The manual's table against the twin: `controller.rapid.lang.reference.coverage` of the built-ins and the
    data types the twin models (not only holds as aggregates)."""
    from controller.rapid.lang.builtins import BUILTINS
    from controller.rapid.lang.reference import coverage, reference
    from controller.rapid.lang.values import held_types

    return coverage(BUILTINS, {t for t in reference().types if t not in held_types()})


def coverage_line() -> str:
    """The one line of coverage the README carries (checked by the tests)."""
    cov = _coverage()
    i, f, t = cov["instructions"], cov["functions"], cov["types"]

    def frac(d):
        return f"{len(d['emulated'])} of {len(d['emulated']) + len(d['recognised'])}"
    return (f"RAPID coverage: {frac(i)} instructions and {frac(f)} functions of the manuals emulated (the others "
            f"load and raise ERR_NOT_EMULATED when they run), {frac(t)} data types modelled (the others held as "
            f"aggregates), {len(cov['errors'])} error names, {len(cov['constants'])} enumeration constants, "
            f"{len(cov['reserved'])} reserved words")


def cmd_list(args) -> int:
    from controller.programs import PROGRAMS
    from controller.programs.modules import MODULES

    if args.coverage:
        print(coverage_line())
        if args.names:
            cov = _coverage()
            for kind in ("instructions", "functions", "types"):
                for state in ("emulated", "recognised"):
                    print(f"{kind}, {state} ({len(cov[kind][state])}): {' '.join(cov[kind][state])}")
        return 0

    print("built-in RAPID modules (twin run/consumer --program NAME, twin rapid check/run NAME):")
    for name, (file, what) in MODULES.items():
        print(f"  {name:22s} {file:22s} {what}")
    print("Python programs (the modules' reference; they take frames from any transport):")
    for name, fn in PROGRAMS.items():
        print(f"  {name:22s} {(fn.__doc__ or '').strip().splitlines()[0]}")
    return 0


#: twin rapid's subcommands
SUBCOMMANDS = {"check": cmd_check, "run": cmd_run, "list": cmd_list}


def run(args) -> int:
    """`twin rapid`: its subcommand's."""
    return SUBCOMMANDS[args.rapid_command](args)
