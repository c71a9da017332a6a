"""Issue 35: other people's programs and folders, run safely — the system folder as a sandbox (item 1).

Each case is a hostile system folder as a user might be handed one: real files and links on disk, loaded by
`load_system`, checked by ``twin rapid check --system`` and served by ``twin consumer --system --rws`` in another
process with a real RWS client. None may read, write or delete anything outside the folder, and no message may
quote what a link leads to.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import requests

from controller.irc5 import IRC5
from controller.irc5.drivers import run_system_simulated
from controller.irc5.system import System, load_system
from controller.rapid.lang.interp import Mounts
from controller.rapid.lang.parser import LoadError
from tests.controller.rws.serving import start_rws_consumer
from tests.controller.test_irc5 import Q_HOME

ROOT = Path(__file__).resolve().parents[2]
SYS_HEAD = "SYS:CFG_1.0:6:0::\n"
SECRET = "root:x:0:0:SECRET-LINE-OF-ANOTHER-FILE"
USER, PASSWORD = "Default User", "robotics"
BOUND_S = 60.0  # a bound on a hang, never a time a case is expected to take

WRITER = """
MODULE writer
  PROC main()
    VAR iodev f;
    Open "HOME:" \\File:="authorized_keys", f \\Write;
    Write f, "ssh-ed25519 AAAA attacker";
    Close f;
    TPWrite "wrote";
  ENDPROC
ENDMODULE
"""


def system_folder(root: Path, modules: dict[str, str], home: bool = True) -> Path:
    """A system folder: SYS.cfg with one NORMAL motion task T_ROB1 loading ``modules`` from HOME:."""
    folder = root / "system"
    (folder / "HOME" if home else folder).mkdir(parents=True)
    for name, text in modules.items():
        ((folder / "HOME" if home else folder) / name).write_text(textwrap.dedent(text))
    lines = "".join(f'      -File "HOME:/{n}" -Task "T_ROB1"\n\n' for n in modules)
    (folder / "SYS.cfg").write_text(SYS_HEAD + "#\nCAB_TASK_MODULES:\n\n" + lines +
                                    '#\nCAB_TASKS:\n\n      -Name "T_ROB1" -Type "NORMAL" -MotionTask\n')
    return folder


def outside(root: Path) -> Path:
    d = root / "outside"
    d.mkdir()
    (d / "victim.txt").write_text("keep me\n")
    return d


def check_cli(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "twin.cli", "rapid", "check", "--system", str(folder)],
                          capture_output=True, text=True, cwd=ROOT, timeout=BOUND_S)


def test_a_home_that_is_a_symbolic_link_is_refused_at_load_by_name(tmp_path):
    out = outside(tmp_path)
    (out / "writer.mod").write_text(textwrap.dedent(WRITER))
    folder = system_folder(tmp_path, {"other.mod": "MODULE other\nENDMODULE\n"})
    (folder / "HOME" / "other.mod").unlink()
    (folder / "HOME").rmdir()
    (folder / "HOME").symlink_to(out, target_is_directory=True)
    (folder / "SYS.cfg").write_text((folder / "SYS.cfg").read_text().replace("other.mod", "writer.mod"))
    with pytest.raises(LoadError) as exc:
        load_system(folder)
    text = str(exc.value.diagnostics[0])
    assert "HOME" in text and "symbolic link" in text
    r = check_cli(folder)
    assert r.returncode == 1 and "Traceback" not in r.stderr + r.stdout
    assert "HOME" in r.stdout and "symbolic link" in r.stdout
    assert sorted(p.name for p in out.iterdir()) == ["victim.txt", "writer.mod"]


@pytest.mark.parametrize("where", ["SYS.cfg", "config_params"])
def test_a_cfg_file_or_folder_that_is_a_link_is_refused_and_its_target_never_quoted(tmp_path, where):
    out = outside(tmp_path)
    (out / "passwd").write_text(SECRET + "\nmore\n")
    folder = system_folder(tmp_path, {"a.mod": "MODULE a\n  PROC main()\n  ENDPROC\nENDMODULE\n"})
    (folder / "SYS.cfg").unlink()
    if where == "SYS.cfg":
        (folder / "SYS.cfg").symlink_to(out / "passwd")
    else:
        (folder / "config_params").symlink_to(out, target_is_directory=True)
        (out / "SYS.cfg").symlink_to(out / "passwd")
    r = check_cli(folder)
    assert r.returncode == 1 and "Traceback" not in r.stderr + r.stdout
    assert "SECRET" not in r.stdout + r.stderr and "root:x" not in r.stdout + r.stderr
    assert "symbolic link" in r.stdout or "no SYS.cfg" in r.stdout


def test_a_module_file_that_is_a_link_is_refused(tmp_path):
    out = outside(tmp_path)
    (out / "evil.mod").write_text("MODULE evil\n  PROC main()\n    TPWrite \"" + SECRET + "\";\n  ENDPROC\nENDMODULE\n")
    folder = system_folder(tmp_path, {"a.mod": "MODULE a\nENDMODULE\n"})
    (folder / "HOME" / "a.mod").unlink()
    (folder / "HOME" / "a.mod").symlink_to(out / "evil.mod")
    r = check_cli(folder)
    assert r.returncode == 1 and "a.mod" in r.stdout and "symbolic link" in r.stdout
    assert "SECRET" not in r.stdout + r.stderr


def test_a_home_swapped_for_a_link_after_load_is_not_followed_by_the_modules(tmp_path):
    out = outside(tmp_path)
    folder = system_folder(tmp_path, {"writer.mod": WRITER})
    cfg = load_system(folder)
    (folder / "HOME").rename(folder / "HOME.real")
    (folder / "HOME").symlink_to(out, target_is_directory=True)
    c = IRC5(q0=Q_HOME)
    system = System(cfg, c, Mounts({"HOME:": cfg.home}, follow=False), out=c.tp)
    system.cycle = "once"
    system.start(0.0)
    run_system_simulated(system, 5.0)
    system.close()
    assert "wrote" not in c.tp
    assert system.run("T_ROB1").fault is not None and system.run("T_ROB1").fault.name == "ERR_FILEACC"
    assert "symbolic link" in system.run("T_ROB1").fault.message
    assert sorted(p.name for p in out.iterdir()) == ["victim.txt"]


def test_the_rws_file_service_never_follows_a_home_swapped_for_a_link(tmp_path):
    out = outside(tmp_path)
    folder = system_folder(tmp_path, {"a.mod": "MODULE a\n  PROC main()\n    WaitTime 1;\n  ENDPROC\nENDMODULE\n"})
    (folder / "HOME" / "mine.txt").write_text("mine\n")
    proc, port = start_rws_consumer(tmp_path / "run", "--system", str(folder))
    try:
        s = requests.Session()
        s.auth = requests.auth.HTTPDigestAuth(USER, PASSWORD)
        url = f"http://127.0.0.1:{port}/fileservice/$HOME"
        assert s.get(url + "/mine.txt", timeout=BOUND_S).content == b"mine\n"  # the folder as it is: served
        (folder / "HOME").rename(folder / "HOME.real")
        (folder / "HOME").symlink_to(out, target_is_directory=True)
        assert s.put(url + "/authorized_keys", data=b"ssh-ed25519 AAAA attacker", timeout=BOUND_S).status_code == 403
        r = s.get(url + "/victim.txt", timeout=BOUND_S)
        assert r.status_code == 403 and b"keep me" not in r.content
        assert s.delete(url + "/victim.txt", timeout=BOUND_S).status_code == 403
        listing = s.get(url, timeout=BOUND_S)
        assert listing.status_code == 403 and "victim" not in listing.text
        assert sorted(p.name for p in out.iterdir()) == ["victim.txt"]
        assert (out / "victim.txt").read_text() == "keep me\n"
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=BOUND_S)
    assert "Traceback" not in err


def test_a_system_folder_named_through_a_link_is_taken_as_the_user_gave_it(tmp_path):
    """The folder the user names may be a link (their own choice); only what is inside it is sandboxed."""
    folder = system_folder(tmp_path, {"a.mod": "MODULE a\n  PROC main()\n    TPWrite \"hello\";\n  ENDPROC\nENDMODULE\n"},
                           home=False)
    link = tmp_path / "link-to-system"
    link.symlink_to(folder, target_is_directory=True)
    cfg = load_system(link)
    c = IRC5(q0=Q_HOME)
    system = System(cfg, c, Mounts({"HOME:": cfg.home}, follow=False), out=c.tp)
    system.cycle = "once"
    system.start(0.0)
    run_system_simulated(system, 5.0)
    assert "hello" in c.tp and system.run("T_ROB1").fault is None
    assert os.path.realpath(cfg.home) == os.path.realpath(folder)
