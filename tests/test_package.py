"""The package the Python way (issue 29): its files found as package data, its version from one place, the second
renderer an extra with a one-line message when it is missing. `.ci/package` installs the wheel with pip and runs it
outside the checkout."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_the_robot_is_found_from_any_folder(tmp_path):
    """From another folder, the robot's description is the checkout's top-level ``assets/irb120`` (an editable
    install; the wheel carries the same files as the controller package's data: `.ci/package` runs it)."""
    code = ("from controller.robot import default_robot_path, default_robot\n"
            "import controller, pathlib\n"
            "p = default_robot_path(); r = default_robot()\n"
            "assert r.mjcf.is_file() and r.mjcf.parent == p.parent\n"
            "print(p.relative_to(pathlib.Path(controller.__file__).parent.parent))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "assets/irb120/robot.toml"


def test_twin_version_is_the_installed_metadata(tmp_path):
    r = subprocess.run([sys.executable, "-m", "twin.cli", "--version"], capture_output=True, text=True, cwd=tmp_path,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == f"twin {version('irb120-twin')}", r.stdout + r.stderr


def test_a_missing_pyrender_is_one_line_naming_the_extra(monkeypatch):
    from twin.errors import RenderError
    from twin.station.config import SceneConfig
    from twin.world.render import make_backend
    from twin.world.scene import Scene

    monkeypatch.setitem(sys.modules, "pyrender", None)  # as if not installed
    with pytest.raises(RenderError, match=r"irb120-twin\[pyrender\]") as info:
        make_backend("pyrender", Scene.build(SceneConfig()))
    assert "\n" not in str(info.value)


def test_the_wheel_carries_the_robot_the_modules_and_the_licence(tmp_path):
    r = subprocess.run(["uv", "build", "--wheel", "--out-dir", str(tmp_path)], capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr[-800:]
    (wheel,) = tmp_path.glob("irb120_twin-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in ("controller/assets/irb120/robot.toml", "controller/assets/irb120/irb120.xml",
              "controller/programs/rapid/thesis.mod", "controller/egm/egm.proto"):
        assert f in names, f
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(wheel).read(meta).decode()
    assert "License-Expression: MIT" in text and "Provides-Extra: pyrender" in text
    assert "Requires-Dist: pyrender" in text and "extra == 'pyrender'" in text
    assert any(n.endswith("licenses/LICENSE") for n in names)
