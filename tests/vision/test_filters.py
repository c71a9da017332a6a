"""The thesis's post-processing, branch by branch, against vectors computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision.errors import SettingsError
from vision.filters import (
    FilterSettings,
    FilterState,
    ThesisFilter,
    band_correction,
    in_workspace,
    outlier_gate,
    start_gate,
    step_limit,
)

P0 = np.array([-220.0, 175.0, 1500.0])  # the thesis's initial point
SD6 = 10.0 * math.sqrt(3.5)  # sample std of six points 10 mm apart: 18.7083 mm


def run(points):
    f = ThesisFilter()
    return f, [f.step(p) for p in points]


def test_start_gate_waits_and_sends_nothing():
    f, out = run([P0 + [201, 0, 0], P0 + [0, 0, -250]])
    assert [r.state for r in out] == [FilterState.WAITING_FOR_START] * 2
    assert all(r.send is None for r in out), "the thesis does not call Communication while waiting"
    assert start_gate(P0 + [120, 160, 0], P0)  # exactly 200 mm away: the gate is inclusive
    assert not start_gate(P0 + [120, 160.001, 0], P0)


def test_initialisation_sends_six_zero_vectors_then_triangulates():
    pts = [P0 + [10 * k, 0, 0] for k in range(8)]
    _, out = run(pts)
    assert [r.state for r in out[:6]] == [FilterState.INITIALISING] * 6
    assert all(np.array_equal(r.send, np.zeros(3)) for r in out[:6])
    assert out[6].state is FilterState.TRIANGULATING


def test_band_correction_for_x_by_hand():
    # Window after the 7th point: x = -160, -210, -200, -190, -180, -170 (ring slot 0 overwritten),
    # mean -185, sample std 18.708; the newest (-160) is above mean + std/2, so X goes to mean + std,
    # relative to the previous measurement -170: -185 + 18.708 + 170 = 3.708 mm.
    _, out = run([P0 + [10 * k, 0, 0] for k in range(7)])
    assert np.allclose(out[6].send, [SD6 - 15.0, 0.0, 0.0], atol=1e-12)
    # and on the 6th (still initialising) the correction was computed but not sent: zeros
    assert np.array_equal(out[5].send, np.zeros(3))


def test_band_correction_for_y_below_the_band_by_hand():
    # y falling by 10 mm a point: the newest is below mean - std/2 -> Y goes to mean - std:
    # window y = 115, 165, 155, 145, 135, 125, mean 140, old 125: 140 - 18.708 - 125 = -3.708 mm.
    _, out = run([P0 - [0, 10 * k, 0] for k in range(7)])
    assert np.allclose(out[6].send, [0.0, 15.0 - SD6, 0.0], atol=1e-12)


def test_the_z_rule_uses_half_a_standard_deviation():
    # z rising 10 mm a point: window 1560, 1510, ..., 1550, mean 1535; Z goes to mean + std/2 (not + std):
    # 1535 + 9.354 - 1550 = -5.646 mm — a move *against* the target's motion.
    _, out = run([P0 + [0, 0, 10 * k] for k in range(7)])
    assert np.allclose(out[6].send, [0.0, 0.0, SD6 / 2 - 15.0], atol=1e-12)
    assert out[6].send[2] < 0


def test_inside_the_band_nothing_moves():
    w = np.array([[0, 1, 2, 3, 2, 1], [0, 0, 0, 0, 0, 0], [5, 5, 5, 5, 5, 5]], dtype=float)
    # x mean 1.5, std 1.0488: newest index 3 (x = 3) is above 1.5 + 0.524 -> corrected; index 1 (x = 1) is inside
    assert band_correction(w, 1, np.zeros(3))[0] == 0.0
    assert math.isclose(band_correction(w, 3, np.zeros(3))[0], 1.5 + np.std(w[0], ddof=1))


def test_outlier_is_replaced_by_the_previous_point():
    old = np.array([10.0, 20.0, 1500.0])
    for bad in ([0, 0, 2000], [0, 0, -1], [0, 650, 1500], [-750, 0, 1500]):
        assert np.array_equal(outlier_gate(bad, old), old)
    assert np.array_equal(outlier_gate([749, -649, 1999.9], old), [749, -649, 1999.9])
    # in the chain: an outlier after the start gives a zero step into the window
    _, out = run([P0, P0 + [0, 0, 900]])
    assert np.array_equal(out[1].v_filtered, P0)


def test_step_limiter_scales_by_the_largest_component():
    assert np.allclose(step_limit([100, 40, -20], [0, 0, 0]), [80, 32, -16])
    assert np.allclose(step_limit([50, -120, 0], [0, 0, 0]), [50 * 80 / 120, -80, 0])
    assert np.array_equal(step_limit([80, 0, 0], [0, 0, 0]), [80, 0, 0])  # C > r, not >=
    _, out = run([P0, P0 + [100, 40, 0]])
    assert np.allclose(out[1].v_filtered, P0 + [80, 32, 0])


def test_workspace_refusal():
    assert in_workspace([280, 0, 1100], initialising=False)
    assert not in_workspace([280.1, 0, 1500], initialising=False)
    assert not in_workspace([0, 380, 1500], initialising=False)
    assert not in_workspace([0, 0, 1099], initialising=False)
    assert not in_workspace([250, 0, 1500], initialising=True)  # 235 mm while initialising
    # During initialisation the check sees VabsOld + 0, the previous measurement: a target that went to
    # x = 240 (inside the start radius of an initial point at x = 150) is refused on the next frame.
    f = ThesisFilter(FilterSettings(initial_point_mm=(150.0, 0.0, 1500.0)))
    assert f.step([240.0, 0.0, 1500.0]).state is FilterState.INITIALISING  # checks VabsOld = 150
    r = f.step([241.0, 0.0, 1500.0])
    assert r.state is FilterState.OUT_OF_WORKSPACE and np.array_equal(r.send, np.zeros(3))


def test_reference_is_the_previous_measurement_not_the_robot():
    """The thesis's drift by design: what the filter refers to is the last measurement."""
    f, _ = run([P0 + [10 * k, 0, 0] for k in range(7)])
    assert np.array_equal(f.v_old, P0 + [60, 0, 0])


def test_bad_settings_are_named():
    with pytest.raises(SettingsError, match="window"):
        FilterSettings(window=1)
    with pytest.raises(SettingsError, match="max_step_mm"):
        FilterSettings(max_step_mm=-1)
