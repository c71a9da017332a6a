"""Issue 36, item 4: World Zones (option 608-1) in the motion supervision, against the RAPID reference manual's
WZBoxDef/WZCylDef/WZSphDef, WZLimSup and WZDOSet: each shape stops the robot before its TCP enters a limited
zone (the move that would is refused, ERR_WORLDZONE, and the TCP stays outside), and WZDOSet's signal follows
the TCP as it enters and leaves the zone (within the supervision's period)."""

from __future__ import annotations

import numpy as np
import pytest

from controller.irc5 import IRC5
from controller.irc5.drivers import run_system_simulated
from controller.irc5.system import System, load_system
from controller.irc5.worldzones import BEFORE_MM, POLL_S
from controller.rapid.lang.interp import Mounts
from tests.controller.rapid.helpers import module, run_module
from tests.controller.rapid.test_tasks_and_interrupts import make_system
from tests.controller.test_irc5 import Q_HOME

POINTS = """CONST robtarget pA := [[400,-200,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
CONST robtarget pB := [[400,200,400],[0,0,1,0],[0,0,0,0],[9E9,9E9,9E9,9E9,9E9,9E9]];
VAR shapedata volume;
VAR wztemporary zone;"""
SHAPES = {
    "box": "WZBoxDef \\Inside, volume, [350,-50,350], [450,50,450];",
    "cylinder": "WZCylDef \\Inside, volume, [400,0,300], 50, 200;",
    "sphere": "WZSphDef \\Inside, volume, [400,0,400], 50;",
}
#: where each shape's boundary is on the line from pA to pB (y, mm)
ENTRY_Y = {"box": -50.0, "cylinder": -50.0, "sphere": -50.0}


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("kind", ["MoveL", "MoveJ"])
def test_each_shape_stops_the_robot_before_the_limited_zone(tmp_path, shape, kind):
    body = f"""MoveL pA, v1000, fine, tool0;
    {SHAPES[shape]}
    WZLimSup \\Temp, zone, volume;
    {kind} pB, v100, fine, tool0;
    TPWrite "went through";
  ERROR
    IF ERRNO = ERR_WORLDZONE TPWrite "stopped before the zone";"""
    out, c = run_module(module(body, POINTS), tmp_path)
    assert out == ["stopped before the zone"], out
    y = c.tcp_mm(c.planner.sample(c.now)[0])[1]
    assert y < ENTRY_Y[shape], f"the TCP stands at y {y:.1f} mm, inside the zone"


def test_a_zone_the_path_does_not_cross_lets_the_move_go_and_outside_inverts_it(tmp_path):
    body = """MoveL pA, v1000, fine, tool0;
    WZBoxDef \\Inside, volume, [350,300,350], [450,400,450];
    WZLimSup \\Temp, zone, volume;
    MoveL pB, v1000, fine, tool0;
    TPWrite "beside the zone";
    WZFree zone;
    WZBoxDef \\Outside, volume, [300,-300,300], [500,100,500];
    WZLimSup \\Temp, zone, volume;
    MoveL pB, v1000, fine, tool0;
    MoveL pA, v1000, fine, tool0;
    TPWrite "back in the allowed box";
    WZDisable zone;
    MoveL pB, v1000, fine, tool0;
    TPWrite "disabled";
    WZEnable zone;
    MoveL pA, v1000, fine, tool0;
    MoveL pB, v1000, fine, tool0;
  ERROR
    IF ERRNO = ERR_WORLDZONE TPWrite "stopped: y 100 is the allowed box's side";"""
    out, c = run_module(module(body, POINTS), tmp_path)
    # the TCP stands at pB (y 200, in the forbidden volume) when the zone is installed: it may leave it, not come
    # back; disabled, the zone lets it; enabled again, it stops the move back before the allowed box's side
    assert out == ["beside the zone", "back in the allowed box", "disabled", "stopped: y 100 is the allowed box's side"], out


EIO_SIGNALS = '      -Name "doInZone" -SignalType "DO"\n'


@pytest.mark.parametrize("mode", ["Inside", "Before"])
def test_wzdoset_drives_its_signal_as_the_tcp_enters_and_leaves(tmp_path, mode):
    body = f"""VAR shapedata volume;
    VAR wzstationary zone;
    MoveL pA, v1000, fine, tool0;
    WZBoxDef \\Inside, volume, [350,-50,350], [450,50,450];
    WZDOSet \\Stat, zone \\{mode}, volume, doInZone, 1;
    MoveL pB, v100, fine, tool0;
    MoveL pA, v100, fine, tool0;"""
    text = module(body, POINTS.replace("VAR shapedata volume;\nVAR wztemporary zone;", ""))
    folder = make_system(tmp_path, '      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n',
                         '      -File "HOME:/a.mod" -Task "T_ROB1"\n', {"a.mod": text}, signals=EIO_SIGNALS)
    cfg = load_system(folder)
    c = IRC5(q0=Q_HOME)
    (folder / "RAMDISK").mkdir()
    system = System(cfg, c, Mounts({"HOME:": cfg.home}), out=c.tp)
    system.cycle = "once"
    changes = []
    system.io.listen("doInZone", lambda s, old, new: changes.append((new, c.tcp_mm(c.planner.sample(c.now)[0])[1])))
    run_system_simulated(system, 30.0)
    system.close()
    assert [v for v, _ in changes] == [1.0, 0.0, 1.0, 0.0], changes
    edge = 50.0 + (BEFORE_MM if mode == "Before" else 0.0)
    speed_mm_s = 100.0
    tol = speed_mm_s * POLL_S + 0.5  # one supervision period at the programmed speed
    ys = [y for _, y in changes]
    want = [-edge, edge, edge, -edge]
    assert np.allclose(ys, want, atol=tol), (ys, want)


def test_a_zone_of_an_unknown_shape_is_refused(tmp_path):
    out, c = run_module(module("WZLimSup \\Temp, zone, volume;\nERROR\nTPWrite \"refused\";", POINTS), tmp_path)
    assert out == ["refused"]


def test_temporary_zones_are_erased_when_the_program_starts_again_and_stationary_ones_stay(tmp_path):
    from controller.irc5.worldzones import Shape, Zone

    c = IRC5(q0=Q_HOME)
    z = c.world_zones
    z.add(Zone(z.new_number(), "temp", Shape("sphere", (0, 0, 0), r=1), "limit", stationary=False, owner="T_ROB1"))
    z.add(Zone(z.new_number(), "stat", Shape("sphere", (0, 0, 0), r=1), "limit", stationary=True, owner="T_ROB1"))
    z.add(Zone(z.new_number(), "other", Shape("sphere", (0, 0, 0), r=1), "limit", stationary=False, owner="helper"))
    from controller.rapid.lang.interp import bind, load

    task = bind(load([(module('TPWrite "started";'), "m.mod")]), c, Mounts({}), out=[])
    list(task.run())
    assert sorted(x.name for x in z.zones.values()) == ["other", "stat"]
