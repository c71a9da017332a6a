"""Issue 35: a module nobody here wrote, run safely — numbers as RAPID has them (item 2), the interpreter's own
stack guard (item 5), the socket frame's partial line bounded (item 4), the CFG files' numbers and widths (items 2
and 3). Every case ends in a load error at its line or in a RAPID error the module's ERROR handler takes, never in a
Python exception."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from controller.irc5.system import load_system
from controller.rapid.lang.errors import ERR_NUMBERS
from controller.rapid.lang.interp import load
from controller.rapid.lang.parser import LoadError
from controller.transport.sockets import free_port
from tests.controller.rapid.helpers import module, run_module
from tests.controller.test_socket_frames import _connect
from tests.controller.waiting import wait_for

ROOT = Path(__file__).resolve().parents[3]
GUARD_S = 60.0  # hang guards only

HANDLER = '  ERROR\n    TPWrite "handled " + ValToStr(ERRNO);\n    TRYNEXT;\n'


def handled(body: str, data: str = "", routines: str = "") -> str:
    """A module whose main runs ``body`` and reports every error it meets by number, going on with the next."""
    return f"MODULE T\n{data}\nPROC main()\n{body}\n  TPWrite \"end\";\n{HANDLER}ENDPROC\n{routines}\nENDMODULE\n"


def errno(name: str) -> str:
    return f"handled {ERR_NUMBERS[name.lower()]}"


@pytest.mark.parametrize("data, body", [
    ("VAR num a{1E400};", ""),
    ("VAR num a{3};", "a{1E400} := 1;"),
    ("VAR num x;", "x := 7 DIV 1E400;"),
    ("VAR num x;", "x := Round(1.5 \\Dec:=1E400);"),
    ("VAR string s;", 's := StrPart("abc", 1E400, 1);'),
    ("", 'TPWrite "x", \\Num:=-1E400;'),
    ("VAR socketdev d;", 'SocketConnect d, "127.0.0.1", 1E400;'),
    ("CONST num big := 4E38;", ""),
])
def test_a_number_beyond_the_num_range_is_a_load_error_at_its_line_and_column(data, body):
    text = module(body, data)
    with pytest.raises(LoadError) as exc:
        load([(text, "t.mod")])
    d = exc.value.diagnostics[0]
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if "E400" in ln or "4E38" in ln)
    assert d.line == line and d.col > 1 and "num range" in d.message


def test_numbers_at_the_edge_of_the_range_give_rapid_errors_the_handler_takes(tmp_path):
    big = "3E38"
    body = f"""
    x := Exp(1000);
    x := Pow(10, 300);
    x := Round(1.5 \\Dec:={big});
    s := StrPart("abc", {big}, 1);
    x := {big} * 10;
    ok := StrToVal("[1E400,0,0]", p);
    TPWrite "pos " + ValToStr(ok);
    ok := StrToVal("1E400", x);
    TPWrite "num " + ValToStr(ok);
    x := Sqrt(-1);
    TPWrite "big", \\Num:={big};
    """
    text = handled(body, "VAR num x;\nVAR string s;\nVAR pos p;\nVAR bool ok;")
    out, c = run_module(text, tmp_path)
    assert out[-1] == "end" and c.fault is None, out
    assert out.count(errno("ERR_OVERFLOW")) == 4, out  # Exp, Pow, Round's \Dec, the product
    assert out.count(errno("ERR_OUTOFBND")) == 1, out  # StrPart from 3E38
    assert "pos FALSE" in out and "num FALSE" in out
    assert sum(ln.startswith("handled ") for ln in out) == 6, out  # and Sqrt(-1)
    assert any(ln.startswith("big3") for ln in out), out


def test_a_socket_port_far_out_of_range_is_a_rapid_error(tmp_path):
    text = handled('SocketCreate d;\nSocketConnect d, "127.0.0.1", 3E38 \\Time:=1;', "VAR socketdev d;")
    out, c = run_module(text, tmp_path)
    assert out[-1] == "end" and c.fault is None, out
    assert out[0].startswith("handled "), out


def test_recursion_nested_in_expressions_is_the_interpreters_stack_overflow_not_pythons(tmp_path):
    terms = "+".join(["f(n-1)"] + ["f(-1)"] * 9)
    routines = f"FUNC num f(num n)\n  IF n <= 0 RETURN 0;\n  RETURN {terms};\nENDFUNC\n"
    text = handled('TPWrite "r", \\Num:=f(95);', routines=routines)
    out, c = run_module(text, tmp_path)
    assert out == [errno("ERR_STACKOVERFLOW"), "end"], out
    # a shallow call of the same FUNC still runs: the guard looks at the host's stack, not at the call's shape
    text = handled('TPWrite "r", \\Num:=f(3);', routines=routines)
    out, _ = run_module(text, tmp_path)
    assert out == ["r0", "end"], out


SYS = ('SYS:CFG_1.0:6:0::\n#\nCAB_TASK_MODULES:\n\n      -File "HOME:/a.mod" -Task "T_ROB1"\n'
       '#\nCAB_TASKS:\n\n      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n')


@pytest.mark.parametrize("signal_line, what", [
    ('-Name "gi1" -SignalType "GI" -DeviceMap "0-4000000000"', "32 bits"),
    ('-Name "go1" -SignalType "GO" -DeviceMap "0-99999999999999999999999"', "32 bits"),
    ('-Name "do1" -SignalType "DO" -Default 1e999', "finite number"),
    ('-Name "ao1" -SignalType "AO" -MaxLog 1e999', "finite number"),
])
def test_a_cfg_number_that_is_not_finite_or_a_group_too_wide_is_a_named_load_error(tmp_path, signal_line, what):
    (tmp_path / "HOME").mkdir()
    (tmp_path / "HOME" / "a.mod").write_text("MODULE a\n  PROC main()\n  ENDPROC\nENDMODULE\n")
    (tmp_path / "SYS.cfg").write_text(SYS)
    (tmp_path / "EIO.cfg").write_text(f"EIO:CFG_1.0:6:1::\n#\nEIO_SIGNAL:\n\n      {signal_line}\n")
    with pytest.raises(LoadError) as exc:
        load_system(tmp_path)
    assert what in str(exc.value) and "EIO.cfg:5" in str(exc.value.diagnostics[0])
    r = subprocess.run([sys.executable, "-m", "twin.cli", "rapid", "check", "--system", str(tmp_path)],
                       capture_output=True, text=True, cwd=ROOT, timeout=GUARD_S)
    assert r.returncode == 1 and "Traceback" not in r.stdout + r.stderr and what in r.stdout


def test_a_socket_line_without_a_line_feed_is_read_in_linear_time(tmp_path):
    """3.2 MB with no line feed on one connection, then a frame on the next: the module drops the long line (as
    before) and acknowledges the frame. The consumer kept every byte of a partial line and searched it all again for each 80 characters (1.6 MB
    took 20 s, 3.2 MB over a minute); the part it keeps is bounded now, so the whole takes a few seconds."""
    port = free_port()
    with open(tmp_path / "out.txt", "w") as o, open(tmp_path / "err.txt", "w") as e:  # files: a pipe would fill
        proc = subprocess.Popen([sys.executable, "-m", "twin.cli", "consumer", "--dir", str(tmp_path), "--transport",
                                 "socket", "--socket-port", str(port), "--at-home", "--seconds", "600"],
                                stdout=o, stderr=e, text=True, cwd=ROOT)
    try:
        s = _connect(port, proc)
        s.settimeout(GUARD_S)
        s.sendall(b"1" * 3_200_000)  # the kernel's buffers hold a part; the rest goes as the module reads
        s.close()
        log = tmp_path / "events.log"
        # read to its end and the close seen: a hang guard of GUARD_S, where linear time is a few seconds
        wait_for(lambda: log.exists() and "Socket connection closed" in log.read_text(), GUARD_S, "the flood read")
        s = _connect(port, proc)
        s.settimeout(GUARD_S)
        s.sendall(b"0:0:4\n")
        assert s.recv(16) == b"ACK"
        s.close()
        wait_for(lambda: log.read_text().count("Socket connection closed") == 2, GUARD_S, "the second close")
        proc.send_signal(signal.SIGINT)
        proc.wait(GUARD_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    out, err = (tmp_path / "out.txt").read_text(), (tmp_path / "err.txt").read_text()
    assert "Traceback" not in err
    summary = next(ln for ln in out.splitlines() if " frame(s), " in ln)
    assert summary.startswith("1 frame(s), 2 move(s)"), out


def test_an_array_beyond_the_data_budget_is_a_load_error_or_a_rapid_error_never_gigabytes(tmp_path):
    text = module("", "VAR num big{3000,3000,3000};")
    with pytest.raises(LoadError) as exc:
        load([(text, "t.mod")])
    assert "27000000000 elements" in str(exc.value) and "at most" in str(exc.value)
    # sizes given by a name are known only when declared: a RAPID error the handler takes, before anything is built
    text = handled("  TPWrite \"in\";\n  Grow;", "CONST num n := 3000;",
                   routines="PROC Grow()\n  VAR num big{n, n, n};\n  TPWrite \"built\";\nENDPROC\n")
    out, c = run_module(text, tmp_path)
    assert out == ["in", errno("ERR_ARRAY_SIZE"), "end"], out


def test_closed_files_and_sockets_are_freed_and_open_ones_are_bounded(tmp_path):
    body = """
    FOR i FROM 1 TO 2000 DO
      Open "HOME:" \\File:="log.txt", f \\Append;
      Write f, "cycle";
      Close f;
      SocketCreate s;
      SocketClose s;
    ENDFOR
    TPWrite "cycled";
    FOR i FROM 1 TO 100 DO
      Open "HOME:" \\File:="log.txt", files{i} \\Append;
    ENDFOR
    FOR i FROM 1 TO 100 DO
      SocketCreate socks{i};
    ENDFOR
    """
    text = handled(body, "VAR iodev f;\nVAR socketdev s;\nVAR iodev files{100};\nVAR socketdev socks{100};")
    out, c, task = run_module(text, tmp_path, until=600, keep=True)
    try:
        assert out[0] == "cycled" and out[-1] == "end" and c.fault is None, out[:3]
        # 2000 pairs closed: nothing of them held; then the 65th file and the 65th socket are refused
        assert out.count(errno("ERR_FILEOPEN")) == 100 - 64 and out.count(errno("ERR_SOCK_UNSPEC")) == 100 - 64, out
        assert len(task.open_objects) == 128
    finally:
        task.close()
    assert (tmp_path / "log.txt").read_text().count("cycle") == 2000


def _bound(task) -> list:
    from controller.rapid.lang.builtins.sockets import SocketState

    return [o.sock.getsockname() for o in task.open_objects if isinstance(o, SocketState) and o.sock.fileno() >= 0]


def test_a_modules_network_is_the_loopback_unless_the_user_allows_more(tmp_path):
    body = f"""
    SocketCreate srv;
    SocketBind srv, "0.0.0.0", {free_port()};
    TPWrite "bound";
    SocketCreate out;
    SocketConnect out, "10.1.2.3", 80 \\Time:=1;
    SocketConnect out, "example.invalid", 80 \\Time:=1;
    SocketConnect out, "127.0.0.1\\00", 80 \\Time:=1;
    SocketCreate other;
    SocketBind other, "192.168.125.1", {free_port()};
    """
    out, c, task = run_module(handled(body, "VAR socketdev srv;\nVAR socketdev out;\nVAR socketdev other;"), tmp_path, until=60,
                              keep=True)
    try:
        assert out[0] == "bound" and out[-1] == "end" and c.fault is None, out
        # 0.0.0.0 (every interface) is bound on the loopback alone; the rest are refused before any packet or DNS
        assert [a[0] for a in _bound(task)][:1] == ["127.0.0.1"]
        assert out.count(errno("ERR_SOCK_UNSPEC")) == 4, out
    finally:
        task.close()
    out, c, task = run_module(handled(f'SocketCreate srv;\nSocketBind srv, "0.0.0.0", {free_port()};',
                                      "VAR socketdev srv;"), tmp_path, keep=True, networks=("127.0.0.0/8", "0.0.0.0/0"))
    try:
        assert out == ["end"] and [a[0] for a in _bound(task)] == ["0.0.0.0"], out  # allowed: every interface
    finally:
        task.close()


def test_the_network_option_takes_a_cidr_or_says_what_it_takes(tmp_path):
    r = subprocess.run([sys.executable, "-m", "twin.cli", "rapid", "run", "--network", "10.0.0.0/33", "thesis"],
                       capture_output=True, text=True, cwd=ROOT, timeout=GUARD_S)
    assert r.returncode != 0 and "Traceback" not in r.stderr and "IPv4 network" in r.stderr


def test_writes_are_charged_to_the_devices_quota_and_binary_reads_to_the_tasks(tmp_path, monkeypatch):
    from controller.irc5 import files as F

    monkeypatch.setattr(F, "DEVICE_QUOTA_BYTES", 200_000)
    (tmp_path / "other.txt").write_bytes(b"o" * 50_000)  # already on the device: counted
    body = """
    Open "HOME:" \\File:="big.bin", f \\Write \\Bin;
    FOR i FROM 1 TO 3000 DO
      WriteStrBin f, "0123456789012345678901234567890123456789012345678901234567890123456789012345678";
      n := n + 1;
    ENDFOR
    Close f;
    TPWrite "wrote", \\Num:=n;
    """
    out, c = run_module(handled(body, "VAR iodev f;\nVAR num n;"), tmp_path)
    assert c.fault is None and out[-1] == "end", out
    assert errno("ERR_FILEACC") in out, out  # the quota came before the 3000th line (237 kB)
    size = (tmp_path / "big.bin").stat().st_size
    assert size + 50_000 <= 200_000 and size >= 100_000, size
    monkeypatch.setattr(F, "MAX_BIN_BYTES", 100_000)
    (tmp_path / "a.bin").write_bytes(b"a" * 60_000)
    (tmp_path / "b.bin").write_bytes(b"b" * 60_000)
    body = 'Open "HOME:" \\File:="a.bin", g \\Read \\Bin;\nOpen "HOME:" \\File:="b.bin", h \\Read \\Bin;'
    out, c = run_module(handled(body, "VAR iodev g;\nVAR iodev h;"), tmp_path)
    assert out == [errno("ERR_FILEOPEN"), "end"], out  # 120 kB held at once: the second is refused


def test_the_event_log_and_the_interrupt_queue_are_bounded(tmp_path, monkeypatch):
    """A module that writes an event every cycle, and timers that fire while interrupts are disabled: the events
    kept in memory and the interrupts waiting are bounded, the oldest events dropped, the lost interrupts named."""
    from controller.irc5 import events as E
    from controller.rapid.lang.builtins import interrupts as I

    monkeypatch.setattr(E, "MAX_EVENTS_KEPT", 100)
    monkeypatch.setattr(I, "MAX_PENDING", 20)
    body = """
    CONNECT t1 WITH tick;
    ITimer 0.01, t1;
    IDisable;
    FOR i FROM 1 TO 500 DO
      ErrWrite \\W, "each cycle", "a log line";
      WaitTime 0.01;
    ENDFOR
    TPWrite "looped";
    IEnable;
    WaitTime 0.1;
    TPWrite "traps", \\Num:=hits;
    """
    text = handled(body, "VAR intnum t1;\nVAR num hits;", routines="TRAP tick\n  hits := hits + 1;\nENDTRAP\n")
    seen = []
    out, c, task = run_module(text, tmp_path, until=60, keep=True, listen=lambda ev: seen.append(ev.title))
    task.close()
    assert c.fault is None and "looped" in out and out[-1] == "end", out
    assert c.events.total > 500 and len(c.events.events) <= 200 and c.events.dropped >= 300
    assert [e.seq for e in c.events.since(c.events.total - 3)] == [c.events.total - 2, c.events.total - 1, c.events.total]
    assert task.irq.lost > 0 and "Interrupt queue full" in seen
    traps = next(ln for ln in out if ln.startswith("traps"))
    assert 20 <= float(traps[len("traps"):]) <= 40, traps  # the 20 queued, then the timer's own while enabled


def test_the_hosts_descriptors_exhausted_are_a_rapid_error_not_the_end_of_the_run(tmp_path):
    """`twin rapid run` under a descriptor limit below the task's own bound of 64 sockets: the host's EMFILE is
    ERR_SOCK_UNSPEC, which the module's handler takes; the run ends as the program does, in one piece."""
    import resource

    mod = tmp_path / "many.mod"
    mod.write_text(handled("FOR i FROM 1 TO 60 DO\n  SocketCreate socks{i};\nENDFOR\nTPWrite \"made\";",
                           "VAR socketdev socks{60};"))

    def limit():
        resource.setrlimit(resource.RLIMIT_NOFILE, (48, 48))

    r = subprocess.run([sys.executable, "-m", "twin.cli", "rapid", "run", str(mod), "--dir", str(tmp_path / "run")],
                       capture_output=True, text=True, cwd=ROOT, timeout=GUARD_S, preexec_fn=limit)
    lines = r.stdout.splitlines()
    assert "Traceback" not in r.stderr, r.stderr[-800:]
    assert "made" in lines and "end" in lines and errno("ERR_SOCK_UNSPEC") in lines, r.stdout[-500:]


def test_strtoval_of_an_aggregate_nested_too_deep_is_false(tmp_path):
    out, c = run_module(handled('ok := StrToVal("' + "[" * 70 + '", p);\nTPWrite "ok " + ValToStr(ok);',
                                "VAR pos p;\nVAR bool ok;"), tmp_path)
    assert out == ["ok FALSE", "end"] and c.fault is None, out
