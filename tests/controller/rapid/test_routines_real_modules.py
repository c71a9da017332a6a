"""The predefined routines public modules use, each against the reference manual's documented behaviour: strings
(StrMatch, StrMemb, StrOrder, StrMap, StrFormat, NumToStr \\Exp, DecToHex/HexToDec), time (CDate, CTime),
frames (OrientZYX/EulerZYX against scipy's rotations, PoseMult/PoseInv/PoseVect against pinocchio), I/O on the
path (TriggIO at its distance), PulseDO and WaitDO, late-bound calls, and rawbytes over a real socket."""

from __future__ import annotations

import re
import socket
import struct
import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.controller.rapid.helpers import module, run_module
from tests.controller.rapid.test_sockets import _free_port
from tests.controller.rapid.test_tasks_and_interrupts import make_system, run_system


@pytest.mark.parametrize("expr, want", [
    ('StrMatch("motion_program_p3.bin", 1, "_p")', "7"),
    ('StrMatch("motion_program_p3.bin", 8, "_p")', "15"),
    ('StrMatch("abc", 1, "x")', "4"),  # StrLen + 1 when the pattern is not there
    ('StrMatch("a.b.c", 3, ".")', "4"),
    ('StrMemb("IRB120", 4, STR_DIGIT)', "TRUE"),
    ('StrMemb("IRB120", 1, STR_DIGIT)', "FALSE"),
    ('StrOrder("FIRST", "SECOND", STR_UPPER)', "TRUE"),
    ('StrOrder("b", "a", STR_LOWER)', "FALSE"),
    ('StrMap("Robot", STR_LOWER, STR_UPPER)', "ROBOT"),
    ('StrFormat("motion_program_p{1}.bin" \\Arg1:=NumToStr(2, 0))', "motion_program_p2.bin"),
    ('StrFormat("{2}-{1}" \\Arg1:="a" \\Arg2:="b")', "b-a"),
    ('NumToStr(1234.5, 2 \\Exp)', "1.23E+3"),
    ('DecToHex("255")', "FF"),
    ('HexToDec("1F")', "31"),
])
def test_string_functions(tmp_path, expr, want):
    out, _ = run_module(module(f"TPWrite \"\" + ValToStr({expr});"), tmp_path)
    assert len(out) == 1 and out[0] in (want, f'"{want}"'), out  # ValToStr quotes a string


def test_cdate_and_ctime_are_the_hosts_date_and_time(tmp_path):
    out, _ = run_module(module('TPWrite CDate() + " " + CTime();'), tmp_path)
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2} \d{2}:\d{2}:\d{2}", out[0]), out


@pytest.mark.parametrize("z, y, x", [(30, 0, 0), (10, 20, 30), (-45, 60, -15), (170, -5, 80)])
def test_orientzyx_and_eulerzyx_against_scipy(tmp_path, z, y, x):
    text = module(f"""VAR orient o;
o := OrientZYX({z}, {y}, {x});
TPWrite "" \\Num:=o.q1;
TPWrite "" \\Num:=o.q2;
TPWrite "" \\Num:=o.q3;
TPWrite "" \\Num:=o.q4;
TPWrite "" \\Num:=EulerZYX(\\Z, o);
TPWrite "" \\Num:=EulerZYX(\\Y, o);
TPWrite "" \\Num:=EulerZYX(\\X, o);""")
    out, _ = run_module(text, tmp_path)
    q = np.array([float(v) for v in out[:4]])
    want = Rotation.from_euler("ZYX", [z, y, x], degrees=True).as_quat(scalar_first=True)
    want = want if want[0] >= 0 else -want
    assert np.allclose(q, want, atol=2e-6), (q, want)
    assert np.allclose([float(v) for v in out[4:]], [z, y, x], atol=1e-3)


def test_pose_functions_against_pinocchio(tmp_path):
    import pinocchio as pin

    text = module("""VAR pose a := [[100, 20, -30], [0.8660254, 0, 0.5, 0]];
VAR pose b := [[5, 6, 7], [0.7071068, 0.7071068, 0, 0]];
VAR pose c;
VAR pos p;
c := PoseMult(a, PoseInv(b));
p := PoseVect(c, [1, 2, 3]);
TPWrite "" \\Pos:=p;""")
    out, _ = run_module(text, tmp_path)
    got = np.array([float(v) for v in re.findall(r"-?[\d.]+(?:e-?\d+)?", out[0])])

    def se3(t, q):
        return pin.SE3(pin.Quaternion(*q).normalized().toRotationMatrix(), np.array(t, float))
    a, b = se3([100, 20, -30], [0.8660254, 0, 0.5, 0]), se3([5, 6, 7], [0.7071068, 0.7071068, 0, 0])
    want = (a * b.inverse()).act(np.array([1.0, 2.0, 3.0]))
    assert np.allclose(got, want, atol=1e-3), (got, want)


def test_a_late_bound_call_finds_its_procedure_by_name(tmp_path):
    text = module('FOR i FROM 1 TO 2 DO\n%"step" + NumToStr(i, 0)%;\nENDFOR',
                  routines='PROC step1()\nTPWrite "one";\nENDPROC\nPROC step2()\nTPWrite "two";\nENDPROC')
    out, _ = run_module(text, tmp_path)
    assert out == ["one", "two"]


ONE_TASK = '      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n'


def test_triggio_sets_its_output_where_the_tcp_passes_its_distance(tmp_path):
    text = module("""VAR triggdata at_50;
VAR intnum seen;
CONNECT seen WITH on_set;
ISignalDO flag, 1, seen;
MoveL p0, v1000, fine, tool0;
TriggIO at_50, 50 \\Start \\DOp:=flag, 1;
ClkStart c;
TriggL p1, v100, at_50, fine, tool0;
TPWrite "flag " \\Num:=DOutput(flag);""", data="VAR clock c;\n"
        "CONST robtarget p0 := [[400,0,300],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n"
        "CONST robtarget p1 := [[400,200,300],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];",
        routines='TRAP on_set\nTPWrite "set at y " \\Num:=Round(CRobT(\\Tool:=tool0 \\WObj:=wobj0).trans.y);\nENDTRAP')
    folder = make_system(tmp_path, ONE_TASK, '      -File "HOME:/t.mod" -Task "T_ROB1"\n', {"t.mod": text},
                         signals='      -Name "flag" -SignalType "DO"\n')
    out, _, _ = run_system(folder)
    assert out[-1] == "flag 1" and len(out) == 2, out
    y = float(out[0].split()[-1])
    assert y == pytest.approx(50.0, abs=2.0), f"the output was set 50 mm along the path from the start: {out}"


def test_pulsedo_and_waitdo(tmp_path):
    text = module("""ClkStart c;
PulseDO \\PLength:=0.5, pulse;
TPWrite "during " \\Num:=DOutput(pulse);
WaitDO pulse, 0;
TPWrite "after " \\Num:=Round(ClkRead(c) \\Dec:=2);""", data="VAR clock c;")
    folder = make_system(tmp_path, ONE_TASK, '      -File "HOME:/t.mod" -Task "T_ROB1"\n', {"t.mod": text},
                         signals='      -Name "pulse" -SignalType "DO"\n')
    out, _, _ = run_system(folder)
    assert out[0] == "during 1" and float(out[1].split()[-1]) == pytest.approx(0.5, abs=0.01), out


def test_rawbytes_over_a_real_socket(tmp_path):
    port = _free_port()
    got: list = []

    def peer():
        with socket.create_server(("127.0.0.1", port)) as srv:
            srv.settimeout(30)
            conn, _ = srv.accept()
            with conn:
                conn.settimeout(30)
                got.append(conn.recv(64))
                conn.sendall(struct.pack(">hf", -300, 0.5))
    t = threading.Thread(target=peer, daemon=True)
    t.start()
    text = module(f"""VAR socketdev s;
VAR rawbytes out;
VAR rawbytes back;
VAR num a;
VAR num b;
PackRawBytes 513, out \\Network, 1 \\IntX:=UINT;
PackRawBytes 2.25, out, 3 \\Float4;
SocketCreate s;
SocketConnect s, "127.0.0.1", {port} \\Time:=20;
SocketSend s \\RawData:=out;
SocketReceive s \\RawData:=back \\ReadNoOfBytes:=6 \\Time:=20;
UnpackRawBytes back \\Network, 1, a \\IntX:=INT;
UnpackRawBytes back \\Network, 3, b \\Float4;
TPWrite "" \\Num:=a + b;
SocketClose s;""")
    from controller.irc5 import run_wall
    from controller.irc5 import IRC5
    from controller.programs.modules import mounts_for
    from controller.rapid.lang.interp import bind, load

    prog = load([(text, "t.mod")])
    c = IRC5()
    out: list[str] = []
    task = bind(prog, c, mounts_for(tmp_path), out=out)
    run_wall(c, task.run(), seconds=60)
    task.close()
    t.join(30)
    assert got == [struct.pack(">H", 513) + struct.pack("<f", 2.25)]
    assert out == ["-299.5"], (out, c.fault)
