"""Loading calibration files: every missing or bad field is named."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.io import loadmat, savemat

from vision.calibration import load_stereo, save_mat, save_yaml
from vision.camera import BouguetCamera, StereoRig
from vision.errors import CalibrationError

RIG = StereoRig(BouguetCamera((1385.0, 1384.0), (643.0, 477.0), (-0.12, 0.08, 6e-4, -4e-4, 0.0)),
                BouguetCamera((1386.0, 1385.5), (635.0, 481.0), (-0.13, 0.09, -3e-4, 5e-4, 0.0)),
                (0.001, -0.002, 0.0005), (-70.0, 0.1, -0.2))


def test_both_formats_load_the_same_rig(tmp_path):
    save_yaml(tmp_path / "s.yaml", RIG, (1280, 960))
    save_mat(tmp_path / "s.mat", RIG, (1280, 960))
    a, b = load_stereo(tmp_path / "s.yaml"), load_stereo(tmp_path / "s.mat")
    for r in (a, b):
        assert np.allclose(r.left.K, RIG.left.K) and np.allclose(r.right.kc, RIG.right.kc)
        assert np.allclose(r.T, RIG.T) and np.allclose(r.om, RIG.om, atol=1e-12)


@pytest.mark.parametrize("drop", ["om", "T", "fc_left", "kc_right", "alpha_c_left"])
def test_mat_missing_variable_is_named(tmp_path, drop):
    save_mat(tmp_path / "s.mat", RIG, (1280, 960))
    data = {k: v for k, v in loadmat(str(tmp_path / "s.mat")).items() if not k.startswith("__") and k != drop}
    savemat(str(tmp_path / "bad.mat"), data)
    with pytest.raises(CalibrationError, match=f"missing variable\\(s\\) {drop}"):
        load_stereo(tmp_path / "bad.mat")


def test_mat_bad_values_are_named(tmp_path):
    save_mat(tmp_path / "s.mat", RIG, (1280, 960))
    data = {k: v for k, v in loadmat(str(tmp_path / "s.mat")).items() if not k.startswith("__")}
    data["cc_left"] = np.array([[np.nan], [480.0]])
    savemat(str(tmp_path / "bad.mat"), data)
    with pytest.raises(CalibrationError, match="'cc_left' holds a value that is not finite"):
        load_stereo(tmp_path / "bad.mat")
    data["cc_left"] = np.array([[640.0], [480.0], [1.0]])
    savemat(str(tmp_path / "bad.mat"), data)
    with pytest.raises(CalibrationError, match="cc_left must have 2"):
        load_stereo(tmp_path / "bad.mat")


def test_corrupt_files_are_refused(tmp_path):
    (tmp_path / "c.mat").write_bytes(b"MATLAB 5.0 garbage" * 10)
    with pytest.raises(CalibrationError, match="not a readable MATLAB"):
        load_stereo(tmp_path / "c.mat")
    (tmp_path / "c.yaml").write_text("%YAML:1.0\n---\nK_left: [1, 2\n")
    with pytest.raises(CalibrationError):
        load_stereo(tmp_path / "c.yaml")
    save_yaml(tmp_path / "s.yaml", RIG, (1280, 960))
    text = (tmp_path / "s.yaml").read_text()
    start = text.index("R: !!opencv-matrix")
    end = text.index("T: !!opencv-matrix")
    (tmp_path / "noR.yaml").write_text(text[:start] + text[end:])
    with pytest.raises(CalibrationError, match="field 'R' is missing"):
        load_stereo(tmp_path / "noR.yaml")
    with pytest.raises(CalibrationError, match="accepted are .yaml, .yml, .xml and .mat"):
        load_stereo(tmp_path / "s.json")
    with pytest.raises(CalibrationError, match="not found"):
        load_stereo(tmp_path / "none.yaml")
