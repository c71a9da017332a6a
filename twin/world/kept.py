"""Twin room (world): what a process keeps between runs of one station — the compiled scene, its cameras'
renderers and GL contexts, the distortion maps and the region renderer's tiles — so that the runs of a sweep
(`twin tune`'s and `twin design`'s workers) do not build them again.

A run takes the kept scene reset to the state `Scene.build` leaves (`Scene.reset`: MuJoCo's keyframe reset
clears every part of the data) and the kept rig reset to a new rig's state (`C270Rig.reset`: its noise
generator, its rate check, its formed images, the region caches' frames and counts). A run does not change the
model: the renderers set a camera's intrinsics before each render and restore a hidden geom's group. So a run
on kept parts is a run on new ones, bit for bit (``tests/twin/test_kept.py`` compares them).

What a kept station saves, measured on a 2-core machine (a 20 s region run at 1280 x 960, one thread, as tune's
workers run): the GL contexts (0.28 s), the first renders' shader compilation (0.2 s), the maps and tiles'
sources (0.08 s) — about a fifth of the run.
"""

from __future__ import annotations

import numpy as np

from twin.station.config import SceneConfig
from twin.world.cameras import C270Rig
from twin.world.scene import Scene

#: Stations kept at once (a sweep over several rigs keeps the last ones; each holds two GL contexts and
#: the maps, some 60 MB at 1280 x 960).
LIMIT = 3


class KeptStations:
    """Scenes and rigs kept by station, for the runs of one process (one thread: a rig is not shared by two
    runs at once)."""

    def __init__(self, limit: int = LIMIT):
        self.limit = limit
        self._kept: list[tuple[SceneConfig, Scene, list]] = []  # newest last; each with its rigs
        self.built = self.reused = 0

    def scene(self, cfg: SceneConfig) -> Scene:
        """The station's scene, reset (built the first time)."""
        for i, (c, scene, rigs) in enumerate(self._kept):
            if c == cfg:
                self._kept.append(self._kept.pop(i))
                scene.reset()
                self.reused += 1
                return scene
        scene = Scene.build(cfg)
        self._kept.append((cfg, scene, []))
        self.built += 1
        while len(self._kept) > self.limit:
            _, _, old = self._kept.pop(0)
            for _, rig in old:
                rig.close()
        return scene

    def rig(self, scene: Scene, lenses: dict, settings, renderer: str, rng: np.random.Generator, render: str,
            background: bool = False) -> C270Rig:
        """The scene's rig with these lenses, capture settings, renderer and render mode, reset with ``rng``
        (made the first time). ``scene`` must come from `scene`."""
        rigs = next((r for _, s, r in self._kept if s is scene), None)
        if rigs is None:
            raise ValueError("KeptStations.rig: the scene is not one this store keeps")
        key = (tuple(sorted(lenses.items())), settings, renderer, render, background)
        for k, rig in rigs:
            if k == key:
                rig.reset(rng)
                return rig
        rig = C270Rig(scene, lenses=lenses, settings=settings, renderer=renderer, rng=rng, render=render,
                      background=background)
        rigs.append((key, rig))
        return rig

    def close(self) -> None:
        for _, _, rigs in self._kept:
            for _, rig in rigs:
                rig.close()
        self._kept.clear()
