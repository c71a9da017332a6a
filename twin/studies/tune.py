"""Twin room: filter tuning — sweeps of vision and filter settings over closed-loop runs.

Each evaluation is a closed-loop run (the consumer's timing decides which frames are taken), scored by:
tracking RMS and lag, jitter (RMS of the TCP's acceleration), final drift, false rejections (cycles the
detector refused while the one target was in view), handshake rate, and whether the controller stopped.

The space is a TOML file of lists; every combination is a configuration::

    preset = ["thesis", "kalman"]                 # the base preset of each configuration
    "filters.max_step_mm" = [40.0, 80.0]          # any PipelineSettings field, dotted into its table
    "smoother.q_mm_s2" = [500.0, 2000.0]          # (applies to presets with a smoother)
    skew_compensation_s = [0.0, 0.071]

Evaluations run in a local process pool, or on a Dask cluster (``scheduler``); each is independent and
seeded, so both give the same results. Rows go to a CSV as they finish; a sweep that is interrupted
resumes from it, skipping what is there.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import logging
import tempfile
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from twin.errors import ConfigError, read_toml, unknown_name
from vision.pipeline import PipelineSettings
from vision.presets import PRESETS

log = logging.getLogger(__name__)

SCORES = ("tracking_rms_mm", "lag_s", "jitter_mm_s2", "final_drift_mm", "false_rejections", "handshake_hz", "fault")
DEFAULT_SPACE = {"preset": ["thesis", "kalman", "kalman-absolute"]}


def load_space(path: Path | str | None) -> dict[str, list]:
    if path is None:
        return dict(DEFAULT_SPACE)
    p = Path(path)
    data = read_toml(p, "search space")
    space = {}
    for k, v in data.items():
        space[k] = v if isinstance(v, list) else [v]
        if not space[k]:
            raise ConfigError(f"{p}: {k} has no values")
    for k in space:
        _check_key(k)
    return space


#: The station's tables a space may sweep beside the vision's (issue 28): a key ``scene.NAME`` or ``cameras.NAME``
#: (``scene.mounting.NAME`` one table deeper) is that setting of the scenario's ``[scene]`` or ``[cameras]`` table,
#: applied through the scenario file's own reader (`twin.experiment.scenario.from_dict`), so its names and values are
#: checked as a scenario file's are; ``cameras.width_px`` is the optics' width (a scenario's ``[scene] width_px``).
STATION_TABLES = ("scene", "cameras")


def _station_names(table: str) -> set[str]:
    from twin.experiment.scenario import CameraSettings
    from twin.station.config import SceneConfig
    from twin.station.lens import CaptureSettings

    if table == "scene":
        return {f.name for f in fields(SceneConfig)} - {"optics"} | {"width_px", "fov_reading"}
    return ({f.name for f in fields(CameraSettings)} - {"capture"}) | {f.name for f in fields(CaptureSettings)} | {
        "width_px"}


def _check_key(key: str) -> None:
    if key == "preset":
        return
    table = key.split(".", 1)[0]
    if table in STATION_TABLES:
        name = key.split(".")[1] if "." in key else ""
        names = _station_names(table)
        if name not in names:
            raise unknown_name(f"{table} setting", name or "(none)", names)
        return
    top = {f.name for f in fields(PipelineSettings)}
    if "." in key:
        table, name = key.split(".", 1)
        import vision.detect as d
        import vision.filters as f

        if table == "smoother":  # a setting of any registered smoother (a preset's applies where it has it)
            names = {"kind"} | {x.name for cls in f.SmootherSettings.KINDS.values() for x in fields(cls)}
        elif table in ("detection", "filters"):
            names = {x.name for x in fields({"detection": d.DetectionSettings, "filters": f.FilterSettings}[table])}
        else:
            raise unknown_name("settings table", table, ("detection", "filters", "smoother"))
        if name not in names:
            raise unknown_name(f"{table} setting", name, names)
    elif key not in top:
        raise unknown_name("setting", key, top | {"preset"})


def configurations(space: dict[str, list]) -> list[dict]:
    keys = sorted(space)
    return [dict(zip(keys, values)) for values in itertools.product(*(space[k] for k in keys))]


def config_id(config: dict) -> str:
    return hashlib.sha1(json.dumps(config, sort_keys=True).encode()).hexdigest()[:10]


def build_settings(config: dict) -> PipelineSettings:
    """PipelineSettings from a configuration: its base preset, then the dotted overrides as tables
    (through `vision.config.from_dict`, like presets and scenarios). A smoother setting on a preset
    whose smoother does not have it (or that has none) does not apply."""
    from vision.config import from_dict

    name = config.get("preset", "thesis")
    if name not in PRESETS:
        raise unknown_name("preset", name, PRESETS)
    base = PRESETS[name]
    tables: dict = {}
    for key, value in config.items():
        if key == "preset" or key.split(".", 1)[0] in STATION_TABLES:
            continue
        if "." in key:
            table, field_name = key.split(".", 1)
            current = getattr(base, table, None)
            if current is None or (table == "smoother" and field_name != "kind" and not hasattr(current, field_name)
                                   and "smoother.kind" not in config):
                continue  # a smoother setting on a preset without that smoother does not apply
            tables.setdefault(table, {})[field_name] = value
        else:
            tables[key] = value
    return from_dict(PipelineSettings, tables, f"configuration {json.dumps(config, sort_keys=True)}", base, ConfigError)


@dataclass(frozen=True)
class Task:
    config: dict
    scenario: str
    seed: int
    seconds: float
    width: int
    render: str = "region"  # exact either way (twin.world.region); region is the faster


def station_overrides(config: dict) -> dict:
    """The configuration's station keys as a scenario file's tables: ``{"scene": {...}, "cameras": {...}}``."""
    out: dict = {}
    for key, value in config.items():
        table = key.split(".", 1)[0]
        if table not in STATION_TABLES:
            continue
        path = key.split(".")[1:]
        if path == ["width_px"]:  # the optics' width, wherever it is named
            table = "scene"
        node = out.setdefault(table, {})
        for name in path[:-1]:
            node = node.setdefault(name, {})
        node[path[-1]] = value
    return out


def build_scenario(task: Task):
    """The scenario a task runs: its registered scenario at the task's seed, seconds, width and render mode, the
    configuration's vision settings, and its station keys applied as a scenario file's ``[scene]`` and
    ``[cameras]`` would be (checked by the same reader: a bad name or value is one `ConfigError`). A
    ``cameras.model`` from the catalogue (`twin.station.catalogue`) brings its own resolution and acquisition, the
    task's width then applying only through ``cameras.width_px``."""
    from twin.experiment.scenario import VisionSettings, from_dict, scenario, to_dict

    from twin.station.catalogue import with_model

    settings = build_settings(task.config)
    sc = scenario(task.scenario)
    sc = sc.with_(seed=task.seed, duration_s=task.seconds, cameras=replace(sc.cameras, render=task.render))
    station = station_overrides(task.config)
    model = station.get("cameras", {}).pop("model", None)
    if model is not None:  # a catalogue camera at its own resolution (cameras.width_px changes it)
        sc = with_model(sc, model)
    else:
        sc = sc.with_(scene=replace(sc.scene, optics=sc.scene.optics.at_width(task.width)))
    station = {k: v for k, v in station.items() if v}
    if station:
        doc = to_dict(sc)
        for table, values in station.items():
            _merge(doc.setdefault(table, {}), values)
        sc = from_dict(doc, f"configuration {json.dumps(task.config, sort_keys=True)}")
    return sc.with_(vision=VisionSettings(settings, sc.vision.calibration))


def _merge(into: dict, values: dict) -> None:
    for k, v in values.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v


def station_of(sc) -> str:
    """The station's calibration key (`twin.studies.calibration.station_key`): the cameras, their mounting, the
    image formation; two configurations with one station share one calibration."""
    from twin.studies.calibration import station_key

    return station_key(sc.scene, sc.cameras.lens, sc.cameras.capture)


_LOCAL = threading.local()


def kept_stations():
    """This thread's kept stations (`twin.world.kept`): a pool's worker builds each station's scene and rig once
    and runs every later evaluation of that station on them, reset (the same rows, bit for bit)."""
    kept = getattr(_LOCAL, "kept", None)
    if kept is None:
        from twin.world.kept import KeptStations

        kept = _LOCAL.kept = KeptStations()
    return kept


def release_stations() -> None:
    """Close this thread's kept stations (their GL contexts and maps)."""
    kept = getattr(_LOCAL, "kept", None)
    if kept is not None:
        kept.close()
        _LOCAL.kept = None


def evaluate(task: Task) -> dict:
    """One closed-loop run of a configuration on this thread's kept station; returns the CSV row (configuration,
    scores)."""
    import time

    from twin.experiment.loop import run
    from twin.studies.calibration import MADE

    sc = build_scenario(task)
    station = station_of(sc)
    made = MADE[0]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="twin-tune-") as d:
        m = run(sc, Path(d) / "run", record=False, make_plots=False, kept=kept_stations())
    cached = MADE[0] == made  # this run read the station's calibration (or used none)
    tr = m.get("tracking_mm") or {}
    states = m["vision"]["states"]
    rejections = states.get("not detected", 0) + (states.get("several objects", 0) if not sc.scene.distractors else 0)
    return {
        "config_id": config_id(task.config), "config": json.dumps(task.config, sort_keys=True),
        "scenario": task.scenario, "seed": task.seed, "seconds": task.seconds, "width": task.width,
        "tracking_rms_mm": tr.get("rms"), "lag_s": tr.get("lag_s"), "jitter_mm_s2": m.get("tcp_jitter_mm_s2"),
        "final_drift_mm": m.get("final_drift_norm_mm"), "false_rejections": rejections,
        "handshake_hz": m["frames"]["rate_hz"], "fault": (m["controller_fault"] or {}).get("name", ""),
        "render": task.render,
        # frames rendered whole although the mode is region (first frames, fallbacks, large windows)
        "full_frames": sum(v for k, v in m["timing"]["capture"].items() if k in ("full", "fallback")),
        "station": station, **_triangulation_figures(m), "calibration": "cached" if cached else "made",
        "wall_s": round(time.perf_counter() - t0, 3), "calibration_s": round(m["timing"]["wall_s"].get("calibration", 0.0), 3),
    }


def _triangulation_figures(m: dict) -> dict:
    """The triangulation error's figures a rig is judged by (`twin design`): the whole error's RMS (norm), the
    centroids' part in depth (RMS and mean), the skew's and the calibration's (norms), the disparity's error in
    pixels, and the target's mean depth (mm, left camera)."""
    tri = m.get("triangulation_error_mm") or {}
    split = tri.get("split") or {}
    norm = lambda part: (float(np.linalg.norm(split[part]["rms"])) if part in split else None)  # noqa: E731
    px = split.get("centroid_px") or {}
    return {"tri_rms_mm": float(np.linalg.norm(tri["rms"])) if tri.get("rms") else None,
            "tri_centroid_z_rms_mm": split["centroid"]["rms"][2] if "centroid" in split else None,
            "tri_centroid_z_mean_mm": split["centroid"]["mean"][2] if "centroid" in split else None,
            "tri_skew_rms_mm": norm("skew"), "tri_calibration_rms_mm": norm("calibration"),
            "disparity_mean_px": px.get("disparity_mean"), "disparity_std_px": px.get("disparity_std"),
            "disparity_rms_px": px.get("disparity_rms"), "depth_mean_mm": tri.get("depth_mean_mm")}


TRIANGULATION_FIELDS = ["tri_rms_mm", "tri_centroid_z_rms_mm", "tri_centroid_z_mean_mm", "tri_skew_rms_mm",
                        "tri_calibration_rms_mm", "disparity_mean_px", "disparity_std_px", "disparity_rms_px",
                        "depth_mean_mm"]
FIELDS = ["config_id", "config", "scenario", "seed", "seconds", "width", *SCORES, "render", "full_frames", "station",
          *TRIANGULATION_FIELDS]
#: What varies from run to run goes beside the evaluations (``timing.csv``), which stay the same on any pool: the
#: run's wall seconds, the calibration's part of them, and whether the station's calibration was made or cached.
TIMING_FIELDS = ["config_id", "scenario", "seed", "station", "calibration", "wall_s", "calibration_s"]


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _header(path: Path) -> list[str]:
    with open(path, newline="") as fh:
        return next(csv.reader(fh), [])


def sweep(space: dict[str, list], scenarios: list[str], seeds: int, out: Path, seconds: float = 20.0,
          width: int = 1280, scheduler: str | None = None, workers: int = 2, progress: bool = False,
          render: str = "region", configs: list[dict] | None = None) -> list[dict]:
    """Evaluate every configuration on every scenario and seed; returns the rows of those (the ones found in the
    folder and the ones run now; a folder's rows of another space are kept in its CSV but not returned).
    ``configs``: these configurations instead of the space's product (`twin design`'s candidates)."""
    from tqdm import tqdm

    out.mkdir(parents=True, exist_ok=True)
    path = out / "evaluations.csv"
    done = _read_csv(path)
    have = {(r["config_id"], r["scenario"], int(r["seed"])) for r in done}
    configs = configurations(space) if configs is None else configs
    tasks = [Task(c, s, k, seconds, width, render) for c in configs for s in scenarios for k in range(seeds)
             if (config_id(c), s, k) not in have]
    for t in tasks:
        build_scenario(t)  # refuse a bad space (vision or station) before any run starts
    from twin.experiment.scenario import scenario

    for name in scenarios:
        scenario(name)  # and a scenario that does not exist
    if done:
        log.info("resuming: %d evaluation(s) in %s, %d to go", len(done), path, len(tasks))
    new_file = not path.exists()
    # a sweep resumed from an older file goes on in that file's columns
    fields = FIELDS if new_file else (_header(path) or FIELDS)
    timing = out / "timing.csv"
    new_timing = not timing.exists()
    with open(path, "a", newline="") as fh, open(timing, "a", newline="") as th:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        wt = csv.DictWriter(th, fieldnames=TIMING_FIELDS, extrasaction="ignore")
        if new_file:
            w.writeheader()
        if new_timing:
            wt.writeheader()
        bar = tqdm(total=len(tasks), desc="evaluations", unit="run", disable=not progress)
        for row in _run_tasks(tasks, scheduler, workers):
            w.writerow(row)
            fh.flush()
            if "wall_s" in row:
                wt.writerow(row)
                th.flush()
            bar.update(1)
        bar.close()
    rows = _read_csv(path)
    key = {(config_id(c), s, k) for c in configs for s in scenarios for k in range(seeds)}
    return [r for r in rows if (r["config_id"], r["scenario"], int(r["seed"])) in key]


def throughput(out: Path, elapsed_s: float, workers: int, since: int = 0) -> dict:
    """The sweep's pace from ``timing.csv`` (its rows from ``since`` on: this sweep's): runs a minute of the
    sweep's wall time, and without the calibrations (their seconds shared over the workers); the calibration
    cache's hit rate (a station's calibration found made against made by this run)."""
    rows = _read_csv(Path(out) / "timing.csv")[since:]
    if not rows or elapsed_s <= 0:
        return {"runs": len(rows)}
    cal = sum(float(r["calibration_s"] or 0.0) for r in rows)
    cached = sum(1 for r in rows if r["calibration"] == "cached")
    return {"runs": len(rows), "runs_per_min": 60.0 * len(rows) / elapsed_s,
            "runs_per_min_without_calibration": 60.0 * len(rows) / max(elapsed_s - cal / max(workers, 1), 1e-9),
            "calibrations_made": len(rows) - cached, "cache_hit_rate": cached / len(rows),
            "stations": len({r["station"] for r in rows})}


def failed_row(task: Task, exc: BaseException) -> dict:
    """The row of an evaluation that raised: its configuration, no scores, and the reason in ``fault`` (one line,
    ``error: ...``), so that one bad evaluation never costs the others (a fault ranks as 1 m). A resumed sweep
    keeps it: delete its row to run it again."""
    reason = " ".join(f"error: {type(exc).__name__}: {exc}".split())[:300]
    log.warning("evaluation %s on %s seed %d failed: %s", config_id(task.config), task.scenario, task.seed, reason)
    return {"config_id": config_id(task.config), "config": json.dumps(task.config, sort_keys=True),
            "scenario": task.scenario, "seed": task.seed, "seconds": task.seconds, "width": task.width,
            "fault": reason, "render": task.render}


def _run_tasks(tasks: list[Task], scheduler: str | None, workers: int):
    if not tasks:
        return
    if scheduler:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(evaluate, tasks, pure=False)
            task_of = dict(zip((f.key for f in futures), tasks))
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # noqa: BLE001 - the evaluation's own error (or its worker's loss): a row
                    yield failed_row(task_of[fut.key], exc)
        return
    if workers <= 1:
        try:
            for t in tasks:
                try:
                    row = evaluate(t)
                except Exception as exc:  # noqa: BLE001 - as above
                    row = failed_row(t, exc)
                yield row
        finally:
            release_stations()  # the caller's own thread: its GL contexts go with the sweep
        return
    pool = _pool(workers)
    futures = [pool.submit(evaluate, t) for t in tasks]
    done = False
    try:
        for t, fut in zip(tasks, futures):
            try:
                yield fut.result()
            except BrokenProcessPool as exc:  # a worker died (the others' rows say so too): a new pool next time
                shutdown_pools(wait=False)
                yield failed_row(t, exc)
            except Exception as exc:  # noqa: BLE001 - as above
                yield failed_row(t, exc)
        done = True
    finally:
        if not done:  # the caller stopped early (or was interrupted): nothing more is started for it
            for fut in futures:
                fut.cancel()


#: The process pool of this process, started by the first sweep and kept for the next ones (its workers keep their
#: stations: `kept_stations`), with what it was started in: its size, the environment and the working folder (a
#: worker has the ones of its start; a sweep in others replaces it); shut down when the process exits.
_POOL: dict = {}  # "key" and "pool" while there is one


def _pool_key(workers: int) -> tuple:
    import os

    return workers, tuple(sorted(os.environ.items())), os.getcwd()


def _pool(workers: int) -> ProcessPoolExecutor:
    key = _pool_key(workers)
    if _POOL.get("key") != key:
        import atexit
        import multiprocessing

        if not _POOL:
            atexit.register(shutdown_pools)
        shutdown_pools()
        _POOL["pool"] = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_one_thread_each)
        _POOL["key"] = key
    return _POOL["pool"]


def shutdown_pools(wait: bool = True) -> None:
    """Stop the kept pool's workers (at exit, or to free their memory sooner; without waiting where one died)."""
    pool = _POOL.pop("pool", None)
    _POOL["key"] = None
    if pool is not None:
        pool.shutdown(wait=wait, cancel_futures=True)


def _one_thread_each() -> None:
    """A pool's worker renders and thresholds on one thread: the workers are as many as the cores, and Mesa's
    rasteriser and OpenCV would otherwise each start a thread per core in every worker. A user's own
    ``LP_NUM_THREADS`` is kept."""
    import os

    os.environ.setdefault("LP_NUM_THREADS", "1")
    import cv2

    cv2.setNumThreads(1)


def rank(rows: list[dict]) -> list[dict]:
    """Configurations by mean tracking RMS over their evaluations (a fault counts as 1 m); ties by id."""
    by = {}
    for r in rows:
        by.setdefault(r["config_id"], []).append(r)
    table = []
    for cid, rs in by.items():
        def mean(key, rs=rs):
            vals = [float(r[key]) for r in rs if r[key] not in ("", "None", None)]
            return float(np.mean(vals)) if vals else float("nan")

        faults = sum(1 for r in rs if r["fault"])
        score = np.mean([float(r["tracking_rms_mm"]) if r["tracking_rms_mm"] not in ("", "None") and not r["fault"]
                         else 1000.0 for r in rs])
        table.append({"config_id": cid, "config": json.loads(rs[0]["config"]), "score_mm": float(score),
                      "tracking_rms_mm": mean("tracking_rms_mm"), "lag_s": mean("lag_s"),
                      "jitter_mm_s2": mean("jitter_mm_s2"), "final_drift_mm": mean("final_drift_mm"),
                      "false_rejections": mean("false_rejections"), "handshake_hz": mean("handshake_hz"),
                      "faults": faults, "evaluations": len(rs)})
    return sorted(table, key=lambda t: (round(t["score_mm"], 9), t["config_id"]))


def pareto_front(x, y) -> list[int]:
    """Indices of the points no other point dominates, both coordinates to be made small."""
    n = len(x)
    return [i for i in range(n)
            if not any((x[j] <= x[i] and y[j] < y[i]) or (x[j] < x[i] and y[j] <= y[i]) for j in range(n))]


def pareto_plot(path: Path, ranked: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([t["jitter_mm_s2"] for t in ranked])
    y = np.array([t["score_mm"] for t in ranked])
    front = pareto_front(x, y)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    ax.scatter(x, y, c="0.6", s=20, label="configurations")
    f = sorted(front, key=lambda i: x[i])
    ax.plot(x[f], y[f], "o-", color="tab:red", label="Pareto front")
    for i in f:
        ax.annotate(ranked[i]["config"].get("preset", ""), (x[i], y[i]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("jitter: RMS TCP acceleration (mm/s²)")
    ax.set_ylabel("tracking RMS (mm, faults as 1000)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_best(out: Path, ranked: list[dict], rows: list[dict]) -> Path:
    from vision.presets import save_preset

    best = ranked[0]
    path = out / "best_preset.toml"
    scen = sorted({r["scenario"] for r in rows})
    save_preset(path, build_settings(best["config"]),
                comment=f"best of {len(ranked)} configurations by `twin tune` on {', '.join(scen)}\n"
                        f"configuration {json.dumps(best['config'], sort_keys=True)}: mean tracking RMS "
                        f"{best['score_mm']:.1f} mm")
    return path
