"""The second client of other people's kind: a plain socket server in RAPID, as open integrations ship them (a
text protocol over SocketAccept/SocketReceive in the motion task, a logger task streaming the joints on a
second port), written here as a test system folder, driven over real sockets by a Python client of its
protocol while the system runs on the wall clock.

Protocol (one command per message, one answer each): ``PING`` -> ``PONG``; ``MOVE x y z`` (mm, base) -> ``DONE``
when the robot is there, ``ERR reach`` when it cannot be; ``QUIT`` -> ``BYE`` and the task ends. The logger
sends ``j1,...,j6;`` (degrees, 4 decimals) every 50 ms.
"""

from __future__ import annotations

import socket
import threading

import numpy as np

from tests.controller.rapid.test_sockets import _free_port
from tests.controller.rapid.test_tasks_and_interrupts import make_system
from tests.controller.waiting import connect_when_listening, wait_for

BOUND_S = 60.0  # a bound on a hang only

SERVER = """
MODULE server
  VAR socketdev srv;
  VAR socketdev cli;
  VAR string cmd;
  VAR bool go := TRUE;
  PROC main()
    SocketCreate srv;
    SocketBind srv, "127.0.0.1", cmd_port;
    SocketListen srv;
    SocketAccept srv, cli \\Time:=60;
    WHILE go DO
      SocketReceive cli \\Str:=cmd \\Time:=60;
      handle;
    ENDWHILE
    SocketClose cli;
    SocketClose srv;
  ENDPROC
  PROC handle()
    VAR num v{3};
    VAR num at := 6;
    VAR num sp;
    VAR robtarget p := [[0,0,0],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
    IF cmd = "PING" THEN
      SocketSend cli \\Str:="PONG";
    ELSEIF cmd = "QUIT" THEN
      go := FALSE;
      SocketSend cli \\Str:="BYE";
    ELSEIF StrPart(cmd, 1, 5) = "MOVE " THEN
      FOR i FROM 1 TO 3 DO
        sp := StrFind(cmd, at, " ");
        IF NOT StrToVal(StrPart(cmd, at, sp - at), v{i}) THEN
          SocketSend cli \\Str:="ERR syntax";
          RETURN;
        ENDIF
        at := sp + 1;
      ENDFOR
      p.trans := [v{1}, v{2}, v{3}];
      MoveL p, v1000, fine, tool0;
      SocketSend cli \\Str:="DONE";
    ELSE
      SocketSend cli \\Str:="ERR unknown";
    ENDIF
  ERROR
    IF ERRNO = ERR_OUTSIDE_REACH OR ERRNO = ERR_ROBLIMIT OR ERRNO = ERR_WORLDZONE THEN
      SocketSend cli \\Str:="ERR reach";
      RETURN;
    ENDIF
  ENDPROC
ENDMODULE
"""

LOGGER = """
MODULE logger
  VAR socketdev srv;
  VAR socketdev cli;
  PROC log_main()
    VAR jointtarget j;
    SocketCreate srv;
    SocketBind srv, "127.0.0.1", log_port;
    SocketListen srv;
    SocketAccept srv, cli \\Time:=60;
    WHILE TRUE DO
      j := CJointT(\\TaskName:="T_ROB1");
      SocketSend cli \\Str:=NumToStr(j.robax.rax_1, 4) + "," + NumToStr(j.robax.rax_2, 4) + "," +
        NumToStr(j.robax.rax_3, 4) + "," + NumToStr(j.robax.rax_4, 4) + "," + NumToStr(j.robax.rax_5, 4) + ";";
      SocketSend cli \\Str:=NumToStr(j.robax.rax_6, 4) + ";";
      WaitTime 0.05;
    ENDWHILE
  ENDPROC
ENDMODULE
"""


def _connect(port: int) -> socket.socket:
    return connect_when_listening(port, BOUND_S, f"the RAPID server on port {port}")


def test_a_socket_server_module_and_its_logger_task_serve_a_python_client(tmp_path):
    from controller.irc5 import IRC5
    from controller.irc5.drivers import run_system_wall
    from controller.irc5.system import System, load_system
    from controller.kinematics import Kinematics
    from controller.rapid.lang.interp import Mounts

    cmd_port, log_port = _free_port(), _free_port()
    shared = f"MODULE ports(SYSMODULE)\n  CONST num cmd_port := {cmd_port};\n  CONST num log_port := {log_port};\nENDMODULE\n"
    tasks = ('      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n\n'
             '      -Name "logger" -Type "SEMISTATIC" -Entry "log_main"\n')
    mods = ('      -File "HOME:/ports.sys" -Shared\n\n      -File "HOME:/server.mod" -Task "T_ROB1"\n\n'
            '      -File "HOME:/logger.mod" -Task "logger"\n')
    folder = make_system(tmp_path, tasks, mods, {"ports.sys": shared, "server.mod": SERVER, "logger.mod": LOGGER})
    cfg = load_system(folder)
    c = IRC5()
    system = System(cfg, c, Mounts({"HOME:": cfg.home}))
    system.cycle = "once"
    ended: list = []
    runner = threading.Thread(target=lambda: ended.append(run_system_wall(system, seconds=BOUND_S, start=True)),
                              daemon=True)
    runner.start()
    cmd, log = _connect(cmd_port), _connect(log_port)
    try:
        def ask(text: str) -> str:
            cmd.sendall(text.encode())
            cmd.settimeout(BOUND_S)
            return cmd.recv(100).decode()

        assert ask("PING") == "PONG"
        assert ask("MOVE 400 50 300") == "DONE"
        assert ask("MOVE 3000 0 300") == "ERR reach", "an unreachable target is the protocol's error"
        assert ask("PING") == "PONG", "the server goes on after the error"
        # the logger's stream (on its own port, from its own task) shows the robot at the target
        kin = Kinematics()
        buf = ""

        def at_target():
            nonlocal buf
            log.settimeout(BOUND_S)
            buf += log.recv(4096).decode()
            records = [r for r in buf.replace(";", ",").split(",") if r.strip()]
            rows = [records[i:i + 6] for i in range(0, len(records) - 5, 6)]
            for row in rows[-5:]:
                q = np.radians([float(x) for x in row])
                if np.linalg.norm(np.array(kin.forward(q).translation) * 1000 - [400, 50, 300]) < 0.05:
                    return True
            return False
        wait_for(at_target, BOUND_S, "the logger's joints at the target")
        assert ask("QUIT") == "BYE"
    finally:
        cmd.close()
        log.close()
    runner.join(BOUND_S)
    assert ended == ["the normal tasks ended"], ended
    assert system.run("T_ROB1").fault is None and system.run("logger").state == "running"
    system.close()
