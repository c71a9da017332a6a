"""Vision room: stereo calibration files — OpenCV YAML (FileStorage) and Bouguet's Calib_Results_stereo.mat.

Both hold the same rig: intrinsics of each camera and the motion ``X_R = R(om) X_L + T`` with ``T`` in mm
(as Bouguet's toolbox writes it). `load_stereo` reads either by its suffix into a `StereoRig`; a missing,
malformed or non-finite field raises `CalibrationError` naming it.

YAML fields: ``image_width``, ``image_height``, ``K_left``, ``dist_left``, ``K_right``, ``dist_right``,
``R``, ``T`` (mm), ``om``, ``rms_px``, ``T_units``. MAT variables (the thesis's names): ``om``, ``T``, ``fc_left``,
``cc_left``, ``kc_left``, ``alpha_c_left``, ``fc_right``, ``cc_right``, ``kc_right``, ``alpha_c_right``,
plus ``R``, ``nx``, ``ny``, ``T_units``.

Checks beyond the fields' shapes: ``T_units`` ("mm", written by `save_yaml` and `save_mat`; "m" is converted)
and, in a file without it, a baseline under 1 mm is refused as a T in metres; the image size a file carries
is kept in the cameras, and `vision.pipeline.VisualServoing` refuses images of another size.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from vision.camera import BouguetCamera, StereoRig
from vision.errors import CalibrationError

MAT_FIELDS = ("om", "T", "fc_left", "cc_left", "kc_left", "alpha_c_left", "fc_right", "cc_right", "kc_right",
              "alpha_c_right")
YAML_FIELDS = ("K_left", "dist_left", "K_right", "dist_right", "R", "T")


def save_yaml(path: Path | str, rig: StereoRig, image_size: tuple[int, int], rms_px: float | None = None) -> None:
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise CalibrationError(f"cannot write {path}")
    try:
        fs.write("image_width", int(image_size[0]))
        fs.write("image_height", int(image_size[1]))
        fs.write("K_left", rig.left.K)
        fs.write("dist_left", rig.left.dist.reshape(1, 5))
        fs.write("K_right", rig.right.K)
        fs.write("dist_right", rig.right.dist.reshape(1, 5))
        fs.write("R", rig.R)
        fs.write("T", np.array(rig.T).reshape(3, 1))
        fs.write("om", np.array(rig.om).reshape(3, 1))
        fs.write("T_units", "mm")
        if rms_px is not None:
            fs.write("rms_px", float(rms_px))
    finally:
        fs.release()


def save_mat(path: Path | str, rig: StereoRig, image_size: tuple[int, int]) -> None:
    from scipy.io import savemat

    col = lambda v: np.asarray(v, dtype=float).reshape(-1, 1)  # noqa: E731 - Bouguet stores column vectors
    data = {"om": col(rig.om), "T": col(rig.T), "R": rig.R, "nx": float(image_size[0]), "ny": float(image_size[1]),
            "T_units": "mm"}
    for side, cam in (("left", rig.left), ("right", rig.right)):
        data[f"fc_{side}"] = col(cam.fc)
        data[f"cc_{side}"] = col(cam.cc)
        data[f"kc_{side}"] = col(cam.kc)
        data[f"alpha_c_{side}"] = float(cam.alpha_c)
    savemat(str(path), data)


def _field(value, name: str, shape: tuple[int, ...] | None, path) -> np.ndarray:
    if value is None:
        raise CalibrationError(f"{path}: field {name!r} is missing")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CalibrationError(f"{path}: field {name!r} must hold numbers, got {str(value)[:40]!r}") from None
    if shape is not None and arr.size != int(np.prod(shape)):
        raise CalibrationError(f"{path}: field {name!r} must have {int(np.prod(shape))} values, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{path}: field {name!r} holds a value that is not finite: {arr.ravel().tolist()}")
    return arr.reshape(shape) if shape is not None else arr


def _T_mm(T: np.ndarray, units, path) -> np.ndarray:
    """T in mm: by the file's ``T_units``, or refused when, without it, the baseline is under 1 mm."""
    if units is None:
        if np.linalg.norm(T) < 1.0:
            raise CalibrationError(f"{path}: T is {np.linalg.norm(T):.4g} long: a stereo baseline in mm (Bouguet's "
                                   "toolbox writes mm: about 70 for the thesis's rig), not metres; write T in mm or "
                                   "add T_units = \"m\"")
        return T
    units = str(units).strip().lower()
    if units == "mm":
        return T
    if units == "m":
        return T * 1000.0
    raise CalibrationError(f"{path}: T_units {units!r} is not accepted: \"mm\" (the default) or \"m\"")


def _image_size(w, h, path) -> tuple[int, int] | None:
    if w is None or h is None:
        return None
    try:
        wf, hf = float(np.ravel(w)[0]), float(np.ravel(h)[0])
    except (TypeError, ValueError, IndexError):
        raise CalibrationError(f"{path}: the image size must be two whole numbers of pixels") from None
    if not (wf.is_integer() and hf.is_integer() and 16 <= wf <= 20000 and 16 <= hf <= 20000):
        raise CalibrationError(f"{path}: the image size {wf:g} x {hf:g} is not a size in whole pixels (16..20000)")
    return int(wf), int(hf)


def load_yaml(path: Path | str) -> StereoRig:
    p = Path(path)
    if not p.is_file():
        raise CalibrationError(f"calibration file {p} not found")
    try:
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except Exception as exc:  # cv2.error, or SystemError from the binding on a parse failure
        raise CalibrationError(f"{p} is not an OpenCV YAML/XML file: {exc}") from exc
    if not fs.isOpened():
        raise CalibrationError(f"{p} is not an OpenCV YAML/XML file")
    try:
        vals = {}
        for name in YAML_FIELDS + ("om", "image_width", "image_height", "T_units"):
            node = fs.getNode(name)
            if node.empty():
                vals[name] = None
            elif node.isString():
                vals[name] = node.string()
            elif node.isInt() or node.isReal():
                vals[name] = node.real()
            else:
                vals[name] = node.mat()
    finally:
        fs.release()
    K1 = _field(vals["K_left"], "K_left", (3, 3), p)
    K2 = _field(vals["K_right"], "K_right", (3, 3), p)
    d1 = _field(vals["dist_left"], "dist_left", (5,), p)
    d2 = _field(vals["dist_right"], "dist_right", (5,), p)
    R = _field(vals["R"], "R", (3, 3), p)
    T = _T_mm(_field(vals["T"], "T", (3,), p), vals["T_units"], p)
    if abs(np.linalg.det(R) - 1.0) > 1e-6 or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
        raise CalibrationError(f"{p}: field 'R' is not a rotation matrix")
    size = _image_size(vals["image_width"], vals["image_height"], p)
    om = cv2.Rodrigues(R)[0].ravel()
    if vals["om"] is not None:  # written beside R: the exact rotation vector, checked against R
        om_file = _field(vals["om"], "om", (3,), p)
        if np.max(np.abs(cv2.Rodrigues(om_file)[0] - R)) > 1e-9:
            raise CalibrationError(f"{p}: fields 'om' and 'R' describe different rotations")
        om = om_file
    return StereoRig(BouguetCamera.from_opencv(K1, d1, size), BouguetCamera.from_opencv(K2, d2, size), tuple(om), tuple(T))


def load_mat(path: Path | str) -> StereoRig:
    from scipy.io import loadmat

    p = Path(path)
    if not p.is_file():
        raise CalibrationError(f"calibration file {p} not found")
    try:
        data = loadmat(str(p))
    except Exception as exc:  # scipy raises several kinds for a corrupt file
        raise CalibrationError(f"{p} is not a readable MATLAB .mat file: {exc}") from exc
    missing = [n for n in MAT_FIELDS if n not in data]
    if missing:
        raise CalibrationError(f"{p}: missing variable(s) {', '.join(missing)}; a stereo calibration needs "
                               f"{', '.join(MAT_FIELDS)}")
    g = {n: _field(data[n], n, None, p).ravel() for n in MAT_FIELDS}
    size = _image_size(data.get("nx"), data.get("ny"), p)
    units = None
    if "T_units" in data:
        try:
            units = str(np.ravel(data["T_units"])[0])
        except IndexError:
            raise CalibrationError(f"{p}: T_units is empty: \"mm\" or \"m\"") from None
    cams = []
    for side in ("left", "right"):
        kc = g[f"kc_{side}"]
        if kc.size not in (1, 2, 4, 5):
            raise CalibrationError(f"{p}: kc_{side} must have 5 values (or 1, 2, 4), got {kc.size}")
        for n, k in ((f"fc_{side}", 2), (f"cc_{side}", 2), (f"alpha_c_{side}", 1)):
            if g[n].size != k:
                raise CalibrationError(f"{p}: {n} must have {k} value(s), got {g[n].size}")
        cams.append(BouguetCamera(tuple(g[f"fc_{side}"]), tuple(g[f"cc_{side}"]), tuple(kc), float(g[f"alpha_c_{side}"][0]),
                                  size))
    for n in ("om", "T"):
        if g[n].size != 3:
            raise CalibrationError(f"{p}: {n} must have 3 values, got {g[n].size}")
    return StereoRig(cams[0], cams[1], tuple(g["om"]), tuple(_T_mm(g["T"], units, p)))


def load_stereo(path: Path | str) -> StereoRig:
    """A stereo calibration from ``.yaml``/``.yml``/``.xml`` (OpenCV) or ``.mat`` (Bouguet)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".yaml", ".yml", ".xml"):
        return load_yaml(path)
    if suffix == ".mat":
        return load_mat(path)
    raise CalibrationError(f"{path}: unknown calibration file type {suffix!r}: accepted are .yaml, .yml, .xml and .mat")
