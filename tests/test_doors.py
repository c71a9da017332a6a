"""The one-way doors between the rooms (DESIGN.md): checked in fresh interpreters."""

import subprocess
import sys

import pytest


def _loaded(module: str) -> set[str]:
    code = f"import sys, {module}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return set(out.split())


@pytest.mark.parametrize(
    "module, forbidden",
    [
        ("controller", {"mujoco", "cv2", "twin"}),
        ("controller.kinematics", {"mujoco", "cv2", "twin"}),
        ("controller.rapid", {"mujoco", "cv2", "twin"}),
        ("controller.irc5", {"mujoco", "cv2", "twin"}),
        ("controller.programs", {"mujoco", "cv2", "twin"}),
        ("controller.transport", {"mujoco", "cv2", "twin", "vision"}),
        ("controller.transport.files", {"mujoco", "cv2", "twin", "vision"}),
        ("vision", {"mujoco", "twin"}),
        ("vision.pipeline", {"mujoco", "twin", "pinocchio"}),
        ("vision.sources", {"mujoco", "twin"}),
        ("vision.presets", {"mujoco", "twin", "pinocchio"}),
        ("vision.calibrate", {"mujoco", "twin", "pinocchio"}),
        ("vision.filters", {"mujoco", "twin", "pinocchio", "cv2"}),
        ("twin.station", {"mujoco", "pyrender"}),
        ("twin.studies.geometry", {"mujoco", "pyrender"}),
    ],
)
def test_imports_keep_the_doors(module, forbidden):
    loaded = _loaded(module)
    assert not (loaded & forbidden), f"importing {module} loads {sorted(loaded & forbidden)}"


def test_doors_test_can_fail():
    """The probe sees a module that is loaded: importing the world does load mujoco."""
    assert "mujoco" in _loaded("twin.world.scene")


def test_vision_alone_loads_a_preset_and_calibrates_from_image_files(tmp_path):
    """With MuJoCo and twin unimportable, vision reads a preset file and calibrates from PNG pairs."""
    from tests.vision.synthetic import write_board_pairs

    write_board_pairs(tmp_path / "pairs", views=8)
    code = f"""
import sys
sys.modules['mujoco'] = None  # importing it now raises ImportError
sys.modules['twin'] = None
from vision.presets import PRESETS, load_preset, save_preset
save_preset({str(tmp_path / 'p.toml')!r}, PRESETS['kalman-absolute'])
assert load_preset({str(tmp_path / 'p.toml')!r}) == PRESETS['kalman-absolute']
from vision.calibrate import calibrate_pairs
from vision.sources import FolderSource
pairs = [(p.left, p.right) for p in FolderSource({str(tmp_path / 'pairs')!r})]
r = calibrate_pairs(pairs, (6, 5), 30.0, (pairs[0][0].shape[1], pairs[0][0].shape[0]))
assert r.views == 8 and r.rms_stereo < 0.5, (r.views, r.rms_stereo)
print('baseline', round(r.rig.baseline, 2))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "baseline 70.0" in out.stdout


@pytest.mark.parametrize("package", ["controller", "vision", "twin"])
def test_the_public_api_of_each_package_resolves(package):
    """Every name a package exports is importable from it (the exports are loaded on first use)."""
    import importlib

    mod = importlib.import_module(package)
    for name in mod.__all__:
        assert getattr(mod, name) is not None, f"{package}.{name}"
    root = {"controller": "ControllerError", "vision": "VisionError", "twin": "TwinError"}[package]
    assert issubclass(getattr(mod, root), Exception)
