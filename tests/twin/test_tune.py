"""Filter tuning: reproducible sweeps, resume, the preset round trip through `twin run`, and Dask."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from twin.studies.tune import config_id, rank, sweep, write_best

SPACE = {"preset": ["thesis", "kalman-absolute"]}
SCENARIOS = ["figure-eight", "steps"]
KW = dict(seconds=8.0, width=320)


def _rows(path):
    with open(path, newline="") as fh:
        return sorted(csv.DictReader(fh), key=lambda r: (r["config_id"], r["scenario"], r["seed"]))


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune")
    rows = sweep(SPACE, SCENARIOS, 1, out, workers=2, **KW)
    return out, rows


def test_sweep_ranks_reproducibly_and_beats_the_thesis(local, tmp_path):
    out, rows = local
    again = sweep(SPACE, SCENARIOS, 1, tmp_path, workers=1, **KW)
    assert _rows(out / "evaluations.csv") == _rows(tmp_path / "evaluations.csv")
    ranked, ranked2 = rank(rows), rank(again)
    assert [t["config_id"] for t in ranked] == [t["config_id"] for t in ranked2]
    thesis = next(t for t in ranked if t["config"] == {"preset": "thesis"})
    assert ranked[0]["config"] == {"preset": "kalman-absolute"}
    assert thesis["score_mm"] / ranked[0]["score_mm"] > 1.2


def test_interrupted_sweep_resumes(local, tmp_path):
    out, rows = local
    lines = (out / "evaluations.csv").read_text().splitlines()
    (tmp_path / "evaluations.csv").write_text("\n".join(lines[:-1]) + "\n")  # the last evaluation lost
    resumed = sweep(SPACE, SCENARIOS, 1, tmp_path, workers=1, **KW)
    assert len(resumed) == len(rows)
    assert _rows(tmp_path / "evaluations.csv") == _rows(out / "evaluations.csv")


def test_best_preset_is_loaded_and_reproduced_by_twin_run(local, tmp_path):
    out, rows = local
    ranked = rank(rows)
    preset = write_best(tmp_path, ranked, rows)
    row = next(r for r in rows if r["config_id"] == ranked[0]["config_id"] and r["scenario"] == "steps")
    r = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--scenario", "steps", "--seconds", "8", "--width", "320",
                        "--seed", "0", "--no-record", "--vision-preset", str(preset), "--out", str(tmp_path / "run")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["tracking_mm"]["rms"] == pytest.approx(float(row["tracking_rms_mm"]), abs=1e-6)


def test_dask_gives_the_local_pool_results(local, tmp_path):
    distributed = pytest.importorskip("distributed")
    out, rows = local
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        sweep(SPACE, SCENARIOS, 1, tmp_path, scheduler=cluster.scheduler_address, **KW)
    assert _rows(tmp_path / "evaluations.csv") == _rows(out / "evaluations.csv")


def test_bad_space_is_refused_before_running(tmp_path):
    from twin.errors import ConfigError
    from twin.studies.tune import load_space

    f = tmp_path / "s.toml"
    f.write_text('"filters.max_stp_mm" = [40.0]\n')
    with pytest.raises(ConfigError, match="did you mean 'max_step_mm'"):
        load_space(f)
    assert config_id({"preset": "thesis"}) == config_id({"preset": "thesis"})


def test_reduced_resolution_scores_stay_within_the_stated_tolerance(tmp_path):
    """`twin tune` evaluates at 640 x 480 by default: on the station as drawn, with the true calibration, it
    ranks the configurations as the full 1280 x 960 rendering does on the same seeds; a robust filter's tracking
    RMS stays within 10 % (measured 1-3 %), the thesis preset's within 40 % (measured +22 % on figure-eight,
    +35 % on steps: its whole-pixel centroids are twice as coarse at 640 px and its limiter amplifies it; at
    960 px it is within 9 %, see the README)."""
    from dataclasses import replace

    from twin.experiment.scenario import REGISTRY, save_toml
    from twin.station.mounting import MountingErrors

    drawn = []
    for name in SCENARIOS:
        s = REGISTRY[name]
        s = s.with_(scene=replace(s.scene, mounting=MountingErrors.none()), vision=replace(s.vision, calibration="truth"))
        save_toml(s, tmp_path / f"{name}.toml")
        drawn.append(str(tmp_path / f"{name}.toml"))
    kw = dict(seconds=20.0, workers=2)
    half = sweep(SPACE, drawn, 1, tmp_path / "640", width=640, **kw)
    full = sweep(SPACE, drawn, 1, tmp_path / "1280", width=1280, **kw)
    key = lambda r: (r["config_id"], r["scenario"])  # noqa: E731
    f = {key(r): float(r["tracking_rms_mm"]) for r in full}
    for r in half:
        bound = 0.40 if "thesis" in r["config"] else 0.10
        assert abs(float(r["tracking_rms_mm"]) / f[key(r)] - 1.0) < bound, (r["config"], r["scenario"])
    assert [t["config_id"] for t in rank(half)] == [t["config_id"] for t in rank(full)]


def test_an_evaluation_that_raises_is_a_row_with_its_reason_and_the_sweep_goes_on(tmp_path, monkeypatch):
    """Issue 24: one evaluation that raises does not abort a Dask sweep; the others' results are kept."""
    distributed = pytest.importorskip("distributed")
    import twin.studies.tune as tune

    real = tune.evaluate
    bad = config_id({"preset": "kalman-absolute"})

    def evaluate(task):
        if config_id(task.config) == bad:
            raise RuntimeError("the worker's disk is full\nsecond line")
        return real(task)

    monkeypatch.setattr(tune, "evaluate", evaluate)  # the cluster's workers are threads of this process
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        rows = sweep(SPACE, ["steps"], 1, tmp_path, scheduler=cluster.scheduler_address, seconds=2.0, width=320)
    by = {r["config_id"]: r for r in rows}
    assert len(rows) == 2 and set(by) == {bad, config_id({"preset": "thesis"})}
    assert by[bad]["fault"] == "error: RuntimeError: the worker's disk is full second line"
    assert by[bad]["tracking_rms_mm"] == ""
    good = by[config_id({"preset": "thesis"})]
    assert good["fault"] == "" and float(good["handshake_hz"]) > 0
    ranked = rank(rows)
    assert ranked[-1]["config_id"] == bad and ranked[-1]["faults"] == 1


def test_the_pool_is_kept_for_the_next_sweep_and_renewed_in_another_environment(tmp_path, monkeypatch):
    from twin.studies import tune

    kw = dict(seconds=2.0, width=320, workers=2)
    a = sweep({"preset": ["thesis"]}, ["steps"], 1, tmp_path / "a", **kw)
    first = tune._POOL["pool"]
    b = sweep({"preset": ["kalman"]}, ["steps"], 1, tmp_path / "b", **kw)
    assert tune._POOL["pool"] is first  # the same workers (and their stations)
    monkeypatch.setenv("TWIN_TEST_POOL", "another environment")  # a worker has its start's environment
    c = sweep({"preset": ["thesis"]}, ["steps"], 1, tmp_path / "c", **kw)
    assert tune._POOL["pool"] is not first
    assert not a[0]["fault"] and not b[0]["fault"]
    assert c[0] == a[0]  # a kept station runs as a new one
    tune.shutdown_pools()
    assert "pool" not in tune._POOL
