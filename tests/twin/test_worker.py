"""A rig's render thread (`twin.world.worker`): a run whose images are rendered, and whose decisions are made, on
the rig's worker while the simulation steps on is the run made on one thread, bit for bit — by region and whole,
with noise, with motion blur, with a pose target and a hand, on a kept station; a failure on the worker is raised
where its image is used, or at the end of the run; a worker refuses a forked child."""

from __future__ import annotations

import json
import multiprocessing
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from twin.errors import RenderError
from twin.experiment.loop import run
from twin.experiment.scenario import scenario
from twin.station.config import SceneConfig
from twin.world.cameras import C270Rig
from twin.world.kept import KeptStations
from twin.world.scene import Scene
from twin.world.worker import RenderWorker


def _case(name: str, render: str, width: int = 320, seconds: float = 4.0, **capture):
    sc = scenario(name)
    cams = replace(sc.cameras, render=render, capture=replace(sc.cameras.capture, **capture))
    return sc.with_(duration_s=seconds, cameras=cams, scene=replace(sc.scene, optics=sc.scene.optics.at_width(width)))


def _outputs(sc, out, background: bool, kept=None) -> dict:
    m = run(sc, out, record=False, make_plots=False, background=background, kept=kept)
    wall = m.pop("timing")
    assert ("waiting" in wall["wall_s"]) == background  # the run did use the worker (or not)
    m["capture"] = wall["capture"]
    return {"metrics": json.dumps(m, sort_keys=True, default=str), "samples": (out / "samples.csv").read_text(),
            "latency": (out / "latency.csv").read_text(), "events": (out / "events.log").read_text()}


@pytest.mark.parametrize("name,render,capture", [
    ("thesis-demo", "region", {}),
    ("figure-eight", "full", {}),
    ("steps", "region", {"noise_sigma": 2.0}),  # the noise drawn in the same order
    ("steps", "full", {"exposure_s": 0.02, "blur_samples": 3}),  # a copy of the world per blur sample
    ("pose-occlusion", "region", {}),  # a tag turned and a hand that hides it
])
def test_a_run_rendered_on_the_rigs_worker_is_the_run_on_one_thread(name, render, capture, tmp_path):
    sc = _case(name, render, **capture)
    one = _outputs(sc, tmp_path / "one", background=False)
    two = _outputs(sc, tmp_path / "two", background=True)
    for k in one:
        assert two[k] == one[k], f"{k} differ when the rig renders on its worker"


def test_a_kept_rig_with_a_worker_is_reset_and_gives_the_same_runs(tmp_path):
    kept = KeptStations()
    sc, other = _case("steps", "region", seconds=2.0), _case("figure-eight", "region", seconds=2.0)
    want = _outputs(sc, tmp_path / "new", background=False)["metrics"]
    assert _outputs(sc, tmp_path / "a", True, kept)["metrics"] == want
    _outputs(other, tmp_path / "b", True, kept)
    assert _outputs(sc, tmp_path / "c", True, kept)["metrics"] == want
    assert kept.reused >= 1
    kept.close()


def _rig(background: bool) -> tuple[Scene, C270Rig]:
    scene = Scene.build(SceneConfig(optics=SceneConfig().optics.at_width(320)))
    return scene, C270Rig(scene, render="region", background=background)


def test_images_asked_for_later_are_those_of_their_instant():
    scene, rig = _rig(True)
    ref_scene, ref = _rig(False)
    try:
        futures, want = [], []
        for k, p in enumerate(([0.0, 0.0, 1.2], [0.05, 0.02, 1.1], [-0.04, 0.03, 1.3])):
            for s, r in ((scene, rig), (ref_scene, ref)):
                s.set_target(np.array(p))
            futures.append(rig.image_later("cam_left", 0.0))  # the world moves on before the worker renders
            want.append(ref.image("cam_left", 0.0))
        scene.set_target(np.array([0.3, 0.3, 0.9]))
        for f, w in zip(futures, want):
            assert np.array_equal(rig.worker.take(f), w)
        ref_scene.set_target(np.array([0.3, 0.3, 0.9]))
        assert np.array_equal(rig.image("cam_right", 0.0), ref.image("cam_right", 0.0))  # waited for: the same
    finally:
        rig.close()
        ref.close()
    with pytest.raises(RenderError, match="background=True"):
        ref.image_later("cam_left", 0.0)


def test_a_failure_on_the_worker_is_raised_where_its_result_is_taken_or_at_the_drain():
    w = RenderWorker()

    def fails():
        raise RenderError("the GL context was lost")

    f = w.submit(fails)
    with pytest.raises(RenderError, match="context was lost"):
        w.take(f)
    w.drain()  # taken: not raised again
    w.submit(fails)  # nobody takes it (a capture the run ended before using)
    with pytest.raises(RenderError, match="context was lost"):
        w.drain()
    assert w.call(lambda a, b: a + b, 2, 3) == 5
    w.close()
    assert w.closed
    with pytest.raises(RenderError, match="closed"):
        w.submit(lambda: None)


def _use_in_child(w, q):
    try:
        w.submit(lambda: None)
        q.put("used")
    except RenderError as exc:
        q.put(str(exc))


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="no fork on this platform")
def test_a_worker_refuses_to_be_used_in_a_forked_child():
    w = RenderWorker()
    ctx = multiprocessing.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_use_in_child, args=(w, q))
    p.start()
    got = q.get(timeout=60)
    p.join(60)
    w.close()
    assert "does not survive a fork" in got


def test_twin_run_on_one_thread_writes_the_same_run(tmp_path):
    outs = {}
    for flag in ((), ("--one-thread",)):
        out = tmp_path / ("one" if flag else "two")
        r = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--seconds", "2", "--width", "160", "--calibration",
                            "truth", "--no-record", "--out", str(out), *flag], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert ("waiting" in json.loads((out / "timing.json").read_text())["wall_s"]) == (not flag)
        outs[bool(flag)] = [(out / f).read_text() for f in ("metrics.json", "samples.csv", "latency.csv")]
    assert outs[True] == outs[False]
