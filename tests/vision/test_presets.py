"""Vision presets in TOML (`vision.presets`, no MuJoCo): round trip, named errors, `twin run --vision-preset FILE`."""

from __future__ import annotations

from dataclasses import replace

import pytest

from vision.errors import SettingsError
from vision.presets import PRESETS, load_preset, save_preset


def test_round_trip(tmp_path):
    s = PRESETS["subpixel"]
    s = replace(s, filters=replace(s.filters, max_step_mm=55.0, window=8))
    save_preset(tmp_path / "p.toml", s, comment="tuned by hand")
    assert load_preset(tmp_path / "p.toml") == s


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_named_preset_round_trips(tmp_path, name):
    save_preset(tmp_path / "p.toml", PRESETS[name])
    assert load_preset(tmp_path / "p.toml") == PRESETS[name]


def test_errors_name_the_problem(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[filters]\nmax_step = 50\n")
    with pytest.raises(SettingsError, match="unknown key\\(s\\) 'max_step' \\(did you mean 'max_step_mm'\\?\\)"):
        load_preset(f)
    f.write_text('[detection]\nright_mode = "sideways"\n')
    with pytest.raises(SettingsError, match="valid are strip, blob, epipolar"):
        load_preset(f)
    f.write_text('base = "thesys"\n')
    with pytest.raises(SettingsError, match="did you mean 'thesis'"):
        load_preset(f)


def test_twin_run_loads_a_preset(tmp_path):
    import json
    import subprocess
    import sys

    s = PRESETS["thesis"]
    save_preset(tmp_path / "p.toml", replace(s, filters=replace(s.filters, window=3)))
    r = subprocess.run([sys.executable, "-m", "twin.cli", "run", "--seconds", "4", "--width", "640", "--no-record",
                        "--vision-preset", str(tmp_path / "p.toml"), "--out", str(tmp_path / "run")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["vision"]["states"].get("initialising") == 3, "a window of 3 initialises in 3 frames"


def test_each_smoother_reads_its_own_settings_by_kind(tmp_path):
    """A [smoother] table is the class its kind names: onto the base's smoother of that kind, from its own
    defaults for another kind; one smoother's key on another's table is refused naming the valid ones."""
    from vision.filters import KalmanSettings, OneEuroSettings

    f = tmp_path / "p.toml"
    f.write_text('base = "kalman-absolute"\n[smoother]\nq_mm_s2 = 500.0\n')
    assert load_preset(f).smoother == replace(PRESETS["kalman-absolute"].smoother, q_mm_s2=500.0)
    f.write_text('base = "kalman-absolute"\n[smoother]\nkind = "one-euro"\nbeta = 0.1\n')
    assert load_preset(f).smoother == OneEuroSettings(beta=0.1)
    f.write_text('[smoother]\nr_mm = [2.0, 2.0, 30.0]\n')  # the thesis has no smoother: the default kind's
    assert load_preset(f).smoother == KalmanSettings(r_mm=(2.0, 2.0, 30.0))
    f.write_text('base = "kalman"\n[smoother]\nbeta = 0.1\n')
    with pytest.raises(SettingsError, match=r"\[smoother\]: unknown key\(s\) 'beta'; valid are dt_s, kind, q_mm_s2"):
        load_preset(f)
    f.write_text('base = "one-euro"\n[smoother]\nbeta = "fast"\n')
    with pytest.raises(SettingsError, match=r"\[smoother\]: beta must be a number, got \"fast\""):
        load_preset(f)
    save_preset(f, replace(PRESETS["one-euro"], smoother=OneEuroSettings(min_cutoff_hz=2.0)))
    assert 'kind = "one-euro"' in f.read_text() and load_preset(f).smoother == OneEuroSettings(min_cutoff_hz=2.0)
