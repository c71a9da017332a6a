"""Issue 36, item 3 (a first step): the syntax of the field's RAPID files — the ``%%%`` file header RobotStudio and
controller backups write before MODULE (``VERSION:1``, ``LANGUAGE:ENGLISH``) loads, and every line and column
after it is where the file has it."""

from __future__ import annotations

import pytest

from controller.rapid.lang.interp import load
from controller.rapid.lang.parser import LoadError, strip_file_header
from tests.controller.rapid.helpers import run_module

HEADER = "%%%\n  VERSION:1\n  LANGUAGE:ENGLISH\n%%%\n\n"
BODY = 'MODULE hdr\n  PROC main()\n    TPWrite "with a header";\n  ENDPROC\nENDMODULE\n'


@pytest.mark.parametrize("header", [HEADER, HEADER.replace("\n", "\r\n"), "\n%%%\nVERSION:1\nLANGUAGE:ENGLISH\n%%%\n",
                                    "%%%\n  VERSION:2\n  LANGUAGE:ENGLISH\n  EXTRA:x\n%%%\n"])
def test_a_module_with_the_file_header_loads_and_runs(tmp_path, header):
    out, c = run_module(header + BODY, tmp_path)
    assert out == ["with a header"] and c.fault is None


def test_an_error_after_the_header_is_at_the_files_own_line_and_column():
    text = HEADER + "MODULE bad\n  PROC main()\n    VAR num x;\n    x := ;\n  ENDPROC\nENDMODULE\n"
    with pytest.raises(LoadError) as exc:
        load([(text, "bad.mod")])
    d = exc.value.diagnostics[0]
    assert (d.line, d.col) == (9, 10), d


@pytest.mark.parametrize("text", ["%%%\nVERSION:1\nMODULE m\nENDMODULE\n",  # never closed
                                  "MODULE m\n%%%\nVERSION:1\n%%%\nENDMODULE\n",  # not at the start
                                  "%%%\n  TPWrite \"x\";\n%%%\nMODULE m\nENDMODULE\n"])  # not NAME:value lines
def test_what_is_not_the_header_is_not_taken_for_it(text):
    assert strip_file_header(text) == text
    with pytest.raises(LoadError):
        load([(text, "m.mod")])


def test_incr_decr_add_clear_opmode_and_stempty_as_real_servers_use_them(tmp_path):
    """Issue 36, item 2's first entries: the arithmetic instructions, the operating mode and stEmpty (ROS-Industrial's
    abb_driver and open_abb's server use them); a PERS counts as an INOUT argument."""
    text = """
MODULE m
  PERS num count := 0;
  PROC main()
    VAR num n := 5;
    Incr n;
    Incr count;
    Decr n;
    Add n, 10;
    TPWrite "n", \\Num:=n;
    Clear n;
    TPWrite "cleared", \\Num:=n;
    TPWrite "count", \\Num:=count;
    IF OpMode() = OP_AUTO TPWrite "auto";
    IF OpMode() <> OP_MAN_PROG AND OP_UNDEF = 0 TPWrite "not manual";
    IF stEmpty = "" TPWrite "empty";
    n := 3.4E38;
    Incr n;
    Add n, 1E38;
  ERROR
    TPWrite "handled " + ValToStr(ERRNO = ERR_OVERFLOW);
    TRYNEXT;
  ENDPROC
ENDMODULE
"""
    out, c = run_module(text, tmp_path)
    assert out == ["n15", "cleared0", "count1", "auto", "not manual", "empty", "handled TRUE"], out
    assert c.fault is None


def test_a_parameter_named_in_is_a_name_as_the_manuals_reserved_words_have_it(tmp_path):
    """`in` is not among RAPID's reserved words (the kernel manual's list); a parameter without INOUT, VAR or PERS
    is an input, written with no keyword."""
    text = ("MODULE m\n  FUNC num twice(num in)\n    RETURN in * 2;\n  ENDFUNC\n  PROC main()\n"
            "    VAR num in := 4;\n    TPWrite \"t\", \\Num:=twice(in);\n  ENDPROC\nENDMODULE\n")
    out, c = run_module(text, tmp_path)
    assert out == ["t8"] and c.fault is None


COND = """
MODULE cond
  PROC Show(num v \\switch Loud \\num Times)
    IF Present(Loud) TPWrite "loud";
    IF Present(Times) THEN
      TPWrite "times", \\Num:=Times;
    ELSE
      TPWrite "no times";
    ENDIF
  ENDPROC
  PROC Pass(\\switch Loud \\num Times)
    Show 1 \\Loud?Loud \\Times?Times;
    TPWrite "x" \\Num?Times;
  ENDPROC
  PROC main()
    Pass;
    TPWrite "--";
    Pass \\Loud \\Times:=3;
  ENDPROC
ENDMODULE
"""


def test_a_conditional_argument_is_passed_when_the_callers_parameter_is_present_and_left_out_when_absent(tmp_path):
    """The kernel manual's conditional argument ``\\A?B``: a switch and a num, to a user routine and to a built-in
    (TPWrite's \\Num), with the caller's optional parameters absent, then present."""
    out, c = run_module(COND, tmp_path)
    assert out == ["no times", "x", "--", "loud", "times3", "x3"] and c.fault is None, out


def test_a_conditional_argument_on_a_name_that_is_not_a_parameter_is_a_load_error():
    with pytest.raises(LoadError) as exc:
        text = COND.replace("\\Times?Times;", "\\Times?Nothing;")
        assert text != COND
        load([(text, "c.mod")])
    assert "Nothing" in str(exc.value)


# ---------------------------------------------------------------------- what ROS-Industrial's abb_driver uses
J0 = "[[0,0,0,0,30,0],[9E9,9E9,9E9,9E9,9E9,9E9]]"
J1 = "[[20,10,-10,0,40,15],[9E9,9E9,9E9,9E9,9E9,9E9]]"


@pytest.mark.parametrize("move, seconds", [(f"MoveAbsJ {J1}, v10, \\T:=3, fine, tool0;", 3.0),
                                           (f"MoveAbsJ {J1}, v10, \\T:=0.8, fine, tool0;", 0.8),
                                           ("MoveL Offs(CRobT(), 0, 60, 0), v10, \\T:=1.5, fine, tool0;", 1.5)])
def test_a_moves_t_is_its_time_in_place_of_its_speed(tmp_path, move, seconds):
    body = f"""VAR clock clk;
    MoveAbsJ {J0}, v1000, fine, tool0;
    ClkStart clk;
    {move}
    ClkStop clk;
    TPWrite "took " \\Num:=ClkRead(clk);"""
    out, c = run_module(_module(body), tmp_path)
    took = float(out[0].split()[1])
    # the planner's cycle (ruckig's time steps) and WaitTime-free program: within a few ms of \T, not v10's time
    assert abs(took - seconds) < 0.02, (took, seconds)


def _module(body, data="", routines=""):
    from tests.controller.rapid.helpers import module

    return module(body, data, routines)


def test_ipers_raises_its_interrupt_when_the_persistent_changes(tmp_path):
    data = "PERS bool flag := FALSE;\nPERS num level := 0;\nVAR intnum changed;\nVAR num seen := 0;"
    body = """CONNECT changed WITH OnChange;
    IPers flag, changed;
    WaitTime 0.1;
    flag := TRUE;
    WaitTime 0.1;
    level := 3;
    WaitTime 0.1;
    flag := FALSE;
    WaitTime 0.1;
    IDelete changed;
    flag := TRUE;
    WaitTime 0.1;
    TPWrite "seen " \\Num:=seen;"""
    routines = "TRAP OnChange\n  seen := seen + 1;\n  TPWrite \"flag is \" \\Bool:=flag;\nENDTRAP"
    out, c = run_module(_module(body, data, routines), tmp_path)
    assert out == ["flag is TRUE", "flag is FALSE", "seen 2"], out


def test_clearpath_after_stopmove_in_a_trap_ends_the_move_where_the_robot_stands(tmp_path):
    data = "VAR intnum tick;\nVAR bool held := FALSE;"
    body = f"""MoveAbsJ {J0}, v1000, fine, tool0;
    CONNECT tick WITH Halt;
    ITimer \\Single, 0.5, tick;
    MoveAbsJ {J1}, v10, \\T:=3, fine, tool0;
    IF held TPWrite "held";
    IF NOT IsStopMoveAct(\\FromMoveTask) TPWrite "no stop active";
    TPWrite "robot OS " \\Bool:=RobOS();"""
    routines = "TRAP Halt\n  StopMove;\n  held := IsStopMoveAct(\\FromNonMoveTask);\n  ClearPath;\n  StartMove;\nENDTRAP"
    out, c, task = run_module(_module(body, data, routines), tmp_path, keep=True)
    task.close()
    assert out == ["held", "no stop active", "robot OS FALSE"], out
    import numpy as np

    q = np.degrees(c.planner.sample(c.now)[0])
    assert 0.0 < q[0] < 20.0, "the robot stopped on its way, short of J1"
    assert c.now < 2.0, "the move ended when its path was cleared, not at its 3 s"
