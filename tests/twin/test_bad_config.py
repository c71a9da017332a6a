"""Issue 15: a corpus of bad configuration values — scenarios, presets, operator CSVs, calibration files and
command-line flags. Each gives one line naming the key (or file) and what is accepted; a few are accepted on
purpose, with the reason beside them, and tested to be read right. Then every command with an output
folder, run with every class of bad ``--out``: one line, exit 2, no traceback.
"""

from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from controller.errors import ControllerError
from twin.errors import TwinError
from vision.errors import VisionError

ROOTS = (TwinError, VisionError, ControllerError)
ROOT = Path(__file__).resolve().parents[2]

# ---------------------------------------------------------------------- scenario TOML: (text, the words expected)
SCENARIOS = [
    ('[controller]\nstrict = "no"', "strict must be true or false"),
    ("[controller]\nstrict = 0", "strict must be true or false"),
    ("seed = 1.5", "seed must be an integer"),
    ('seed = "1"', "seed must be an integer"),
    ("seed = -1", "seed must be a whole number >= 0"),
    ("duration_s = true", "duration_s must be a number"),
    ('duration_s = "thirty"', "duration_s must be a number"),
    ("duration_s = 1e9", "duration_s must be in [0.1, 3600]"),
    ("duration_s = nan", "duration_s must be in [0.1, 3600]"),
    ("[operator]\ntremor_hz = [8]", "tremor_hz must be a list of 2 values"),
    ('[operator]\ntremor_hz = ["8", "12"]', "tremor_hz must be a list whose items are each a number"),
    ("[operator]\nspeed_scale = 0", "speed_scale must be in [0.05, 20]"),
    ('[operator]\nname = "moonwalk"', "moonwalk"),
    ("[scene]\nbaseline_mm = 0", "baseline_mm must be in [1, 2000]"),
    ('[scene]\narc_height_mm = "2000"', "arc_height_mm must be a number"),
    ("[scene]\nwidth_px = 640.5", "width_px"),
    ('[scene]\nfov_reading = "sideways"', "fov_reading"),
    ("[scene]\nbaseline = 70", "did you mean 'baseline_mm'"),
    ('[cameras]\nrenderer = "povray"', "renderer"),
    ("[cameras]\nexposure_s = 1e9", "exposure_s must be in [0, 0.03333]"),
    ("[cameras]\nnoise_sigma = nan", "noise_sigma must be in [0, 255]"),
    ("[cameras]\nskew_s = -0.1", "skew_s must be in [0, 10]"),
    ("[cameras]\nlens = 3", "lens must be a string"),
    ('[controller]\nbuffer = "../x.txt"', "../x.txt"),
    ('[controller]\ntransport = "pigeon"', "pigeon"),
    ('[controller]\nprogram = "no-such-program"', "no-such-program"),
    ("[controller]\noverride = true", "override must be a number"),
    ("[timing]\nprocessing_s = -1", "processing_s"),
    ("[controler]\nstrict = true", "did you mean 'controller'"),
    ("scene = 3", "scene"),
    ("seed = ", "is not valid TOML"),
    ('[vision]\npreset = "no-such-preset"', "no-such-preset"),
    ('[vision]\ncalibration = "missing.yaml"', "missing.yaml"),
]

PRESETS = [
    ('absolute = "no"', "absolute must be true or false"),
    ("iterations = 1e9", "iterations must be an integer"),
    ("iterations = 1000000000", "iterations must be a whole number in 1..1000"),
    ("iterations = 0", "iterations must be a whole number in 1..1000"),
    ("frame_digits = 18", "frame_digits"),
    ('triangulation = "magic"', "unknown triangulation 'magic'"),
    ("skew_compensation_s = 5", "skew_compensation_s must be in [0, 1]"),
    ('[detection]\nthreshold = "0.6"', "threshold must be a number"),
    ("[detection]\nmin_blob_px = 2000.5", "min_blob_px must be an integer"),
    ('[detection]\nround_centroid = "yes"', "round_centroid must be true or false"),
    ("[filters]\nwindow = 6.0", "window must be an integer"),
    ("[filters]\ninitial_point_mm = [0, 0]", "initial_point_mm must be a list of 3 values"),
    ('[smoother]\nkind = "psychic"', "psychic"),
    ("[detection]\nthreshhold = 0.5", "did you mean 'threshold'"),
]


def _write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def _one_line_error(fn, *words):
    with pytest.raises(ROOTS) as ei:
        fn()
    msg = str(ei.value)
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    return msg


@pytest.mark.parametrize("text,words", SCENARIOS, ids=[t.split("\n")[-1][:30] for t, _ in SCENARIOS])
def test_bad_scenario_value_is_one_line_naming_it(tmp_path, text, words):
    from twin.experiment.scenario import load_toml

    p = _write(tmp_path, "bad.toml", text + "\n")

    def load():
        sc = load_toml(p)
        sc.scene, sc.operator  # noqa: B018 - everything is validated when read
        return sc

    _one_line_error(load, words)


@pytest.mark.parametrize("text,words", PRESETS, ids=[t.split("\n")[-1][:30] for t, _ in PRESETS])
def test_bad_preset_value_is_one_line_naming_it(tmp_path, text, words):
    from vision.presets import resolve

    p = _write(tmp_path, "preset.toml", text + "\n")
    _one_line_error(lambda: resolve(str(p)), words)


def test_a_scenario_that_is_not_utf8_is_named(tmp_path):
    from twin.experiment.scenario import load_toml

    p = _write(tmp_path, "latin1.toml", 'name = "caf\xe9"\n'.encode("latin-1"))
    _one_line_error(lambda: load_toml(p), "is not a UTF-8 text file")


# ---------------------------------------------------------------------- operator CSV
CSVS = [
    (b"0,1O0,0,0\n1,0,0,0\n2,0,0,0\n", ["bad.csv:1", "'1O0'"]),  # a typo in the first row is not a header
    (b"t_s,x_mm,y_mm,z_mm\n0,0,0,0\n1,0,x,0\n", ["bad.csv:3", "'x'"]),
    (b"\xff\xfe0,0,0,0\n", ["not UTF-8"]),
    (b"0,0,0\n1,0,0\n", ["expected 4 columns"]),
    (b"0,0,0,0\n0,1,1,1\n", ["strictly increasing"]),
    (b"0,0,0,0\n", ["at least 2 rows"]),
    (b"0,0,0,0\n1,nan,0,0\n", ["finite"]),
    (b"t_s,x_mm,y_mm,z_mm\n", ["at least 2 rows"]),
]


@pytest.mark.parametrize("data,words", CSVS, ids=[str(i) for i in range(len(CSVS))])
def test_bad_operator_csv_is_one_line_naming_the_row(tmp_path, data, words):
    from twin.station.operator import csv_path

    p = _write(tmp_path, "bad.csv", data)
    _one_line_error(lambda: csv_path(p), *words)


def test_a_csv_with_a_byte_order_mark_keeps_its_first_row(tmp_path):
    """Accepted on purpose: spreadsheet programs write the mark; it is not part of the first cell."""
    from twin.station.operator import csv_path

    p = _write(tmp_path, "bom.csv", "\ufeff0,10,20,30\n1,11,21,31\n".encode("utf-8"))
    path = csv_path(p)
    assert np.allclose(path(0.0), [10, 20, 30]) and np.allclose(path(1.0), [11, 21, 31])
    p = _write(tmp_path, "bomheader.csv", "\ufefft_s,x_mm,y_mm,z_mm\n0,10,20,30\n1,11,21,31\n".encode("utf-8"))
    assert np.allclose(csv_path(p)(0.0), [10, 20, 30])


# ---------------------------------------------------------------------- calibration files
def _rig():
    from vision.camera import BouguetCamera, StereoRig

    cam = BouguetCamera((1100.0, 1100.0), (640.0, 480.0), (0.01, -0.02, 0.0, 0.0, 0.0), 0.0, (1280, 960))
    return StereoRig(cam, cam, (0.0, 0.0, 0.0), (-70.0, 0.0, 0.0))


def _yaml_text(T="[-70., 0., 0.]", extra="", R="[1., 0., 0., 0., 1., 0., 0., 0., 1.]", K00="1100."):
    mat = lambda rows, cols, data: (f"!!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n"  # noqa: E731
                                    f"   data: {data}\n")
    return ("%YAML:1.0\n---\nimage_width: 1280\nimage_height: 960\n"
            f"K_left: {mat(3, 3, f'[{K00}, 0., 640., 0., 1100., 480., 0., 0., 1.]')}"
            f"dist_left: {mat(1, 5, '[0., 0., 0., 0., 0.]')}"
            f"K_right: {mat(3, 3, '[1100., 0., 640., 0., 1100., 480., 0., 0., 1.]')}"
            f"dist_right: {mat(1, 5, '[0., 0., 0., 0., 0.]')}"
            f"R: {mat(3, 3, R)}T: {mat(3, 1, T)}{extra}")


CALIBRATIONS = [
    ("metres.yaml", _yaml_text(T="[-0.07, 0., 0.]"), ["T is 0.07 long", "not metres"]),
    ("furlongs.yaml", _yaml_text(extra='T_units: "furlongs"\n'), ["T_units 'furlongs'", '"mm"']),
    ("notrot.yaml", _yaml_text(R="[1., 0., 0., 0., 2., 0., 0., 0., 1.]"), ["'R' is not a rotation"]),
    ("nonfinite.yaml", _yaml_text(K00=".nan"), ["'K_left'", "not finite"]),
    ("size0.yaml", _yaml_text().replace("image_width: 1280", "image_width: 0"), ["image size"]),
    ("calib.json", "{}", ["accepted are .yaml, .yml, .xml and .mat"]),
    ("garbage.yaml", "this: [is not\n", ["is not an OpenCV YAML/XML file"]),
]


@pytest.mark.parametrize("name,text,words", CALIBRATIONS, ids=[c[0] for c in CALIBRATIONS])
def test_bad_calibration_file_is_one_line_naming_it(tmp_path, name, text, words):
    from vision.calibration import load_stereo

    p = _write(tmp_path, name, text)
    _one_line_error(lambda: load_stereo(p), name, *words)


def test_mat_calibration_with_a_string_field_or_metres(tmp_path):
    from scipy.io import savemat

    from vision.calibration import load_stereo, save_mat

    rig = _rig()
    good = tmp_path / "good.mat"
    save_mat(good, rig, (1280, 960))
    from scipy.io import loadmat

    data = {k: v for k, v in loadmat(str(good)).items() if not k.startswith("__")}
    savemat(str(tmp_path / "string.mat"), {**data, "T": "seventy"})
    _one_line_error(lambda: load_stereo(tmp_path / "string.mat"), "string.mat", "'T' must hold numbers")
    no_units = {k: v for k, v in data.items() if k != "T_units"}
    savemat(str(tmp_path / "metres.mat"), {**no_units, "T": np.array([[-0.07], [0.0], [0.0]])})
    _one_line_error(lambda: load_stereo(tmp_path / "metres.mat"), "metres.mat", "not metres")
    savemat(str(tmp_path / "m.mat"), {**data, "T": np.array([[-0.07], [0.0], [0.0]]), "T_units": "m"})
    assert np.allclose(load_stereo(tmp_path / "m.mat").T, (-70.0, 0.0, 0.0))  # accepted: said in metres
    assert np.allclose(load_stereo(good).T, rig.T)


def test_calibration_used_at_another_image_size_is_refused(tmp_path):
    from vision.calibration import load_stereo, save_yaml
    from vision.pipeline import VisualServoing

    save_yaml(tmp_path / "rig.yaml", _rig(), (1280, 960))
    rig = load_stereo(tmp_path / "rig.yaml")
    vs = VisualServoing(rig, "thesis")
    small = np.zeros((480, 640), np.uint8)
    _one_line_error(lambda: vs.step(small, small), "640x480", "made at 1280x960")
    full = np.zeros((960, 1280), np.uint8)
    assert vs.step(full, full).state.value  # the size it was made at is accepted


# ---------------------------------------------------------------------- command-line flags
FLAGS = [
    (["run", "--seconds", "nan"], "--seconds"),
    (["run", "--seconds", "-1"], "--seconds"),
    (["run", "--seed", "1.5"], "--seed"),
    (["run", "--width", "10"], "--width"),
    (["run", "--scenario", "no-such-scenario"], "no-such-scenario"),
    (["run", "--vision-preset", "no-such-preset", "--seconds", "1"], "no-such-preset"),
    (["geometry", "--baselines", ""], "--baselines"),
    (["geometry", "--heights", "1000,x"], "--heights"),
    (["tune", "--seeds", "0"], "--seeds"),
    (["tune", "--workers", "0"], "--workers"),
    (["calibrate", "--square", "0"], "--square"),
    (["calibrate", "--square", "nan"], "--square"),
    (["scene", "--baseline-mm", "abc"], "--baseline-mm"),
    (["consumer", "--dir", "{tmp}", "--poll-s", "0"], "--poll-s"),
    (["consumer", "--dir", "{tmp}", "--buffer", "../x.txt", "--seconds", "1"], "../x.txt"),
    # a missing folder is made (the README's first cell command on a fresh clone); one that cannot be is named
    (["consumer", "--dir", "/dev/null/cell", "--seconds", "1"], "/dev/null/cell"),
    (["consumer", "--dir", "{tmp}", "--buffer", "events.log", "--seconds", "1"], "events.log"),
    (["consumer", "--dir", "{tmp}", "--events", "{tmp}/no/such/dir/events.log", "--seconds", "1"], "events.log"),
    (["producer", "--dir", "{tmp}/missing", "--seconds", "1"], "missing"),
    (["rapid", "run", "{tmp}/none.mod", "--seconds", "1"], "none.mod"),
]


def _twin(args, timeout=120):
    return subprocess.run([sys.executable, "-m", "twin.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout)


def test_bad_flags_end_in_one_line(tmp_path):
    jobs = [[a.replace("{tmp}", str(tmp_path / f"f{i}")) for a in args] for i, (args, _) in enumerate(FLAGS)]
    for i in range(len(FLAGS)):
        (tmp_path / f"f{i}").mkdir()
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(_twin, jobs))
    bad = []
    for (args, word), r in zip(FLAGS, results):
        lines = r.stderr.strip().splitlines()
        expected_rc = (1, 2) if args[0] == "rapid" else (2,)  # rapid: compiler-style file:line: diagnostics, exit 1
        if r.returncode not in expected_rc or len(lines) != 1 or word not in lines[0] or "Traceback" in r.stderr:
            bad.append(f"{args}: exit {r.returncode}, stderr {r.stderr[-300:]!r}")
    assert not bad, "\n".join(bad)


# ---------------------------------------------------------------------- every bad --out
def _bad_outs(tmp_path: Path) -> dict[str, str]:
    f = tmp_path / "a-file"
    f.write_text("x")
    outs = {"a file": str(f), "under a file": str(f / "sub"), "/proc": "/proc/twin-out", "/dev/null": "/dev/null",
            "empty": "", "blank": "  "}
    imm = tmp_path / "immutable"
    imm.mkdir()
    if subprocess.run(["chattr", "+i", str(imm)], capture_output=True).returncode == 0:
        outs["an immutable folder"] = str(imm / "out")
    return outs


COMMANDS = {
    "scene": ["scene", "--width", "160"],
    "run": ["run", "--seconds", "1", "--width", "160", "--calibration", "truth", "--no-record"],
    "geometry": ["geometry", "--samples", "10"],
    "tune": ["tune", "--seconds", "1", "--scenarios", "steps"],
    "calibrate": ["calibrate", "--views", "3"],
}


def test_every_command_with_every_bad_out_ends_in_one_line(tmp_path):
    outs = _bad_outs(tmp_path)
    try:
        jobs = [(cmd, kind, [*args, "--out", out]) for cmd, args in COMMANDS.items() for kind, out in outs.items()]
        with ThreadPoolExecutor(max_workers=4) as pool:
            results = list(pool.map(lambda j: _twin(j[2]), jobs))
    finally:
        subprocess.run(["chattr", "-i", str(tmp_path / "immutable")], capture_output=True)
    bad = []
    for (cmd, kind, args), r in zip(jobs, results):
        lines = r.stderr.strip().splitlines()
        if r.returncode != 2 or len(lines) != 1 or not lines[0].startswith(f"twin {cmd}:") or "Traceback" in r.stderr:
            bad.append(f"{cmd} --out {kind}: exit {r.returncode}, stderr {r.stderr[-300:]!r}")
    assert len(jobs) >= 20
    assert not bad, "\n".join(bad)


def test_a_bad_preset_file_is_refused_before_the_station_is_calibrated(tmp_path):
    """Issue 24: every input is checked before any expensive work (the calibration takes 30 s on a new station)."""
    import os

    bad = tmp_path / "bad.toml"
    bad.write_text("iterations = 1e9\n")
    env = dict(os.environ, TWIN_CACHE_DIR=str(tmp_path / "empty-cache"))  # a station never calibrated
    r = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--vision-preset", str(bad), "--seconds", "1",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "iterations must be an integer" in lines[0], r.stderr
    assert "calibrating" not in r.stdout and not (tmp_path / "empty-cache" / "calibration").exists()
