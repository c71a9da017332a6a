"""Bad modules never crash the interpreter: a corpus of malformed and hostile modules, each run by
`twin rapid run` in its own process (two at a time), gives a named load or run-time error on one line per
problem, within a bounded time, without a traceback, without writing outside its folder."""

from __future__ import annotations

import random
import resource
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

TIME_LIMIT_S = 60.0  # per case, wall clock (the slowest, the 10 MB file and the deep expression, take a few s)
RSS_LIMIT_MB = 1500


def m(body: str, data: str = "", routines: str = "") -> bytes:
    return f"MODULE Bad\n{data}\nPROC main()\n{body}\nENDPROC\n{routines}\nENDMODULE\n".encode()


THESIS = (Path(__file__).parents[3] / "controller" / "programs" / "rapid" / "thesis.mod").read_bytes()
rng = random.Random(12)

# name -> (module bytes, a text the error must contain); exit 1, but for a loop the --seconds bound stops (0)
ENDS_CLEANLY = {"an endless loop without a wait"}
CORPUS = {
    "empty file": (b"", "the file ends"),
    "only a comment": (b"! nothing here\n", "the file ends"),
    "truncated after the module name": (b"MODULE Bad\n", "missing ENDMODULE"),
    "truncated in a routine": (THESIS[: len(THESIS) // 2], "missing END"),
    "truncated in a statement": (b"MODULE Bad\nPROC main()\nVAR num x;\nx :=", "missing END"),
    "the thesis cut at every tenth": (THESIS[: len(THESIS) * 9 // 10], "missing END"),
    "missing ENDIF": (m("IF TRUE THEN\nTPWrite \"x\";"), "missing ENDIF for the IF of line 4"),
    "missing ENDWHILE": (m("WHILE TRUE DO\nWaitTime 1;"), "missing ENDWHILE"),
    "missing ENDFOR": (m("FOR i FROM 1 TO 2 DO\nWaitTime 1;"), "missing ENDFOR"),
    "missing ENDTEST": (m("TEST 1\nCASE 1: WaitTime 1;"), "missing ENDTEST"),
    "missing ENDPROC": (b"MODULE Bad\nPROC main()\nWaitTime 1;\nENDMODULE\n", "missing ENDPROC"),
    "missing ENDMODULE": (b"MODULE Bad\nPROC main()\nWaitTime 1;\nENDPROC\n", "missing ENDMODULE"),
    "ENDIF without IF": (m("ENDIF"), "ENDIF without an IF to close"),
    "ENDWHILE closes an IF": (m("IF TRUE THEN\nWaitTime 1;\nENDWHILE"), "the IF of line 4 is still open"),
    "unbalanced parenthesis": (m("VAR num x;\nx := (1 + 2;"), "unexpected"),
    "unbalanced bracket": (m("VAR pos p;\np := [1, 2, 3;"), "unexpected"),
    "random binary bytes": (bytes(rng.randrange(1, 256) for _ in range(4000)), "unexpected"),
    "NUL bytes": (b"MODULE Bad\x00\x00\nENDMODULE\n", "NUL bytes"),
    "UTF-16 text": ("MODULE Bad\nENDMODULE\n".encode("utf-16"), "NUL bytes"),
    "a 10 MB file": (b"MODULE Bad\n" + b"! padding padding padding padding padding padding padding\n" * 180000
                     + b"ENDMODULE\n", "at most"),
    "IFs nested 200 deep": (m("IF TRUE THEN\n" * 200 + "WaitTime 1;\n" + "ENDIF\n" * 200), "nested deeper than"),
    "parentheses 10000 deep": (m("VAR num x;\nx := " + "(" * 10000 + "1" + ")" * 10000 + ";"), "nested deeper than"),
    "an expression of 100000 terms": (m("VAR num x;\nx := " + " + ".join(["1"] * 100000) + ";"), "nests too deeply"),
    "unterminated string": (m('TPWrite "never ends;'), "unexpected"),
    "string longer than 80": (m('TPWrite "' + "x" * 81 + '";'), "at most 80 characters"),
    "a number with two points": (m("VAR num x;\nx := 1.2.3;"), "unexpected"),
    "a keyword as a name": (m("VAR num IF;"), "unexpected"),
    "unknown instruction": (m("MoveJJ p, v100, z5, tool0;"), "unknown instruction 'MoveJJ'"),
    "undeclared variable": (m("x := 1;"), "'x' is not declared"),
    "unknown data type": (m("VAR nmu x;"), "unknown data type 'nmu'"),
    "assigning a CONST": (m("three := 4;", data="CONST num three := 3;"), "is a constant"),
    "wrong argument type": (m("WaitTime \"long\";"), "is a num; this is a string"),
    "missing argument": (m("WaitTime;"), "the required argument Time"),
    "unknown optional argument": (m("WaitTime \\Forever, 1;"), "has no optional argument"),
    "the thesis's \\delim=": (m('VAR iodev f;\nVAR string s;\ns := ReadStr(f, \\delim=":");'), "missing ':='"),
    "a FUNC as an instruction": (m("Sqrt 4;"), "is a function"),
    "a PROC as a function": (m("VAR num x;\nx := WaitTime(1);"), "is an instruction"),
    "RETRY outside a handler": (m("RETRY;"), "only in an ERROR handler"),
    "GOTO a missing label": (m("GOTO nowhere;"), "no label nowhere"),
    "declared twice": (m("WaitTime 1;", data="VAR num a;\nVAR num a;"), "declared twice"),
    "no PROC main": (b"MODULE Bad\nPROC other()\nWaitTime 1;\nENDPROC\nENDMODULE\n", "ERR_REFUNKPRC"),
    "recursion without end": (m("Again;", routines="PROC Again()\nAgain;\nENDPROC"), "ERR_STACKOVERFLOW"),
    "a FUNC recursing without end": (m("VAR num x;\nx := F(1);", routines="FUNC num F(num n)\nRETURN F(n + 1);\nENDFUNC"),
                                     "ERR_STACKOVERFLOW"),
    "division by zero": (m('TPWrite "" \\Num:=1 / 0;'), "ERR_DIVZERO"),
    "an index out of bounds": (m('TPWrite "" \\Num:=a{4};', data="VAR num a{3};"), "ERR_OUTOFBND"),
    "a string grown past 80": (m('VAR string s := "x";\nWHILE TRUE DO s := s + s; ENDWHILE'), "ERR_STRTOOLONG"),
    "an endless loop without a wait": (m("VAR num i;\nWHILE TRUE DO i := i + 1; ENDWHILE"), "stopped after"),
    "an endless loop in a FUNC": (m("VAR num x;\nx := Spin();", routines="FUNC num Spin()\nWHILE TRUE DO ENDWHILE\n"
                                    "RETURN 0;\nENDFUNC"), "ERR_EXECPHR"),
    "WaitUntil never true": (m("WaitUntil FALSE \\MaxTime:=0.2;"), "ERR_WAIT_MAXTIME"),
    "a missing file": (m('VAR iodev f;\nOpen "HOME:/missing.txt", f \\Read;'), "ERR_FILEOPEN"),
    "a path out of the folder": (m('VAR iodev f;\nOpen "HOME:/../../escape.txt", f \\Write;'), "ERR_FILEACC"),
    "an absolute path": (m('RemoveFile "/etc/hostname";'), "ERR_FILEACC"),
    "MoveC to an orient of norm 0": (m("MoveC p, p, v100, z5, tool0;", data="VAR robtarget p;"), "ERR_ILLQUAT"),
    # issue 25: the constructs of other people's RAPID, used wrongly
    "a trap that waits": (m("CONNECT i WITH t;\nITimer \\Single, 0.05, i;\nWaitTime 1;", data="VAR intnum i;",
                            routines="TRAP t\nWaitTime 0.1;\nENDTRAP"), "ERR_TRAP_WAIT"),
    "an interrupt used before CONNECT": (m("ISleep i;", data="VAR intnum i;"), "ERR_UNKINO"),
    "CONNECT twice": (m("CONNECT i WITH t;\nCONNECT i WITH t;", data="VAR intnum i;",
                        routines="TRAP t\nENDTRAP"), "ERR_ALRDYCNT"),
    "CONNECT to a PROC": (m("CONNECT i WITH p;", data="VAR intnum i;", routines="PROC p()\nENDPROC"),
                          "not a TRAP"),
    "CONNECT a CONST": (m("CONNECT i WITH t;", data="CONST intnum i := 0;", routines="TRAP t\nENDTRAP"),
                        "ERR_CNTNOTVAR"),
    "a rawbytes read past its end": (m("VAR rawbytes r;\nVAR num x;\nPackRawBytes 1, r, 1 \\Float4;\n"
                                       "UnpackRawBytes r, 3, x \\Float4;"), "ERR_OUTOFBND"),
    "a rawbytes packed with two formats": (m("VAR rawbytes r;\nPackRawBytes 1, r, 1 \\Float4 \\Hex1;"),
                                           "exactly one of"),
    "a USINT of 300": (m("VAR rawbytes r;\nPackRawBytes 300, r, 1 \\IntX:=USINT;"), "outside USINT"),
    "a rawbytes packed after a gap": (m("VAR rawbytes r;\nPackRawBytes 1, r, 9 \\Float4;"), "leaves a gap"),
    "an ASCII length of 100": (m("VAR rawbytes r;\nVAR string s;\nPackRawBytes \"ab\", r, 1 \\ASCII;\n"
                                 "UnpackRawBytes r, 1, s \\ASCII:=100;"), "0 to 80"),
    "ReadRawBytes of a text file": (m('VAR iodev f;\nVAR rawbytes r;\nOpen "HOME:/events.log", f \\Read;\n'
                                      "ReadRawBytes f, r;"), "not opened \\Read\\Bin"),
    "a queue that does not exist": (m('VAR rmqslot s;\nRMQFindSlot s, "RMQ_nobody";'), "ERR_RMQ_NAME"),
    "RMQGetMessage outside a trap": (m("VAR rmqmessage msg;\nRMQGetMessage msg;"), "ERR_RMQ_INVALID"),
    "IRMQMessage without a queue": (m("VAR num x;\nCONNECT i WITH t;\nIRMQMessage x, i;", data="VAR intnum i;",
                                      routines="TRAP t\nENDTRAP"), "has no message queue"),
    "a signal no EIO.cfg configures": (m("SetDO do_nothing, 1;"), "ERR_SIG_NAME"),
    "ITimer of 0 s": (m("CONNECT i WITH t;\nITimer 0, i;", data="VAR intnum i;", routines="TRAP t\nENDTRAP"),
                      "must be > 0"),
    "GetTrapData outside a trap": (m("VAR trapdata d;\nGetTrapData d;"), "used in a TRAP"),
    "a late-bound call of nothing": (m('%"nowhere"%;'), "ERR_REFUNKPRC"),
    "a call to a module that is not loaded": (m("motion_program_absent_routine;"), "ERR_REFUNKPRC"),
    "MoveC on a line": (m("MoveJ p1, v1000, fine, tool0;\nMoveC p2, p3, v100, fine, tool0;",
                          data="CONST robtarget p1 := [[400,0,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n"
                               "CONST robtarget p2 := [[400,50,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];\n"
                               "CONST robtarget p3 := [[400,100,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];"),
                        "do not define a circle"),
    "MoveAbsJ with an external axis": (m("MoveAbsJ [[0,0,0,0,30,0],[45,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;"),
                                       "ERR_EXTAX"),
    "WaitSyncTask with a task that is not there": (m("WaitSyncTask s, l;", data='VAR syncident s;\n'
                                                     'PERS tasks l{2} := [["T_ROB1"],["T_ROB9"]];'), "ERR_TASKNAME"),
    "CJointT of another task": (m('VAR jointtarget j;\nj := CJointT(\\TaskName:="T_ROB9");'), "ERR_TASKNAME"),
    "an ALIAS of no type": (b"MODULE Bad\nALIAS nothing level;\nPROC main()\nENDPROC\nENDMODULE\n",
                            "is not a data type"),
    "BookErrNo past 90": (m("FOR i FROM 1 TO 91 DO\nBookErrNo e;\nENDFOR", data="VAR errnum e;"),
                          "ERR_ERRNO_BOOKED"),
}


def _limit():
    resource.setrlimit(resource.RLIMIT_CPU, (int(TIME_LIMIT_S), int(TIME_LIMIT_S) + 5))


def _run_case(name: str, tmp: Path):
    data, _ = CORPUS[name]
    d = tmp / name.replace(" ", "_").replace("'", "").replace("\\", "")
    d.mkdir()
    (d / "home").mkdir()
    mod = d / "case.mod"
    mod.write_bytes(data)
    t0 = time.monotonic()
    try:
        r = subprocess.run([sys.executable, "-m", "twin.cli", "rapid", "run", str(mod), "--dir", str(d / "home"),
                            "--seconds", "3"], capture_output=True, text=True, timeout=TIME_LIMIT_S,
                           preexec_fn=_limit, errors="replace")
    except subprocess.TimeoutExpired:
        return name, None, "", f"no answer within {TIME_LIMIT_S} s", time.monotonic() - t0, d
    return name, r.returncode, r.stdout, r.stderr, time.monotonic() - t0, d


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("malformed")
    # four at a time: a case is mostly its program waiting out the 3 s window (WaitTime), not computing
    with ThreadPoolExecutor(max_workers=4) as pool:
        out = list(pool.map(lambda n: _run_case(n, tmp), sorted(CORPUS)))
    return {r[0]: r[1:] for r in out}


def test_the_corpus_is_large_enough():
    assert len(CORPUS) >= 40


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_a_bad_module_gives_a_named_error(results, name):
    code, out, err, seconds, d = results[name]
    _, expect = CORPUS[name]
    assert code == (0 if name in ENDS_CLEANLY else 1), f"{name}: exit {code}: {err[-500:]}"
    assert "Traceback" not in err and "Traceback" not in out, err[-2000:]
    assert expect in err, f"{name}: {err[-800:]}"
    assert seconds < TIME_LIMIT_S
    assert sorted(p.name for p in d.iterdir()) == ["case.mod", "home"], "nothing written beside the folder"
    assert {p.name for p in (d / "home").iterdir()} <= {"events.log"}


def test_memory_stays_bounded(results):
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    assert peak_mb < RSS_LIMIT_MB, f"a case took {peak_mb:.0f} MB"
