"""Benchmark: the RAPID interpreter — load time (the thesis's module, a 5,000-line module), statements per
second in a tight loop, and its share of a closed-loop `twin run` cycle (the time spent resuming the
program against the run's wall time, for the interpreted module and the Python transcription); a system of
two tasks (a motion task and a logger task at 4 ms, as abb_motion_program_exec's) in simulated time; and
abb-motion-program-exec's example from the client's call to its log, simulated and wall (with --ampe, when
its package and robot-side files are there).

Prints a table and writes JSON (default benchmarks/results/rapid.json).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from dataclasses import replace
from pathlib import Path


def _load_time(sources, repeat: int = 5) -> float:
    from controller.rapid.lang.interp import load

    load(sources)  # the grammar is built once per process
    t0 = time.perf_counter()
    for _ in range(repeat):
        load(sources)
    return (time.perf_counter() - t0) / repeat


def big_module(lines: int) -> str:
    """A module of about ``lines`` lines: data, and routines of arithmetic, IF and WHILE."""
    out = ["MODULE Big", "    VAR num total := 0;"]
    r = 0
    while len(out) < lines - 2:
        out += [f"    PROC R{r}(num a)", "        VAR num k := 0;", "        WHILE k < 3 DO",
                "            k := k + 1;", "            IF a MOD 2 = 0 THEN", "                total := total + a * k;",
                "            ELSE", "                total := total - k;", "            ENDIF", "        ENDWHILE",
                "    ENDPROC"]
        r += 1
    out += ["    PROC main()", "        R0 1;", "    ENDPROC", "ENDMODULE"]
    return "\n".join(out) + "\n"


def statements_per_second(n: int) -> float:
    import simpy

    from controller.irc5 import IRC5, run_simpy
    from controller.rapid.lang.interp import Mounts, bind, load

    text = ("MODULE Tight\nPROC main()\nVAR num i := 0;\nVAR num s := 0;\n"
            f"WHILE i < {n} DO\ni := i + 1;\ns := s + i MOD 7;\nENDWHILE\nTPWrite \"\" \\Num:=s;\nENDPROC\nENDMODULE\n")
    prog = load([(text, "tight.mod")])
    c = IRC5()
    task = bind(prog, c, Mounts({}))
    env = simpy.Environment()
    env.process(run_simpy(env, c, task.run()))
    t0 = time.perf_counter()
    env.run()
    dt = time.perf_counter() - t0
    return 3 * n / dt  # the WHILE test and two assignments per turn


def loop_share(program: str, seconds: float, width: int) -> dict:
    """A closed-loop run with ``program``: the wall time spent inside the program's steps, and in all."""
    import controller.irc5.drivers as drivers
    from twin.experiment.loop import simulate
    from twin.experiment.scenario import scenario
    from twin.station.optics import C270Optics

    spent = [0.0]
    original = drivers.step_program

    def timed(c, prog, t):
        t0 = time.perf_counter()
        try:
            return original(c, prog, t)
        finally:
            spent[0] += time.perf_counter() - t0

    drivers.step_program = timed
    try:
        import tempfile

        sc = scenario("thesis-demo")
        sc = sc.with_(duration_s=seconds, scene=replace(sc.scene, optics=C270Optics().at_width(width)),
                      vision=replace(sc.vision, calibration="truth"), controller=replace(sc.controller, program=program))
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as d:
            simulate(sc, Path(d))
        wall = time.perf_counter() - t0
    finally:
        drivers.step_program = original
    return {"program": program, "wall_s": wall, "program_s": spent[0], "share": spent[0] / wall}


MULTITASK_SYS = """SYS:CFG_1.0:6:0::
#
CAB_TASK_MODULES:

      -File "HOME:/move.mod" -Task "T_ROB1"

      -File "HOME:/log.mod" -Task "logger"
#
CAB_TASKS:

      -Name "T_ROB1" -Type "NORMAL" -MotionTask

      -Name "logger" -Type "SEMISTATIC" -Entry "log_main"
"""
MULTITASK_MOVE = """MODULE move
  PROC main()
    FOR i FROM 1 TO {n} DO
      MoveAbsJ [[30,10,20,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v1000, z10, tool0;
      MoveAbsJ [[-30,0,10,0,40,0],[9E9,9E9,9E9,9E9,9E9,9E9]], v1000, z10, tool0;
    ENDFOR
  ENDPROC
ENDMODULE
"""
MULTITASK_LOG = """MODULE log
  VAR clock c;
  VAR iodev f;
  PROC log_main()
    VAR rawbytes b;
    VAR jointtarget j;
    VAR num k := 0;
    Open "HOME:/log.bin", f \\Write \\Bin;
    ClkStart c;
    WHILE TRUE DO
      j := CJointT(\\TaskName:="T_ROB1");
      ClearRawBytes b;
      PackRawBytes ClkRead(c \\HighRes), b, 1 \\Float4;
      PackRawBytes j.robax.rax_1, b, RawBytesLen(b) + 1 \\Float4;
      PackRawBytes j.robax.rax_2, b, RawBytesLen(b) + 1 \\Float4;
      WriteRawBytes f, b;
      k := k + 1;
      IF k * 0.004 - ClkRead(c \\HighRes) > 0 WaitTime k * 0.004 - ClkRead(c \\HighRes);
    ENDWHILE
  ENDPROC
ENDMODULE
"""


def multitask(moves: int) -> dict:
    """A motion task and a logger task at 4 ms (rawbytes to a binary file) in simulated time: wall per
    simulated second, and the logger's records."""
    import tempfile

    from controller.irc5 import IRC5
    from controller.irc5.drivers import run_system_simulated
    from controller.irc5.system import System, load_system
    from controller.rapid.lang.interp import Mounts

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        (d / "HOME").mkdir()
        (d / "SYS.cfg").write_text(MULTITASK_SYS)
        (d / "HOME" / "move.mod").write_text(MULTITASK_MOVE.format(n=moves))
        (d / "HOME" / "log.mod").write_text(MULTITASK_LOG)
        cfg = load_system(d)
        c = IRC5()
        system = System(cfg, c, Mounts({"HOME:": cfg.home}))
        system.cycle = "once"
        t0 = time.perf_counter()
        run_system_simulated(system, 3600.0)
        wall = time.perf_counter() - t0
        system.close()
        records = (d / "HOME" / "log.bin").stat().st_size // 12
    return {"simulated_s": c.now, "wall_s": wall, "wall_per_simulated_s": wall / c.now, "log_records": records,
            "records_per_simulated_s": records / c.now}


def ampe_example() -> dict | None:
    """abb-motion-program-exec's kind of example (MoveAbsJ, MoveJ, MoveL, MoveC, WaitTime with a tool and a
    work object) against ``twin consumer --system``: the client's call to its log on the wall clock, and the
    controller's own time from the task's start to the log's close."""
    import re
    import subprocess
    import sys
    import tempfile

    root = Path(__file__).resolve().parents[1]
    ampe = root.parent / "shared" / "thirdparty" / "abb_motion_program_exec"
    try:
        import abb_motion_program_exec as abb
    except ImportError:
        return None
    if not (ampe / "config_params" / "SYS.cfg").is_file():
        return None
    with tempfile.TemporaryDirectory() as d:
        proc = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--system", str(ampe), "--dir", d,
                                 "--rws", "127.0.0.1:0"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                                cwd=root)
        try:
            port = None
            for line in proc.stdout:
                m = re.search(r"RWS on http://127\.0\.0\.1:(\d+)/", line)
                if m:
                    port = int(m.group(1))
                    break
            client = abb.MotionProgramExecClient(base_url=f"http://127.0.0.1:{port}")
            tool = abb.tooldata(True, abb.pose([0, 0, 40.0], [1, 0, 0, 0]), abb.loaddata(0.2, [0, 0, 20.0], [1, 0, 0, 0], 0, 0, 0))
            wobj = abb.wobjdata(False, True, "", abb.pose([300.0, 0, 100.0], [1, 0, 0, 0]), abb.pose([0, 0, 0], [1, 0, 0, 0]))

            def rt(x, y, z):
                return abb.robtarget([x, y, z], [0, 0, 1, 0], abb.confdata(0, 0, 0, 0), [0] * 6)
            mp = abb.MotionProgram(tool=tool, wobj=wobj)
            mp.MoveAbsJ(abb.jointtarget([10, 15, 20, 5, 30, -10], [0] * 6), abb.v1000, abb.fine)
            mp.MoveJ(rt(50, -50, 250), abb.v1000, abb.fine)
            mp.MoveL(rt(50, 50, 250), abb.v500, abb.fine)
            mp.MoveC(rt(80, 80, 250), rt(110, 50, 250), abb.v500, abb.fine)
            mp.WaitTime(0.1)
            t0 = time.perf_counter()
            log = client.execute_motion_program(mp)
            wall = time.perf_counter() - t0
        finally:
            proc.terminate()
            proc.wait(30)
    # the controller's time between the log's first and last rows (its own clock, ClkRead in the logger task)
    simulated = float(log.data[-1, 0] - log.data[0, 0]) if len(log.data) else 0.0
    return {"client_call_to_log_wall_s": wall, "logged_controller_s": simulated, "log_rows": int(len(log.data)),
            "wall_per_controller_s": wall / simulated if simulated else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loop-seconds", type=float, default=10.0, help="simulated seconds of the closed loop (default 10)")
    ap.add_argument("--width", type=int, default=640, help="image width of the closed loop (default 640)")
    ap.add_argument("--statements", type=int, default=100000, help="turns of the tight loop (default 100000)")
    ap.add_argument("--moves", type=int, default=20, help="moves of the two-task system (default 20)")
    ap.add_argument("--ampe", action="store_true", help="also time abb-motion-program-exec's example against "
                    "twin consumer --system (needs the package and ../shared/thirdparty)")
    ap.add_argument("--json", default="benchmarks/results/rapid.json", help="where to write the figures")
    args = ap.parse_args(argv)
    from controller.programs.modules import module_path

    rows = {
        "load_thesis_module_ms": 1000 * _load_time([module_path("thesis")]),
        "load_5000_line_module_ms": 1000 * _load_time([(big_module(5000), "big.mod")], repeat=2),
        "statements_per_s": statements_per_second(args.statements),
    }
    shares = [loop_share(p, args.loop_seconds, args.width) for p in ("thesis", "thesis-python")]
    print(f"RAPID interpreter on {platform.machine()} ({platform.processor() or 'cpu'}), Python {platform.python_version()}")
    print(f"  {'load the thesis module':40s} {rows['load_thesis_module_ms']:10.1f} ms")
    print(f"  {'load a 5,000-line module':40s} {rows['load_5000_line_module_ms']:10.1f} ms")
    print(f"  {'statements per second (tight loop)':40s} {rows['statements_per_s']:10.0f}")
    for s in shares:
        print(f"  {'program steps in a twin run, ' + s['program']:40s} {100 * s['share']:9.2f} %  "
              f"({s['program_s']:.3f} s of {s['wall_s']:.1f} s, {args.loop_seconds:g} s simulated at {args.width} px)")
    # both include the motion planning the moves ask for; the difference is the interpreter's own cost
    rows["interpreter_share"] = (shares[0]["program_s"] - shares[1]["program_s"]) / shares[0]["wall_s"]
    print(f"  {'the interpreter itself (difference)':40s} {100 * rows['interpreter_share']:9.2f} %  (aim: under 5 %)")
    mt = multitask(args.moves)
    print(f"  {'two tasks (motion + 4 ms logger)':40s} {mt['wall_per_simulated_s']:10.3f} s wall per simulated s "
          f"({mt['simulated_s']:.1f} s simulated, {mt['records_per_simulated_s']:.1f} log records per s)")
    am = ampe_example() if args.ampe else None
    if am is not None:
        print(f"  {'abb-motion-program-exec example':40s} {am['client_call_to_log_wall_s']:10.2f} s wall, client call "
              f"to log ({am['logged_controller_s']:.2f} s logged on the controller's clock, {am['log_rows']} rows)")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"machine": platform.platform(), **rows, "loop": shares, "multitask": mt,
                               "ampe": am}, indent=2))
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
