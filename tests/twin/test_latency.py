"""Issue 17, first part: the latency of every frame, end to end (`twin.experiment.metrics.latency_rows`).

A closed-loop run with the thesis's files and its RAPID module: every frame's ten stages are in time order,
the intervals add up to the whole to 1 µs of simulated time, and the intervals the design fixes are what
the scenario's timing says (the capture skew, the processing budget, the controller's 10 ms poll); the
frames counted are the frames the controller read and moved to; latency.csv holds the same rows.
"""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from twin.experiment.metrics import STAGES


@pytest.fixture(scope="module")
def latency_run(tmp_path_factory):
    from twin.experiment.loop import run
    from twin.experiment.scenario import VisionSettings, scenario

    sc = scenario("thesis-demo")
    sc = sc.with_(duration_s=10.0, scene=replace(sc.scene, optics=sc.scene.optics.at_width(320)),
                  vision=VisionSettings(sc.vision.preset, "truth"))
    out = tmp_path_factory.mktemp("latency")
    m = run(sc, out, record=False, make_plots=False)
    with open(out / "latency.csv", newline="") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    return sc, m, rows, json.loads((out / "metrics.json").read_text())


def test_every_frames_stages_are_in_order_and_add_up(latency_run):
    sc, m, rows, _ = latency_run
    assert len(rows) >= 20 and m["latency"]["frames"] == len(rows)
    assert m["latency"]["out_of_order"] == 0
    cols = [f"{s.replace(' ', '_')}_s" for s in STAGES]
    t = np.array([[r[c] for c in cols] for r in rows])
    d = np.diff(t, axis=1)
    assert np.all(d >= -1e-9), "a stage before the one it follows"
    assert np.allclose(d.sum(axis=1), t[:, -1] - t[:, 0], atol=1e-6, rtol=0)
    # what the design fixes: the right image 71 ms after the left; the producer waits the skew again and its
    # processing budget before deciding; the frame is written when it is decided unless semaphoreB is awaited
    timing = sc.cameras.capture.skew_s, sc.timing.processing_s
    assert np.allclose(t[:, 1] - t[:, 0], timing[0], atol=1e-9)
    assert np.allclose(t[:, 2] - t[:, 1], timing[0] + timing[1], atol=1e-9)
    # the controller sees semaphoreA within one poll of the RAPID loop (WaitTime 0.01) once it polls again
    seen = t[:, 4] - t[:, 3]
    assert np.median(seen) <= sc.timing.consumer_poll_s + 1e-9
    # the thesis's module reads the buffer and plans the move in the same instant (no instruction takes time)
    assert np.allclose(t[:, 5], t[:, 4]) and np.allclose(t[:, 6], t[:, 5])


def test_the_frames_are_the_frames_moved_to(latency_run):
    _, m, rows, metrics = latency_run
    assert [int(r["frame"]) for r in rows] == sorted(int(r["frame"]) for r in rows)
    assert len(rows) <= m["frames"]["received"] <= m["frames"]["sent"]
    assert m["frames"]["received"] - len(rows) <= 3  # the last frames' moves end after the run
    assert metrics["latency"]["intervals_ms"]["left exposure -> right exposure"]["median"] == pytest.approx(71.0)
    # the frames follow one another at the producer's period when it does not wait: skew twice + processing
    assert metrics["latency"]["frame_period_ms"]["median"] == pytest.approx(192.0)


def test_a_transport_without_files_has_no_file_stages(tmp_path):
    """Over the socket there is no semaphore to see: the latency table is left out rather than made up."""
    from twin.experiment.loop import run
    from twin.experiment.scenario import ControllerSettings, VisionSettings, scenario

    sc = scenario("thesis-demo")
    sc = sc.with_(duration_s=4.0, scene=replace(sc.scene, optics=sc.scene.optics.at_width(160)),
                  vision=VisionSettings(sc.vision.preset, "truth"),
                  controller=replace(sc.controller, transport="socket", program="thesis-socket"))
    assert isinstance(sc.controller, ControllerSettings)
    m = run(sc, tmp_path, record=False, make_plots=False)
    assert m["latency"] is None
    assert (tmp_path / "latency.csv").read_text().count("\n") == 1  # the header
