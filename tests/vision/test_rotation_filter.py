"""Rotations done right (issue 26): quaternion helpers against scipy's rotations (an independent implementation),
one hemisphere for the filter, outliers on the geodesic angle, a constant-velocity filter on SO(3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision.filters.rotation import (
    RotationFilter,
    exp,
    geodesic_deg,
    log,
    multiply,
    normalized,
    same_hemisphere,
    slerp,
)


def q_of(rot: Rotation) -> np.ndarray:
    return normalized(rot.as_quat(scalar_first=True))


def test_product_log_exp_and_geodesic_against_scipy():
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, b = Rotation.random(random_state=rng), Rotation.random(random_state=rng)
        assert geodesic_deg(multiply(q_of(a), q_of(b)), q_of(a * b)) < 1e-6
        assert np.allclose(log(q_of(a)), a.as_rotvec(), atol=1e-9) or np.isclose(np.linalg.norm(a.as_rotvec()), np.pi)
        assert geodesic_deg(exp(a.as_rotvec()), q_of(a)) < 1e-6
        assert geodesic_deg(q_of(a), q_of(b)) == pytest.approx(np.degrees((a.inv() * b).magnitude()), abs=1e-6)


def test_q_and_minus_q_are_one_rotation_and_the_hemisphere_is_kept():
    q = q_of(Rotation.from_euler("zyx", [30, 10, -20], degrees=True))
    assert geodesic_deg(q, -q) == pytest.approx(0.0, abs=1e-6)
    assert np.dot(same_hemisphere(-q, q), q) > 0
    with pytest.raises(ValueError, match="norm"):
        normalized([0, 0, 0, 0])


def test_slerp_halfway_is_half_the_angle():
    a = q_of(Rotation.identity())
    b = q_of(Rotation.from_rotvec([0, 0, np.radians(80)]))
    m = slerp(a, -b, 0.5)  # the other sign of b: still the short way
    assert geodesic_deg(a, m) == pytest.approx(40.0, abs=1e-6) and geodesic_deg(m, b) == pytest.approx(40.0, abs=1e-6)


def test_the_filter_follows_a_steady_turn_rejects_a_flip_and_holds_when_lost():
    rng = np.random.default_rng(7)
    f = RotationFilter(alpha=0.5, beta=0.2, reject_deg=15.0)
    dt, rate = 0.2, np.radians(10.0)  # 10 deg/s about z, 5 Hz (the thesis's cycle)
    errors = []
    for k in range(60):
        truth = Rotation.from_rotvec([0, 0, rate * k * dt]) * Rotation.from_euler("x", 20, degrees=True)
        noisy = truth * Rotation.from_rotvec(rng.normal(0, np.radians(0.5), 3))
        q = q_of(noisy) * (-1 if k % 2 else 1)  # alternate signs: the hemisphere is the filter's business
        if k == 30:
            q = q_of(truth * Rotation.from_euler("y", 170, degrees=True))  # an IPPE flip
        out = f.update(q, dt)
        if k > 10 and k != 30:
            errors.append(geodesic_deg(out, q_of(truth)))
    assert f.rejected == 1, "the flip was one outlier"
    assert np.percentile(errors, 95) < 1.0, f"p95 {np.percentile(errors, 95):.2f} deg on a steady turn"
    held = f.update(None, dt)
    assert f.state == "lost" and geodesic_deg(held, out) == 0.0


def test_a_real_turn_beyond_the_gate_restarts_after_the_limit():
    f = RotationFilter(reject_deg=10.0, reject_limit=3)
    f.update(q_of(Rotation.identity()), 0.2)
    turned = q_of(Rotation.from_euler("z", 90, degrees=True))
    states = [f.update(turned, 0.2) is not None and f.state for _ in range(3)]
    assert states == ["outlier", "outlier", "restarted"] and geodesic_deg(f.q, turned) < 1e-9


@pytest.mark.parametrize("kw", [{"alpha": 0.0}, {"beta": 2.0}, {"reject_deg": 0.0}])
def test_bad_settings_are_refused(kw):
    with pytest.raises(ValueError):
        RotationFilter(**kw)


def test_a_turn_made_while_lost_is_taken_when_found_again():
    f = RotationFilter()
    for _ in range(5):
        f.update(q_of(Rotation.from_euler("z", 0, degrees=True)), 0.2)
    for _ in range(10):
        f.update(None, 0.2)
    turned = q_of(Rotation.from_euler("z", 35, degrees=True))
    out = f.update(turned, 0.2)
    assert f.state == "reacquired" and geodesic_deg(out, turned) < 1e-9 and np.all(f.w == 0)
    f.update(turned, 0.2)
    assert f.state == "tracking" and geodesic_deg(f.q, turned) < 1e-6
