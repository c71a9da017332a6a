"""Issue 36, item 5: configuration and symbols at run time — ReadCfgData/WriteCfgData over the system folder's
CFG files (the instance path "/DOMAIN/TYPE/Name" and "/DOMAIN/TYPE/Attribute/Value" with \\ListNo, as the RAPID
reference manual has them), GetDataVal/SetDataVal of a data object named by a string, SetDataSearch and
GetNextSym over the task's data."""

from __future__ import annotations

from tests.controller.rapid.helpers import module, run_module
from tests.controller.rapid.test_tasks_and_interrupts import make_system, run_system

ONE_TASK = '      -Name "T_ROB1" -Type "NORMAL" -Entry "main" -MotionTask\n'
ONE_MODULE = '      -File "HOME:/a.mod" -Task "T_ROB1"\n'
MOC = """MOC:CFG_1.0:6:0::
#
MOTOR_CALIB:

      -name "rob1_1" -cal_offset 5.1323 -cal_offset_valid

      -name "rob1_2" -cal_offset 0.5
"""


def _system(tmp_path, body: str, moc: bool = True, signals: str = ""):
    folder = make_system(tmp_path, ONE_TASK, ONE_MODULE, {"a.mod": module(body)}, signals=signals)
    if moc:
        (folder / "MOC.cfg").write_text(MOC)
    return folder


def test_readcfgdata_reads_a_value_of_sys_cfg(tmp_path):
    body = """VAR string entry;
    VAR string kind;
    ReadCfgData "/SYS/CAB_TASKS/T_ROB1", "Entry", entry;
    ReadCfgData "/SYS/CAB_TASKS/T_ROB1", "Type", kind;
    TPWrite "entry " + entry + ", type " + kind;"""
    out, system, _ = run_system(_system(tmp_path, body))
    assert "entry main, type NORMAL" in out, out


def test_readcfgdata_reads_numbers_flags_and_instances_by_attribute(tmp_path):
    body = """VAR num offset;
    VAR bool valid;
    VAR string name;
    VAR num n := 0;
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_1", "cal_offset", offset;
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_1", "cal_offset_valid", valid;
    TPWrite "offset " \\Num:=offset;
    IF valid TPWrite "valid";
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_2", "cal_offset_valid", valid;
    IF NOT valid TPWrite "axis 2 not valid";
    WHILE n <> -1 DO
      ReadCfgData "/SYS/CAB_TASKS/Type/NORMAL", "Name", name \\ListNo:=n;
      TPWrite "normal task " + name;
    ENDWHILE"""
    out, system, _ = run_system(_system(tmp_path, body))
    assert out == ["offset 5.1323", "valid", "axis 2 not valid", "normal task T_ROB1"], out


def test_readcfgdata_errors_are_the_manuals_and_the_handler_takes_them(tmp_path):
    body = """VAR num x;
    VAR string s;
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_9", "cal_offset", x;
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_1", "cal_offset", s;
    ReadCfgData "/PROC/CONVEYOR/CNV1", "sensor_type", s;
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_1", "cal_offset_valid", x;
  ERROR
    IF ERRNO = ERR_CFG_NOTFND TPWrite "not found";
    IF ERRNO = ERR_CFG_ILLTYPE TPWrite "illegal type";
    TRYNEXT;"""
    out, system, _ = run_system(_system(tmp_path, body))
    # an instance missing; a number read into a string is its text; no PROC.cfg; a flag into a num
    assert out == ["not found", "not found", "illegal type"], out


def test_writecfgdata_is_read_back_and_named_in_the_event_log(tmp_path):
    body = """VAR num x;
    WriteCfgData "/MOC/MOTOR_CALIB/rob1_2", "cal_offset", 1.25;
    ReadCfgData "/MOC/MOTOR_CALIB/rob1_2", "cal_offset", x;
    TPWrite "now " \\Num:=x;"""
    folder = _system(tmp_path, body)
    out, system, _ = run_system(folder)
    assert out == ["now 1.25"]
    assert any(e.title == "WriteCfgData" and "rob1_2" in e.description for e in system.c.events.since(0))
    assert "0.5" in (folder / "MOC.cfg").read_text()  # the file is not written


def test_a_module_run_alone_has_no_configuration(tmp_path):
    out, c = run_module(module('VAR num x;\nReadCfgData "/MOC/MOTOR_CALIB/rob1_1", "cal_offset", x;'), tmp_path)
    assert c.fault is not None and "ERR_CFG_NOTFND" in str(c.fault)


def test_getdataval_and_setdataval_by_name_and_a_symbol_search(tmp_path):
    data = "VAR num reg1 := 1;\nVAR num reg2 := 2;\nVAR num reg3 := 3;\nCONST num k := 9;\nVAR string label := \"x\";"
    body = """VAR num v;
    VAR string name;
    VAR datapos block;
    VAR num total := 0;
    GetDataVal "reg" + NumToStr(2, 0), v;
    TPWrite "reg2 is " \\Num:=v;
    SetDataVal "reg3", 30;
    TPWrite "reg3 is " \\Num:=reg3;
    SetDataSearch "num" \\Object:="reg.*" \\VarSym, block;
    WHILE GetNextSym(name, block) DO
      GetDataVal name \\Block:=block, v;
      total := total + v;
      TPWrite "found " + name;
    ENDWHILE
    TPWrite "total " \\Num:=total;
    GetDataVal "label", v;
  ERROR
    IF ERRNO = ERR_SYMBOL_TYPE TPWrite "label is not a num";
    TRYNEXT;"""
    out, c = run_module(module(body, data), tmp_path)
    assert out == ["reg2 is 2", "reg3 is 30", "found reg1", "found reg2", "found reg3", "total 33",
                   "label is not a num"], out


def test_setdataval_of_a_constant_is_err_sym_access(tmp_path):
    out, c = run_module(module('SetDataVal "k", 1;\nERROR\nIF ERRNO = ERR_SYM_ACCESS TPWrite "refused";',
                               "CONST num k := 9;"), tmp_path)
    assert out == ["refused"]
