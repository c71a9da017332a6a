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
