"""The calibration's fast paths against their oracles: the skew refinement's Jacobian in closed form against
finite differences and its residuals against OpenCV's projection; corners found in parallel the same as one at a
time."""

from __future__ import annotations

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.optimize._numdiff import approx_derivative

from vision.calibrate import _bouguet_residuals, find_all_corners, find_corners, refine_with_skew


def _views(rng, n=5, m=20):
    P = np.concatenate([rng.uniform(-0.12, 0.12, (n, m, 2)), np.zeros((n, m, 1))], -1)
    poses = [np.concatenate([rng.normal(0, 0.35, 3), [0.02, -0.01, 0.7 + 0.1 * i]]) for i in range(n)]
    return P, poses


def test_the_closed_form_jacobian_is_the_finite_differences_one():
    rng = np.random.default_rng(3)
    P, poses = _views(rng)
    x = np.concatenate([[810.0, 805.0, 322.0, 241.0, 0.003, -0.25, 0.12, 0.001, -0.002, 0.02], *poses])
    U = rng.uniform(0, 640, (len(poses), P.shape[1], 2))
    _, J = _bouguet_residuals(x, P, U, len(poses), jacobian=True)
    J = J.toarray()
    Jn = approx_derivative(lambda y: _bouguet_residuals(y, P, U, len(poses)), x, method="3-point")
    assert np.abs(J - Jn).max() <= 1e-5 * np.abs(Jn).max()
    assert np.allclose(J, Jn, rtol=1e-4, atol=1e-6 * np.abs(Jn).max())


def test_the_residuals_are_opencvs_projection_without_skew_and_the_refinement_recovers_the_camera():
    rng = np.random.default_rng(4)
    P, poses = _views(rng, n=8, m=30)
    K = np.array([[800.0, 0, 330.0], [0, 795.0, 236.0], [0, 0, 1]])
    d = np.array([-0.22, 0.09, 0.0012, -0.0008, 0.0])
    U = np.array([cv2.projectPoints(P[i], pose[:3], pose[3:], K, d)[0].reshape(-1, 2) for i, pose in enumerate(poses)])
    x = np.concatenate([[800.0, 795.0, 330.0, 236.0, 0.0], d, *poses])
    assert np.abs(_bouguet_residuals(x, P, U, len(poses))).max() < 1e-9  # the model is OpenCV's where alpha_c = 0
    noisy = U + rng.normal(0, 0.05, U.shape)
    K0 = K + np.array([[6.0, 0, -4.0], [0, -5.0, 3.0], [0, 0, 0]])
    rv = [p[:3] + rng.normal(0, 0.01, 3) for p in poses]
    tv = [p[3:] + rng.normal(0, 0.002, 3) for p in poses]
    cam, per_view, rv1, tv1 = refine_with_skew(list(P), list(noisy), K0, np.zeros(5), rv, tv, (640, 480))
    assert abs(cam.fc[0] - 800.0) < 3 and abs(cam.cc[0] - 330.0) < 3 and abs(cam.alpha_c) < 2e-3
    assert 0.03 < per_view.mean() < 0.08  # the noise's RMS, px (k1 is weakly seen this near the centre)
    # the minimum the finite differences reach from the same start (the refinement before its closed form)
    x0 = np.concatenate([[K0[0, 0], K0[1, 1], K0[0, 2], K0[1, 2], 0.0], np.zeros(5),
                         *[np.concatenate([a, b]) for a, b in zip(rv, tv)]])
    ref = least_squares(lambda y: _bouguet_residuals(y, P, noisy, len(poses)), x0, method="trf", x_scale="jac",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400).x
    got = np.concatenate([cam.fc, cam.cc, [cam.alpha_c], cam.kc, *[np.concatenate([a, b]) for a, b in zip(rv1, tv1)]])
    assert np.allclose(got[:4], ref[:4], atol=1e-3) and np.allclose(got[4:], ref[4:], atol=1e-5)
    # the sparse path (a user's folder of hundreds of views): the same minimum, lower than the old refinement's
    cost = lambda y: 0.5 * float(np.sum(_bouguet_residuals(y, P, noisy, len(poses)) ** 2))  # noqa: E731
    sparsity = np.zeros((noisy.size, x0.size), int)
    sparsity[:, :10] = 1
    for i in range(len(poses)):
        sparsity[2 * P.shape[1] * i:2 * P.shape[1] * (i + 1), 10 + 6 * i:16 + 6 * i] = 1
    old = least_squares(lambda y: _bouguet_residuals(y, P, noisy, len(poses)), x0, jac_sparsity=sparsity, method="trf",
                        x_scale="jac", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    cam_s, _, rv_s, tv_s = refine_with_skew(list(P), list(noisy), K0, np.zeros(5), rv, tv, (640, 480), dense_max=0)
    sparse = np.concatenate([cam_s.fc, cam_s.cc, [cam_s.alpha_c], cam_s.kc,
                             *[np.concatenate([a, b]) for a, b in zip(rv_s, tv_s)]])
    assert cost(sparse) <= old.cost  # the finite differences' sparse path ran out of evaluations above it
    assert np.allclose(sparse[:4], got[:4], atol=1e-3) and np.allclose(sparse[4:], got[4:], atol=1e-5)


def _board(rng, size=(480, 640), squares=8, px=40):
    return _board_with_truth(rng, size, squares, px)[0]


def test_corners_found_in_parallel_are_the_ones_found_alone():
    rng = np.random.default_rng(5)
    images = [_board(rng) for _ in range(6)] + [np.full((480, 640), 128, np.uint8)]  # and one with no board
    alone = [find_corners(g, (7, 7)) for g in images]
    threads = cv2.getNumThreads()
    together = find_all_corners(images, (7, 7), workers=2)
    assert [d for _, d in together] == [d for _, d in alone] and alone[-1] == (None, "")
    assert sum(c is not None for c, _ in alone) >= 5
    assert all((a is None and b is None) or np.array_equal(a, b) for (a, _), (b, _) in zip(alone, together))
    assert cv2.getNumThreads() == threads  # OpenCV's own threads are given back


def test_the_quick_detector_finds_the_corners_the_upsampling_one_finds():
    """`find_corners(..., accuracy=False)` (the rendered station's: no upsampling) finds the boards ACCURACY finds,
    within a fraction of a pixel of its corners, in parallel as alone."""
    rng = np.random.default_rng(11)
    images = [_board(rng) for _ in range(4)]
    fine = [find_corners(g, (7, 7)) for g in images]
    quick = find_all_corners(images, (7, 7), workers=2, accuracy=False)
    alone = [find_corners(g, (7, 7), accuracy=False) for g in images]
    assert all(np.array_equal(a, b) and da == db for (a, da), (b, db) in zip(quick, alone))
    for (a, da), (b, db) in zip(fine, quick):
        assert da == db == "sb"
        assert np.max(np.linalg.norm(a - b, axis=1)) < 0.3  # the same corners, within a third of a pixel
        assert not np.array_equal(a, b)  # and found otherwise (the upsampling moves them)


def _board_with_truth(rng, size, squares, px):
    """A chessboard of ``squares`` squares of ``px`` through a random homography, blurred, and its true inner corners
    (the squares' pixel edges, pixel centres at whole coordinates)."""
    img = np.full(size, 230, np.uint8)
    y0, x0 = rng.integers(20, size[0] - squares * px - 20), rng.integers(20, size[1] - squares * px - 20)
    for r in range(squares):
        for c in range(squares):
            if (r + c) % 2 == 0:
                img[y0 + r * px:y0 + (r + 1) * px, x0 + c * px:x0 + (c + 1) * px] = 25
    H = np.eye(3) + np.array([[0.02, 0.05, 0], [-0.03, 0.01, 0], [1e-5, -2e-5, 0]]) * rng.normal(size=(3, 3))
    edges = np.array([(x0 + i * px - 0.5, y0 + j * px - 0.5) for j in range(1, squares) for i in range(1, squares)])
    truth = cv2.perspectiveTransform(edges.reshape(-1, 1, 2), H).reshape(-1, 2)
    return cv2.GaussianBlur(cv2.warpPerspective(img, H, size[::-1], borderValue=230), (3, 3), 0.8), truth


def test_the_quick_detector_searches_wide_views_at_half_size(monkeypatch):
    """Rendered views 1280 px wide and more are searched at half size (`HALF_SIZE_FROM_PX`): the corners, scaled back
    to full-size pixel centres and in the same order, are within 0.12 px RMS of the truth (the full-size search's
    0.03-0.04 on these crisp boards); where the squares are too small at half size (40 px boards: 20 px there) or
    the half-size search finds no board (on this machine's OpenCV, the 60 px board), the full-size search's
    corners are the result; narrower views are searched as before."""
    import vision.calibrate as vc

    rng = np.random.default_rng(12)
    sizes = (90, 60, 40, 90, 50, 70)
    wide = [_board_with_truth(rng, (960, 1280), 8, px) for px in sizes]
    # which boards the sector-based detector finds at half size is OpenCV's (its build and this CPU's kernels)
    found_half = [cv2.findChessboardCornersSB(cv2.resize(g, (640, 480), interpolation=cv2.INTER_AREA), (7, 7))[0]
                  for g, _ in wide]
    expected = [bool(ok) and px / 2 >= vc.HALF_SIZE_MIN_SQUARE_PX for ok, px in zip(found_half, sizes)]
    assert expected[2] is False and sum(expected) >= 3  # both ways are exercised
    narrow = [_board(rng) for _ in range(2)]
    half = [find_corners(g, (7, 7), accuracy=False) for g in [w[0] for w in wide] + narrow]
    monkeypatch.setattr(vc, "HALF_SIZE_FROM_PX", 10 ** 9)
    full = [find_corners(g, (7, 7), accuracy=False) for g in [w[0] for w in wide] + narrow]
    assert all(d == "sb" for _, d in half + full)
    moved = []
    for (a, _), (b, _), (_, truth) in zip(half, full, wide):
        assert a.dtype == b.dtype == np.float32
        err = np.linalg.norm(a - truth, axis=1)  # the canonical order is the truth's (a near-identity homography)
        assert np.sqrt(np.mean(err ** 2)) < 0.12 and err.max() < 0.25
        moved.append(not np.array_equal(a, b))
    assert moved == expected
    assert all(np.array_equal(a, b) for (a, _), (b, _) in zip(half[len(wide):], full[len(wide):]))
