"""Issue 36, item 3: error recovery with long jump — the kernel manual's error recovery point (an ERROR handler
with an error list, ``LONG_JMP_ALL_ERR`` for every error) and RAISE in a handler as the long jump "from a deep
nested call chain to a higher level in one step" (RAISE, the reference manual), past the handlers between;
RETRY and TRYNEXT at the recovery point after it. Without a recovery point, an error goes to the caller's
handler as before."""

from __future__ import annotations

from tests.controller.rapid.helpers import run_module

THREE_DEEP = """MODULE T
  VAR num tries := 0;
  PROC main()
    Level1;
    TPWrite "after the call";
  ERROR (56, LONG_JMP_ALL_ERR)
    TPWrite "main took " \\Num:=ERRNO;
    tries := tries + 1;
    IF tries < 2 THEN
      RETRY;
    ENDIF
    TRYNEXT;
  ENDPROC
  PROC Level1()
    Level2;
  ERROR
    TPWrite "level 1's handler";
    RAISE;
  ENDPROC
  PROC Level2()
    Level3;
  ENDPROC
  PROC Level3()
    TPWrite "level 3";
    RAISE 56;
  ERROR
    RAISE;
  ENDPROC
ENDMODULE
"""


def test_a_long_jump_from_three_routines_deep_reaches_the_recovery_point_with_its_number(tmp_path):
    out, c = run_module(THREE_DEEP, tmp_path)
    assert c.fault is None, c.fault
    # RETRY at the recovery point runs the call again (level 3 twice); TRYNEXT goes on after it
    assert out == ["level 3", "main took 56", "level 3", "main took 56", "after the call"]
    assert "level 1's handler" not in out  # the long jump passed it


def test_without_a_raise_in_a_handler_the_error_goes_to_each_callers_handler_in_turn(tmp_path):
    text = THREE_DEEP.replace("  ERROR\n    RAISE;\n  ENDPROC\nENDMODULE", "ENDPROC\nENDMODULE")
    out, c = run_module(text, tmp_path)
    assert c.fault is None, c.fault
    # level 3 has no handler: the error is raised again at its call, level 2 has none, level 1's takes it and
    # raises it on (its RAISE now finds main's recovery point)
    assert out[:3] == ["level 3", "level 1's handler", "main took 56"]


def test_every_error_at_a_long_jmp_all_err_recovery_point(tmp_path):
    text = """MODULE T
  PROC main()
    VAR num x := 0;
    Deep x;
    TPWrite "went on";
  ERROR (LONG_JMP_ALL_ERR)
    IF ERRNO = ERR_DIVZERO TPWrite "division by zero, taken in main";
    TRYNEXT;
  ENDPROC
  PROC Deep(num x)
    VAR num y;
    y := 1 / x;
  ERROR
    RAISE;
  ENDPROC
ENDMODULE
"""
    out, c = run_module(text, tmp_path)
    assert c.fault is None and out == ["division by zero, taken in main", "went on"]


def test_a_recovery_point_for_other_errors_does_not_take_this_one(tmp_path):
    text = """MODULE T
  PROC main()
    Middle;
  ERROR
    TPWrite "main's handler took " \\Num:=ERRNO;
  ENDPROC
  PROC Middle()
    Deep;
  ERROR (57)
    TPWrite "middle took it";
  ENDPROC
  PROC Deep()
    RAISE 56;
  ERROR
    RAISE;
  ENDPROC
ENDMODULE
"""
    out, c = run_module(text, tmp_path)
    # no recovery point for 56 up the chain: the caller's handler as before; Middle's list (57) does not take it
    assert out == ["main's handler took 56"] and c.fault is None


def test_a_long_jump_stays_in_its_execution_level(tmp_path):
    text = """MODULE T
  VAR intnum tick;
  VAR bool done := FALSE;
  PROC main()
    CONNECT tick WITH OnTick;
    ITimer \\Single, 0.05, tick;
    WaitUntil done \\MaxTime:=1;
  ERROR (LONG_JMP_ALL_ERR)
    TPWrite "main took " \\Num:=ERRNO;
    TRYNEXT;
  ENDPROC
  TRAP OnTick
    Inner;
  ENDTRAP
  PROC Inner()
    RAISE 56;
  ERROR
    RAISE;
  ENDPROC
ENDMODULE
"""
    out, c = run_module(text, tmp_path)
    # the trap's chain ends at the trap: main's recovery point is another level, and the error stops the program
    assert not any(line.startswith("main took") for line in out)
    assert c.fault is not None


def test_raise_of_a_predefined_error_is_taken_as_that_error(tmp_path):
    text = """MODULE T
  PROC main()
    Check;
    TPWrite "went on";
  ERROR (ERR_FILEACC, ERR_DIVZERO)
    IF ERRNO = ERR_DIVZERO TPWrite "main took ERR_DIVZERO";
    TRYNEXT;
  ENDPROC
  PROC Check()
    RAISE ERR_DIVZERO;
  ENDPROC
ENDMODULE
"""
    out, c = run_module(text, tmp_path)
    assert out == ["main took ERR_DIVZERO", "went on"] and c.fault is None, (out, c.fault)
