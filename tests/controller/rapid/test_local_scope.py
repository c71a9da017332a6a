"""Issue 36, item 3: LOCAL scoping as the kernel manual defines it — a LOCAL data object or routine is visible in
its module only, and there hides a global of the same name; two globals of one name in a task, or two names of
one module, are load errors."""

from __future__ import annotations

import pytest
import simpy

from controller.irc5 import IRC5, run_simpy
from controller.programs.modules import mounts_for
from controller.rapid.lang.interp import bind, load
from controller.rapid.lang.parser import LoadError
from tests.controller.test_irc5 import Q_HOME

TOOLS = """MODULE Tools
  LOCAL VAR num x := 1;
  LOCAL PROC Helper()
    TPWrite "the tools' own helper, x = " \\Num:=x;
  ENDPROC
  PROC ShowTools()
    Helper;
    x := x + 10;
    TPWrite "tools see x = " \\Num:=x;
  ENDPROC
ENDMODULE
"""
MAIN = """MODULE MainMod
  VAR num x := 2;
  PROC Helper()
    TPWrite "the global helper, x = " \\Num:=x;
  ENDPROC
  PROC main()
    Helper;
    ShowTools;
    TPWrite "main sees x = " \\Num:=x;
  ENDPROC
ENDMODULE
"""


def _run(modules, tmp_path):
    prog = load([(text, f"{i}.mod") for i, text in enumerate(modules)])
    c = IRC5(q0=Q_HOME)
    out: list[str] = []
    task = bind(prog, c, mounts_for(tmp_path), out=out)
    env = simpy.Environment()
    env.process(run_simpy(env, c, task.run(), name="t"))
    env.run(until=5)
    task.close()
    return out, c


@pytest.mark.parametrize("order", [(TOOLS, MAIN), (MAIN, TOOLS)])
def test_a_local_hides_a_global_of_the_same_name_in_its_module(tmp_path, order):
    out, c = _run(order, tmp_path)
    assert c.fault is None, c.fault
    assert out == ["the global helper, x = 2", "the tools' own helper, x = 1", "tools see x = 11", "main sees x = 2"]


def test_another_modules_local_is_not_visible():
    other = MAIN.replace("TPWrite \"main sees x = \" \\Num:=x;", "TPWrite \"y\" \\Num:=y;")
    tools = TOOLS.replace("LOCAL VAR num x := 1;", "LOCAL VAR num x := 1;\n  LOCAL VAR num y := 3;")
    with pytest.raises(LoadError) as exc:
        load([(tools, "tools.mod"), (other, "main.mod")])
    assert "'y' is not declared" in str(exc.value)


def test_two_globals_of_one_name_are_a_load_error():
    with pytest.raises(LoadError) as exc:
        load([(TOOLS.replace("LOCAL VAR num x", "VAR num x"), "tools.mod"), (MAIN, "main.mod")])
    assert "x is declared twice in the task" in str(exc.value)


def test_a_local_and_a_global_of_one_name_in_one_module_are_a_load_error():
    text = TOOLS.replace("LOCAL VAR num x := 1;", "LOCAL VAR num x := 1;\n  VAR num x := 5;")
    with pytest.raises(LoadError) as exc:
        load([(text, "tools.mod")])
    assert "x is declared twice in the module" in str(exc.value)
