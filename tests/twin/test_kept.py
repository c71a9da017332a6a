"""Kept stations (`twin.world.kept`): a run on a kept scene and rig, reset, is the run on new ones, bit for bit —
in both render modes, after other runs of the same station and of another one, with noise drawn from the rig's
generator."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from twin.experiment.loop import run
from twin.experiment.scenario import scenario
from twin.world.kept import KeptStations


def _case(name: str, render: str, width: int, noise: float = 0.0, seconds: float = 4.0):
    sc = scenario(name)
    cams = replace(sc.cameras, render=render, capture=replace(sc.cameras.capture, noise_sigma=noise))
    return sc.with_(duration_s=seconds, cameras=cams, scene=replace(sc.scene, optics=sc.scene.optics.at_width(width)))


def _metrics(sc, out, kept=None) -> str:
    m = run(sc, out, record=False, make_plots=False, kept=kept)
    m["capture"] = m.pop("timing")["capture"]  # the frames rendered by region and whole: a new rig's counts
    return json.dumps(m, sort_keys=True, default=str)


@pytest.mark.parametrize("render", ["region", "full"])
def test_a_run_on_kept_parts_is_the_run_on_new_ones(render, tmp_path):
    kept = KeptStations(limit=1)
    first, other = _case("figure-eight", render, 320), _case("steps", render, 320)
    other_station = first.with_(scene=replace(first.scene, target_diameter_mm=100.0))  # another scene (and the
    # same calibration): the first one dropped
    fresh = {id(c): _metrics(c, tmp_path / f"new{k}") for k, c in enumerate((first, other))}
    for k, sc in enumerate((first, other, other_station, first, first)):
        got = _metrics(sc, tmp_path / f"kept{k}", kept)
        if id(sc) in fresh:
            assert got == fresh[id(sc)], f"run {k} on kept parts differs"
    assert kept.built == 3 and kept.reused == 2  # the third station pushed the first out (limit 1), then kept again
    kept.close()


def test_a_kept_rig_draws_its_noise_from_the_new_generator(tmp_path):
    kept = KeptStations()
    sc = _case("steps", "full", 320, noise=2.0, seconds=2.0)
    want = _metrics(sc, tmp_path / "new")
    assert _metrics(sc, tmp_path / "a", kept) == want
    assert _metrics(sc, tmp_path / "b", kept) == want  # the second run's noise is the first's: the rig was reset
    with pytest.raises(ValueError, match="not one this store keeps"):
        kept.rig(object(), {}, sc.cameras.capture, "mujoco", np.random.default_rng(1), "full")
    kept.close()
