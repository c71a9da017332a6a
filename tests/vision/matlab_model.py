"""A line-by-line executable model of the thesis's MATLAB (appendix A.1, A.3, A.4, A.6-A.8): the reference the
`thesis` preset is tested against (issue 12). Deliberately literal and independent of `vision`:

- MATLAB's image functions from scipy.ndimage (``bwlabel``/``bwareaopen`` with 8-connectivity), not OpenCV;
- MATLAB's semantics written out: 1-based indices, ``round`` half away from zero, NaN through arithmetic and
  comparisons (every comparison with NaN is false), ``max`` ignoring NaN (index 1 when all are NaN),
  ``mean``/``std`` (N - 1) over a window holding NaN giving NaN;
- ``CofG`` as A.4's moments of area (``mc = sum(j)``, ``mf = sum(i)`` over the white pixels, 1-based);
- ``stereo_triangulation``, ``normalize_pixel`` and ``comp_distortion_oulu`` transcribed from A.6-A.8.

Where MATLAB would stop with an index error (a band running past the image) the model records it in
``errors`` and clips, as the twin does. The constants can be scaled for a reduced image (Area, the opening's
2000 px, the band's 4 rows), as the twin's presets are (`vision.presets.at_width`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

EIGHT = np.ones((3, 3), dtype=bool)  # MATLAB's default 8-connectivity for 2-D images


def mround(x: float) -> float:
    """MATLAB's round: half away from zero; NaN stays NaN."""
    if math.isnan(x):
        return x
    return math.floor(x + 0.5) if x >= 0 else -math.floor(-x + 0.5)


def mmax(v) -> tuple[float, int]:
    """MATLAB's ``[C, i] = max(v)`` for a vector: NaN ignored; (NaN, 1) when all are NaN (1-based index)."""
    best, idx = math.nan, 1
    for k, x in enumerate(v, start=1):
        if not math.isnan(x) and (math.isnan(best) or x > best):
            best, idx = x, k
    return best, idx


def mmean(v) -> float:
    s = 0.0
    for x in v:
        s = s + x
    return s / len(v)


def mstd(v) -> float:
    m = mmean(v)
    s = 0.0
    for x in v:
        s = s + (x - m) ** 2
    return math.sqrt(s / (len(v) - 1))


def im2bw(img: np.ndarray, level: float = 0.6) -> np.ndarray:
    """``im2bw``: white where the luminance is above ``level`` of full scale."""
    return img.astype(np.float64) / 255.0 > level


def bwareaopen(bw: np.ndarray, p: int) -> np.ndarray:
    labels, n = ndimage.label(bw, structure=EIGHT)
    if n == 0:
        return bw.copy()
    sizes = ndimage.sum_labels(np.ones_like(labels), labels, index=np.arange(1, n + 1))
    keep = np.concatenate([[False], sizes >= p])
    return keep[labels]


def bwlabel_count(bw: np.ndarray) -> int:
    return int(ndimage.label(bw, structure=EIGHT)[1])


def cofg(xmatching: float, ib: np.ndarray, band: int, errors: list) -> tuple[list[float], int]:
    """A.4: ``[XYpixel, mo] = CofG(Xmatching, Ib)``; rows and columns counted from 1."""
    fil, col = ib.shape
    mo = 0
    mc = 0.0
    mf = 0.0
    if xmatching == 1:
        rows = range(1, fil + 1)
    else:
        lo, hi = int(xmatching) - band, int(xmatching) + band
        if lo < 1 or hi > fil:
            errors.append(f"Index in position 1 exceeds array bounds (rows {lo}..{hi} of {fil})")
        rows = range(max(1, lo), min(fil, hi) + 1)
    for i in rows:
        js = np.nonzero(ib[i - 1])[0] + 1  # the columns j (1-based) where Ib(i, j) == 1
        if xmatching == 1:
            js = js[js >= xmatching]
        mo = mo + len(js)
        mc = mc + float(np.sum(js, dtype=np.int64))
        mf = mf + float(i * len(js))
    x = mc / mo if mo else math.nan  # 0/0 is NaN
    y = mf / mo if mo else math.nan
    return [mround(x), mround(y)], mo


def comp_distortion_oulu(xd, k):
    k1, k2, k3, p1, p2 = k[0], k[1], k[4], k[2], k[3]
    x = [xd[0], xd[1]]
    for _ in range(20):
        r_2 = x[0] ** 2 + x[1] ** 2
        k_radial = 1 + k1 * r_2 + k2 * r_2 ** 2 + k3 * r_2 ** 3
        delta_x = [2 * p1 * x[0] * x[1] + p2 * (r_2 + 2 * x[0] ** 2), p1 * (r_2 + 2 * x[1] ** 2) + 2 * p2 * x[0] * x[1]]
        x = [(xd[0] - delta_x[0]) / k_radial, (xd[1] - delta_x[1]) / k_radial]
    return x


def normalize_pixel(x_kk, fc, cc, kc, alpha_c):
    x_distort = [(x_kk[0] - cc[0]) / fc[0], (x_kk[1] - cc[1]) / fc[1]]
    x_distort[0] = x_distort[0] - alpha_c * x_distort[1]
    if math.sqrt(sum(v * v for v in kc)) != 0:
        return comp_distortion_oulu(x_distort, kc)
    return x_distort


def rodrigues(om) -> np.ndarray:
    th = math.sqrt(sum(v * v for v in om))
    if th < 1e-300:
        return np.eye(3)
    w = np.array(om, dtype=float) / th
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + math.sin(th) * W + (1 - math.cos(th)) * (W @ W)


def stereo_triangulation(xL, xR, calib: dict) -> np.ndarray:
    """A.6 for one point; ``calib`` holds the Bouguet names (om, T, fc_left, ...), T in mm."""
    xt = np.array(normalize_pixel(xL, calib["fc_left"], calib["cc_left"], calib["kc_left"], calib["alpha_c_left"]) + [1.0])
    xtt = np.array(normalize_pixel(xR, calib["fc_right"], calib["cc_right"], calib["kc_right"], calib["alpha_c_right"])
                   + [1.0])
    R = rodrigues(calib["om"])
    T = np.array(calib["T"], dtype=float)
    u = R @ xt
    n_xt2 = xt @ xt
    n_xtt2 = xtt @ xtt
    DD = n_xt2 * n_xtt2 - (u @ xtt) ** 2
    dot_uT = u @ T
    dot_xttT = xtt @ T
    dot_xttu = u @ xtt
    NN1 = dot_xttu * dot_xttT - n_xtt2 * dot_uT
    NN2 = n_xt2 * dot_xttT - dot_uT * dot_xttu
    Zt = NN1 / DD
    Ztt = NN2 / DD
    X1 = xt * Zt
    X2 = R.T @ (xtt * Ztt - T)
    return 0.5 * (X1 + X2)


STATES = ("Target not detected", "Take target to the initial point", "Initialization", "Triangulating",
          "Target out of workspace")


@dataclass
class MatlabVisualServoing:
    """A.1's main loop, one call of `frame` per pair; the state is the MATLAB workspace's."""

    calib: dict
    area: float = 4000.0
    open_px: int = 2000
    band: int = 4
    VabsOld: list = field(default_factory=lambda: [-220.0, 175.0, 1500.0])
    Empezar: int = 0
    RS: float = 200.0
    r: float = 80.0
    cont: int = 1
    FILTER: list = field(default_factory=list)  # columns [x, y, z]
    errors: list = field(default_factory=list)

    def frame(self, ileft: np.ndarray, iright: np.ndarray) -> dict:
        out = {"state": None, "sent": None, "xL": None, "xR": None, "Vabs": None, "VabsOld": None}
        I1b = bwareaopen(im2bw(ileft, 0.6), self.open_px)
        I2b = bwareaopen(im2bw(iright, 0.6), self.open_px)
        XLeft, mo = cofg(1, I1b, self.band, self.errors)
        N = bwlabel_count(I1b)
        out.update(n_left=N, area_left=mo, xL=XLeft)
        if mo > self.area and N == 1:
            XRight, _ = cofg(XLeft[1], I2b, self.band, self.errors)
            out["xR"] = XRight
            VabsNew = list(stereo_triangulation(XLeft, XRight, self.calib))
            out["Vabs"] = list(VabsNew)
            VabsOld = self.VabsOld
            d2 = (VabsNew[0] - VabsOld[0]) ** 2 + (VabsNew[1] - VabsOld[1]) ** 2 + (VabsNew[2] - VabsOld[2]) ** 2
            if d2 <= self.RS ** 2 and self.Empezar == 0:
                self.Empezar = 1
            elif self.Empezar == 0:
                out["state"] = "Take target to the initial point"
            if self.Empezar >= 1:
                if (VabsNew[2] >= 2000 or VabsNew[2] < 0) or abs(VabsNew[1]) >= 650 or abs(VabsNew[0]) >= 750:
                    VabsNew = list(VabsOld)
                Paso = [VabsNew[k] - VabsOld[k] for k in range(3)]
                C, i = mmax([abs(p) for p in Paso])
                if C > self.r:
                    Kp = abs(self.r / (VabsOld[i - 1] - VabsNew[i - 1]))
                else:
                    Kp = 1
                PasoCorr = [Kp * p for p in Paso]
                col_values = [VabsOld[k] + PasoCorr[k] for k in range(3)]
                if self.cont > len(self.FILTER):
                    self.FILTER.append(col_values)
                else:
                    self.FILTER[self.cont - 1] = col_values
                if len(self.FILTER) >= 6:
                    corr = []
                    for a, half in ((0, False), (1, False), (2, True)):
                        row = [c[a] for c in self.FILTER]
                        media, desv = mmean(row), mstd(row)
                        pt = self.FILTER[self.cont - 1][a]
                        reach = desv / 2 if half else desv
                        if pt < media - desv / 2:
                            corr.append(media - reach - VabsOld[a])
                        elif pt > media + desv / 2:
                            corr.append(media + reach - VabsOld[a])
                        else:
                            corr.append(0.0)
                    Vrel = corr
                else:
                    Vrel = [0.0, 0.0, 0.0]
                self.cont = 1 if self.cont == 6 else self.cont + 1
                VabsCorrect = [VabsOld[k] + Vrel[k] for k in range(3)]
                x, y, z = VabsCorrect
                if x <= 280 and y > -380 and y < 380 and z >= 1100 and self.Empezar > 6:
                    out["sent"], out["state"] = list(Vrel), "Triangulating"
                elif x <= 235 and y > -380 and y < 380 and z >= 1100 and self.Empezar <= 6:
                    out["sent"], out["state"] = [0.0, 0.0, 0.0], "Initialization"
                else:
                    out["sent"], out["state"] = [0.0, 0.0, 0.0], "Target out of workspace"
                self.VabsOld = list(VabsNew)
                self.Empezar = self.Empezar + 1
                out["VabsOld"] = list(self.VabsOld)
        else:
            out["sent"], out["state"] = [0.0, 0.0, 0.0], "Target not detected"
        out["VabsOld"] = list(self.VabsOld)  # the workspace's VabsOld after the frame, whichever branch ran
        return out
