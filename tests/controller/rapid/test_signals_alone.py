"""Issue 36, item 6: signals without their EIO.cfg — a module checked alone takes every name given where a signal
is expected as that kind of signal, with one warning, in every use alike (SetDO, TestDI, WaitDI, and the same
name in an expression); `twin rapid check --eio FILE` checks against a configuration, where a name not in it is
an error, as it is in a system whose EIO.cfg does not configure it."""

from __future__ import annotations

import pytest

from controller.rapid.lang.interp import load
from controller.rapid.lang.parser import LoadError
from tests.controller.rapid.helpers import module, run_module
from tests.controller.rapid.test_tasks_and_interrupts import EIO_HEAD, make_system, run_system
from twin.cli import main

BODY = """SetDO doGripper, 1;
    IF TestDI(diPartPresent) THEN
      TPWrite "part";
    ENDIF
    IF diPartPresent = 1 AND doGripper = 1 TPWrite "both";
    WaitDI diPartPresent, 1 \\MaxTime:=0.1;"""


def test_a_module_alone_takes_its_signal_names_as_signals_with_one_warning_each():
    prog = load([(module(BODY), "cell.mod")])
    warned = [w.message for w in prog.warnings]
    assert sum("doGripper is not in EIO.cfg: taken as a signaldo" in w for w in warned) == 1, warned
    assert sum("diPartPresent is not in EIO.cfg: taken as a signaldi" in w for w in warned) == 1, warned


def test_run_alone_such_a_signal_is_err_sig_name_for_the_handler(tmp_path):
    out, c = run_module(module(BODY + "\nERROR\nIF ERRNO = ERR_SIG_NAME TPWrite \"no such signal\";\nTRYNEXT;"),
                        tmp_path)
    assert out[0] == "no such signal", out


def test_a_name_that_is_data_is_not_taken_for_a_signal():
    with pytest.raises(LoadError) as exc:
        load([(module("SetDO flag, 1;", "VAR num flag;"), "m.mod")])
    assert "signaldo" in str(exc.value)


EIO = EIO_HEAD + '#\nEIO_SIGNAL:\n\n      -Name "doGripper" -SignalType "DO"\n'


def test_check_with_eio_refuses_a_name_not_in_it(tmp_path, capsys):
    (tmp_path / "EIO.cfg").write_text(EIO)
    (tmp_path / "cell.mod").write_text(module(BODY))
    assert main(["rapid", "check", str(tmp_path / "cell.mod"), "--eio", str(tmp_path / "EIO.cfg")]) == 1
    out = capsys.readouterr().out
    assert "no signal 'diPartPresent' in EIO.cfg" in out and "doGripper" not in out
    assert main(["rapid", "check", str(tmp_path / "cell.mod")]) == 0
    assert "diPartPresent is not in EIO.cfg" in capsys.readouterr().out


def test_in_a_system_a_signal_its_eio_cfg_lacks_is_a_load_error(tmp_path):
    folder = make_system(tmp_path, '      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n',
                         '      -File "HOME:/a.mod" -Task "T_ROB1"\n', {"a.mod": module(BODY)},
                         signals='      -Name "doGripper" -SignalType "DO"\n')
    with pytest.raises(LoadError) as exc:
        run_system(folder)
    assert "diPartPresent" in str(exc.value)


def test_a_name_written_as_signals_are_named_is_taken_as_that_signal_in_an_expression():
    body = "WHILE DI_15 = 0 AND diReady = 1 DO\n  WaitTime 0.1;\nENDWHILE\nIF aoLevel > 2 TPWrite \"high\";"
    prog = load([(module(body), "m.mod")])
    warned = " ".join(w.message for w in prog.warnings)
    assert "DI_15 is not in EIO.cfg: taken as a signaldi by its name" in warned
    assert "diReady" in warned and "aoLevel is not in EIO.cfg: taken as a signalao" in warned
    with pytest.raises(LoadError, match="'dinner' is not declared"):  # not a signal's name: a name to declare
        load([(module("IF dinner = 1 TPWrite \"x\";"), "m.mod")])


def test_a_mechanical_unit_of_another_cell_is_taken_as_one_with_a_warning():
    prog = load([(module("IF IsMechUnitActive(STN1) TPWrite \"positioner\";\nIF IsMechUnitActive(ROB_1) "
                         "TPWrite \"robot\";"), "m.mod")])
    assert any("STN1 is not a mechanical unit of the twin" in w.message for w in prog.warnings)
