"""IMU-aided 1-/2-point RANSAC (FnT eq. 4.2-4.6) on synthetic two-view data, against OpenCV 5-point."""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.errors import DegenerateProblemError, VinkitError
from vinkit.geometry import Exp, skew
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.vision.ransac import (
    ransac_1pt,
    ransac_2pt,
    ransac_5pt,
    ransac_8pt,
    required_iterations,
    sampson_distance,
    translation_from_one_point,
    translation_from_two_points,
)

FOCAL = 460.0  # EuRoC-like focal length [px]: thresholds and noise are given in pixels


def two_views(rng, n, outlier_ratio=0.0, noise_px=0.0, planar=False):
    """Points seen from view 1 and view 2 = (R_21, t_21); outliers replace view-2 points at random.

    Returns x1, x2 (normalized), R_21, unit t_21, and the true inlier mask.
    """
    P1 = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-3, 3, n), rng.uniform(3, 12, n)])
    if planar:  # rotation about the camera z axis, translation in its x-y plane (eq. 4.2)
        R = Exp([0.0, 0.0, rng.uniform(-0.1, 0.1)])
        phi = rng.uniform(-np.pi, np.pi)
        t = 0.4 * np.array([np.cos(phi), np.sin(phi), 0.0])
    else:
        R = Exp(rng.normal(0, 0.05, 3))
        t = rng.normal(0, 1, 3)
        t = 0.4 * t / np.linalg.norm(t)
    P2 = P1 @ R.T + t
    x1 = P1[:, :2] / P1[:, 2:]
    x2 = P2[:, :2] / P2[:, 2:]
    inlier = np.ones(n, bool)
    n_out = int(round(outlier_ratio * n))
    if n_out:
        idx = rng.choice(n, n_out, replace=False)
        x2[idx] = rng.uniform([-0.8, -0.5], [0.8, 0.5], (n_out, 2))  # anywhere in a 752x480 image
        inlier[idx] = False
    x1 = x1 + rng.normal(0, noise_px / FOCAL, x1.shape)
    x2 = x2 + rng.normal(0, noise_px / FOCAL, x2.shape)
    return x1, x2, R, t / np.linalg.norm(t), inlier


def f1(pred, truth):
    tp = np.sum(pred & truth)
    return 2 * tp / (np.sum(pred) + np.sum(truth))


def angle_to(t_est, t_true):
    """Angle between directions, ignoring the sign (epipolar geometry cannot fix it)."""
    return np.arctan2(np.linalg.norm(np.cross(t_est, t_true)), abs(float(t_est @ t_true)))


def gyro_rotation_error(rng, dt=0.05, bias_error=2e-3):
    """Rotation error of gyro integration over one frame interval at EuRoC noise (+ a bias error)."""
    white = rng.normal(0, EUROC_IMU_NOISE.sigma_g * np.sqrt(dt), 3)
    return Exp(white + bias_error * dt * rng.normal(0, 1, 3))


def test_two_point_exact_on_noise_free_minimal_sample():
    rng = np.random.default_rng(0)
    for _ in range(20):
        x1, x2, R, t, _ = two_views(rng, 2)
        assert angle_to(translation_from_two_points(x1, x2, R), t) < 1e-9


def test_two_point_matches_the_papers_atan_formulas():
    """eq. 4.5-4.6 written out literally give the same (phi, theta) as the cross-product form."""
    rng = np.random.default_rng(1)
    x1, x2, R, _, _ = two_views(rng, 2)
    a = np.column_stack([x1, np.ones(2)]) @ R.T
    u2p, v2p = (a[:, :2] / a[:, 2:]).T  # u'', v''
    up, vp = x2.T  # u', v'
    num = (u2p[1] * vp[1] * vp[0] - u2p[1] * vp[1] * v2p[0] + v2p[1] * up[1] * v2p[0]
           - v2p[1] * up[1] * vp[0] - v2p[0] * up[0] * v2p[1] + v2p[0] * up[0] * vp[1]
           + u2p[0] * vp[0] * v2p[1] - u2p[0] * vp[0] * vp[1])
    den = (u2p[1] * vp[1] * up[0] - u2p[1] * vp[1] * u2p[0] - v2p[1] * up[1] * up[0]
           + v2p[1] * up[1] * u2p[0] + v2p[0] * up[0] * up[1] - v2p[0] * up[0] * u2p[1]
           - u2p[0] * vp[0] * up[1] + u2p[0] * vp[0] * u2p[1])
    phi = np.arctan(num / den)
    theta = np.arctan(((u2p[0] - up[0]) * np.sin(phi) + (vp[0] - v2p[0]) * np.cos(phi))
                      / (u2p[0] * vp[0] - v2p[0] * up[0]))
    s_paper = np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), np.sin(theta)])
    assert angle_to(translation_from_two_points(x1, x2, R), s_paper) < 1e-9


def test_one_point_exact_and_equals_eq_4_4():
    rng = np.random.default_rng(2)
    for _ in range(20):
        x1, x2, R, t, _ = two_views(rng, 1, planar=True)
        s = translation_from_one_point(x1, x2, R)
        assert angle_to(s, t) < 1e-9
        a = np.array([*x1[0], 1.0]) @ R.T
        phi = np.arctan((x2[0, 1] - a[1] / a[2]) / (x2[0, 0] - a[0] / a[2]))  # eq. 4.4
        assert angle_to(s, np.array([np.cos(phi), np.sin(phi), 0.0])) < 1e-9


def test_sampson_distance_is_zero_on_true_geometry_and_grows_off_it():
    x1, x2, R, t, _ = two_views(np.random.default_rng(3), 50)
    E = skew(t) @ R
    assert np.max(sampson_distance(E, x1, x2)) < 1e-14
    # A 1 px shift perpendicular to the epipolar line gives about 1 px (~half if shared by 2 views).
    line = np.column_stack([x1, np.ones(50)]) @ E.T
    normal = line[:, :2] / np.linalg.norm(line[:, :2], axis=1, keepdims=True)
    d = sampson_distance(E, x1, x2 + normal / FOCAL) * FOCAL
    assert np.all((d > 0.3) & (d < 1.01))


@pytest.mark.parametrize("outlier_ratio", [0.1, 0.3, 0.6])
def test_two_point_classifies_inliers_with_noise_and_outliers(outlier_ratio):
    rng = np.random.default_rng(4)
    for trial in range(5):
        x1, x2, R, t, truth = two_views(rng, 200, outlier_ratio, noise_px=1.0)
        res = ransac_2pt(x1, x2, R, threshold=3.0 / FOCAL, seed=trial)
        assert res.method == "2pt" and not res.degenerate
        assert f1(res.inliers, truth) >= 0.95
        assert angle_to(res.t, t) < np.deg2rad(5)


@pytest.mark.parametrize("outlier_ratio", [0.1, 0.6])
def test_two_point_survives_gyro_noise_at_euroc_levels(outlier_ratio):
    rng = np.random.default_rng(5)
    for trial in range(5):
        x1, x2, R, _, truth = two_views(rng, 200, outlier_ratio, noise_px=1.0)
        R_gyro = R @ gyro_rotation_error(rng)
        res = ransac_2pt(x1, x2, R_gyro, threshold=3.0 / FOCAL, seed=trial)
        assert f1(res.inliers, truth) >= 0.95


@pytest.mark.parametrize("outlier_ratio", [0.1, 0.3, 0.6])
def test_one_point_classifies_inliers_on_planar_motion(outlier_ratio):
    rng = np.random.default_rng(6)
    for trial in range(5):
        x1, x2, R, t, truth = two_views(rng, 200, outlier_ratio, noise_px=1.0, planar=True)
        res = ransac_1pt(x1, x2, R @ gyro_rotation_error(rng), threshold=3.0 / FOCAL, seed=trial)
        assert res.method == "1pt"
        assert f1(res.inliers, truth) >= 0.95
        assert abs(res.t[2]) < 1e-12  # stays in the motion plane


def test_known_rotation_needs_fewer_iterations_than_opencv_five_point():
    """Same data at 40 % outliers: both classify well, the adaptive 2-point stop needs fewer."""
    rng = np.random.default_rng(7)
    x1, x2, R, _, truth = two_views(rng, 300, 0.4, noise_px=1.0)
    res2 = ransac_2pt(x1, x2, R, threshold=3.0 / FOCAL, seed=0)
    res5 = ransac_5pt(x1, x2, threshold=3.0 / FOCAL)
    assert f1(res5.inliers, truth) >= 0.9 and f1(res2.inliers, truth) >= 0.95
    # Adaptive stop: within one batch of what the found inlier ratio requires.
    assert res2.iterations <= required_iterations(res2.inlier_ratio, 2) + 32
    assert res2.iterations < res5.iterations


def test_required_iterations_formula():
    # Hartley-Zisserman Table 4.3 (p = 0.99): s=2, 50 % outliers -> 17; s=5, 50 % -> 146.
    assert required_iterations(0.5, 2) == 17
    assert required_iterations(0.5, 5) == 146
    assert required_iterations(0.7, 8, 0.99) == 78
    assert required_iterations(1.0, 5) == 1


def test_degenerate_minimal_samples_raise():
    rng = np.random.default_rng(8)
    x1, x2, R, _, _ = two_views(rng, 2)
    with pytest.raises(DegenerateProblemError, match="identical"):
        translation_from_two_points(np.vstack([x1[0], x1[0]]), np.vstack([x2[0], x2[0]]), R)
    rotated = np.column_stack([x1, np.ones(2)]) @ R.T
    pure_rotation = rotated[:, :2] / rotated[:, 2:]
    with pytest.raises(DegenerateProblemError, match="pure rotation"):
        translation_from_two_points(x1, pure_rotation, R)
    with pytest.raises(DegenerateProblemError, match="parallax"):
        translation_from_one_point(x1[:1], pure_rotation[:1], R)


@pytest.mark.parametrize("solver", [ransac_2pt, ransac_1pt])
def test_pure_rotation_is_reported_degenerate(solver):
    """Static rig / pure rotation: no translation, outliers still rejected by the rotation alone."""
    rng = np.random.default_rng(9)
    x1, _, R, _, truth = two_views(rng, 200, 0.3)
    m = np.column_stack([x1, np.ones(200)]) @ R.T
    x2 = m[:, :2] / m[:, 2:] + rng.normal(0, 0.5 / FOCAL, (200, 2))
    x2[~truth] = rng.uniform([-0.8, -0.5], [0.8, 0.5], (np.sum(~truth), 2))
    res = solver(x1, x2, R, threshold=3.0 / FOCAL, seed=0)
    assert res.degenerate and res.method == "rotation" and res.t is None
    assert f1(res.inliers, truth) >= 0.95


def test_eight_point_baseline_runs_on_the_same_data():
    x1, x2, _, _, truth = two_views(np.random.default_rng(10), 300, 0.2, noise_px=1.0)
    res = ransac_8pt(x1, x2, threshold=3.0 / FOCAL)
    assert res.method == "8pt" and f1(res.inliers, truth) >= 0.9


def test_bad_input_raises():
    x = np.zeros((5, 2))
    with pytest.raises(VinkitError, match="same length"):
        ransac_2pt(x, np.zeros((4, 2)), np.eye(3), 0.01)
    with pytest.raises(VinkitError, match=r"shape \(N, 2\)"):
        ransac_2pt(np.zeros((5, 3)), x, np.eye(3), 0.01)
    with pytest.raises(VinkitError, match="3x3"):
        ransac_2pt(x, x, np.eye(2), 0.01)
    with pytest.raises(DegenerateProblemError, match=">= 5"):
        ransac_5pt(x[:4], x[:4], 0.01)


def test_camera_rotation_from_preintegrated_gyro():
    """``camera_rotation(preintegrate(...).dR, T_BC)`` maps the camera at k to the camera at k+1."""
    from vinkit.geometry import make_T
    from vinkit.imu import preintegrate
    from vinkit.vision.ransac import camera_rotation

    w = np.array([0.3, -0.5, 0.8])  # constant body rate [rad/s]
    t = np.linspace(0.0, 0.05, 11)
    pim = preintegrate(t, np.tile(w, (11, 1)), np.tile([0, 0, 9.81], (11, 1)), 0.0, 0.05)
    T_BC = make_T(Exp([1.2, -0.4, 2.0]), [0.05, -0.02, 0.01])
    R_WB0 = Exp([0.1, 0.2, 0.3])
    R_WB1 = R_WB0 @ Exp(w * 0.05)
    R_CW = [(R @ T_BC[:3, :3]).T for R in (R_WB0, R_WB1)]
    np.testing.assert_allclose(camera_rotation(pim.dR, T_BC) @ R_CW[0], R_CW[1], atol=1e-9)
