"""The user's cache (`twin.cache`): the cameras' inverse distortion maps are computed once and read back
equal; an entry that is corrupt, truncated, of another shape, a link or oversized is recomputed, never
trusted; a cache that cannot be written costs time, not the run."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest

from twin.cache import save_arrays
from twin.station.config import SceneConfig
from twin.station.optics import C270Optics
from twin.world.cameras import C270Camera, C270Rig
from twin.world.scene import Scene


def _maps(rig):
    return [np.asarray(m).copy() for cam in rig.cameras.values() for m in cam._maps]


@pytest.fixture
def small_scene():
    return Scene.build(SceneConfig(optics=C270Optics().at_width(320)))


def _entries(cache):
    return sorted((cache / "maps").glob("*.npz"))


def test_maps_come_back_from_the_cache_equal(tmp_path, monkeypatch, small_scene):
    monkeypatch.setenv("TWIN_CACHE_DIR", str(tmp_path))
    with C270Rig(small_scene) as rig:
        first, src = _maps(rig), rig.left.src_size
    assert len(_entries(tmp_path)) == 2  # one per camera (their lenses differ)
    with C270Rig(small_scene) as rig:
        again = _maps(rig)
        assert rig.left.src_size == src and rig.left.map_report.converged
    assert all(np.array_equal(a, b) for a, b in zip(first, again))


@pytest.mark.parametrize("damage", ["truncated", "garbage", "other-shape", "nan", "symlink", "oversized", "directory"])
def test_a_damaged_entry_is_recomputed(tmp_path, monkeypatch, small_scene, damage):
    monkeypatch.setenv("TWIN_CACHE_DIR", str(tmp_path / "cache"))
    with C270Rig(small_scene) as rig:
        good = _maps(rig)
    path = _entries(tmp_path / "cache")[0]
    data = path.read_bytes()
    path.unlink()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(os.urandom(4096))
    elif damage == "other-shape":
        save_arrays(path, {"mx": np.zeros((4, 4), np.float32), "my": np.zeros((4, 4), np.float32),
                           "src": np.array([8, 8]), "report": np.array([1.0, 0.0])})
    elif damage == "nan":
        with np.load(io.BytesIO(data)) as z:
            arrays = {k: z[k].copy() for k in z.files}
        arrays["mx"][0, 0] = np.nan
        save_arrays(path, arrays)
    elif damage == "symlink":
        (tmp_path / "elsewhere.npz").write_bytes(data)
        path.symlink_to(tmp_path / "elsewhere.npz")
    elif damage == "oversized":
        path.write_bytes(data + bytes(len(data) * 3))
    elif damage == "directory":
        path.mkdir()
    with C270Rig(small_scene) as rig:
        assert all(np.array_equal(a, b) for a, b in zip(good, _maps(rig)))
    if damage != "directory":  # rewritten whole (a link is replaced by the rename; a folder cannot be)
        assert path.is_file() and not path.is_symlink()
        monkeypatch.setattr(C270Camera, "_compute_map", lambda *a: pytest.fail("a good entry was not read"))
        with C270Rig(small_scene) as rig:
            assert all(np.array_equal(a, b) for a, b in zip(good, _maps(rig)))


def test_a_cache_that_cannot_be_written_costs_time_not_the_run(tmp_path, monkeypatch, small_scene):
    blocker = tmp_path / "cache"
    blocker.write_text("a file where the cache folder should be")
    monkeypatch.setenv("TWIN_CACHE_DIR", str(blocker))
    with C270Rig(small_scene) as rig:
        assert rig.left.map_report.converged
