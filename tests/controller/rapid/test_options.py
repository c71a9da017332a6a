"""Issue 36, item 4: RobotWare options as a real controller has them — a module that uses an option's types or
routines loads only where the option is installed (a system folder's BACKINFO/system.xml, or --options), and
otherwise is refused with one line naming the option; without either, every option the twin emulates is there."""

from __future__ import annotations

import pytest

from controller.irc5.system import System, load_system
from controller.irc5 import IRC5
from controller.rapid.lang.interp import load
from controller.rapid.lang.options import installed, options_of_system_xml
from controller.rapid.lang.parser import LoadError
from tests.controller.rapid.helpers import module
from tests.controller.rapid.test_tasks_and_interrupts import make_system
from twin.cli import main

ZONES = module("WZBoxDef \\Inside, volume, [0,0,0], [10,10,10];\nWZLimSup \\Temp, zone, volume;",
               "VAR shapedata volume;\nVAR wztemporary zone;")
SYSTEM_XML = """<?xml version="1.0"?>
<System><Options>
  <Option name="616-1 PC Interface"/>
  <Option name="{zones}"/>
</Options></System>
"""


def test_an_options_module_is_refused_without_the_option_and_loads_with_it():
    with pytest.raises(LoadError) as exc:
        load([(ZONES, "zones.mod")], options=installed(["616-1 PC Interface"]))
    lines = [d.message for d in exc.value.diagnostics]
    assert len(lines) == 1 and "option 608-1 World Zones is not installed: shapedata needs it" in lines[0], lines
    load([(ZONES, "zones.mod")], options=installed(["608-1 World Zones"]))
    load([(ZONES, "zones.mod")])  # no options named: every option the twin emulates


@pytest.mark.parametrize("zones, loads", [("608-1 World Zones", True), ("611-1 Path Recovery", False)])
def test_a_system_folder_names_its_options_in_backinfo(tmp_path, zones, loads):
    folder = make_system(tmp_path, '      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n',
                         '      -File "HOME:/a.mod" -Task "T_ROB1"\n', {"a.mod": ZONES})
    (folder / "BACKINFO").mkdir()
    (folder / "BACKINFO" / "system.xml").write_text(SYSTEM_XML.format(zones=zones))
    cfg = load_system(folder)
    assert "pc interface" in cfg.options
    if loads:
        System(cfg, IRC5(), mounts=None)
    else:
        with pytest.raises(LoadError, match="option 608-1 World Zones is not installed"):
            System(cfg, IRC5(), mounts=None)


def test_check_takes_options_on_its_command_line(tmp_path, capsys):
    (tmp_path / "zones.mod").write_text(ZONES)
    assert main(["rapid", "check", str(tmp_path / "zones.mod"), "--options", "623-1 Multitasking"]) == 1
    assert "option 608-1 World Zones is not installed" in capsys.readouterr().out
    assert main(["rapid", "check", str(tmp_path / "zones.mod"), "--options", "World Zones"]) == 0


def test_the_system_xml_is_read_by_a_pattern_and_nothing_else():
    text = '<!DOCTYPE x [<!ENTITY a "608-1 World Zones">]><Option name="&a;"/><Option>633-4 Arc</Option>'
    assert options_of_system_xml(text) == ["&a;", "633-4 Arc"]  # no entity expanded


ARC = module("""MoveL pA, v1000, fine, tool0;
    ArcLStart pB, v100, seam1, weld1, fine, tool0;
    ArcL pA, v100, seam1, weld1 \\Weave:=weave1, z10, tool0;
    ArcLEnd pB, v100, seam1, weld1, fine, tool0;
    TPWrite "welded";""", """CONST robtarget pA := [[400,-100,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
CONST robtarget pB := [[400,100,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
PERS seamdata seam1 := [0.5,0.5,[5,0,24,120,0,0,0,0,0],0.5,0,0,0,0,[5,0,24,120,0,0,0,0,0]];
PERS welddata weld1 := [10,0,[5,0,24,120,0,0,0,0,0],[0,0,0,0,0,0,0,0,0]];
PERS weavedata weave1 := [1,0,2,4,0,0,0,0,0,0,0,0,0,0,0];""")


def test_arc_welding_loads_with_its_option_and_moves_as_its_base_moves(tmp_path):
    from tests.controller.rapid.helpers import run_module

    with pytest.raises(LoadError, match="option 633-4 Arc is not installed"):
        load([(ARC, "weld.mod")], options=installed(["608-1 World Zones"]))
    out, c, task = run_module(ARC, tmp_path, keep=True)
    task.close()
    assert out == ["welded"] and c.fault is None, (out, c.fault)
    events = [e for e in c.events.since(0) if e.title.startswith("Arc")]
    assert [e.title for e in events] == ["ArcLStart", "ArcL", "ArcLEnd"]
    assert "approximation" in events[0].description
    assert abs(c.tcp_mm(c.planner.sample(c.now)[0])[1] - 100.0) < 0.5  # at pB, as MoveL would be
