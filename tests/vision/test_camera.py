"""Camera models against OpenCV (projectPoints, undistortPoints, fisheye) and finite differences."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vinkit.errors import VinkitError
from vinkit.geometry import make_T
from vinkit.sensors import CameraCalibration
from vinkit.vision.camera import (
    CameraModel,
    epipolar_distance,
    essential_matrix,
    inverse_depth,
    relative_pose,
)

# EuRoC V1_01 cam0/cam1 (sensor.yaml) and TUM-VI cam0 (512x512 equidistant).
EUROC_CAM0 = CameraCalibration((458.654, 457.296, 367.215, 248.375), "radial-tangential",
                               (-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05), (752, 480))
TUMVI_CAM0 = CameraCalibration((190.978477, 190.973307, 254.931706, 256.897442), "equidistant",
                               (0.003482389402, 0.000715034845, -0.002053236141, 0.000202936736),
                               (512, 512))


def _points(rng: np.random.Generator, n: int, half_fov: float) -> np.ndarray:
    """Random points in front of the camera within ``half_fov`` [rad] of the optical axis."""
    ang = rng.uniform(0, half_fov, n)
    az = rng.uniform(-np.pi, np.pi, n)
    depth = rng.uniform(0.5, 10.0, n)
    d = np.column_stack([np.sin(ang) * np.cos(az), np.sin(ang) * np.sin(az), np.cos(ang)])
    return d * depth[:, None]


@pytest.fixture(params=["radtan", "equi", "none"])
def camera(request) -> CameraModel:
    if request.param == "radtan":
        return CameraModel.from_calibration(EUROC_CAM0)
    if request.param == "equi":
        return CameraModel.from_calibration(TUMVI_CAM0)
    return CameraModel((400.0, 410.0, 320.0, 240.0), "none", (), (640, 480), np.eye(4))


def _cv_project(cam: CameraModel, P: np.ndarray) -> np.ndarray:
    zero = np.zeros(3)
    if cam.distortion_model == "equidistant":
        dist = np.array(cam.distortion)
        uv, _ = cv2.fisheye.projectPoints(P[:, None, :], zero, zero, cam.K, dist)
    else:
        dist = np.array(cam.distortion) if cam.distortion else np.zeros(4)
        uv, _ = cv2.projectPoints(P, zero, zero, cam.K, dist)
    return uv.reshape(-1, 2)


def test_project_matches_opencv(camera: CameraModel):
    rng = np.random.default_rng(0)
    # Within the field where the radial-tangential polynomial is monotonic (EuRoC ~ 45 deg).
    P = _points(rng, 500, np.deg2rad(40 if camera.distortion_model != "equidistant" else 80))
    np.testing.assert_allclose(camera.project(P), _cv_project(camera, P), atol=1e-9)


def test_project_jacobian_matches_finite_differences(camera: CameraModel):
    rng = np.random.default_rng(1)
    P = _points(rng, 50, np.deg2rad(35))
    _, J = camera.project(P, jacobian=True)
    h = 1e-6
    for j in range(3):
        dP = np.zeros(3)
        dP[j] = h
        num = (camera.project(P + dP) - camera.project(P - dP)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], num, rtol=1e-6, atol=1e-6)


def test_project_jacobian_matches_opencv_tvec_jacobian():
    """With rvec = 0, OpenCV's d uv / d tvec is exactly d uv / d P_C."""
    cam = CameraModel.from_calibration(EUROC_CAM0)
    P = _points(np.random.default_rng(2), 20, np.deg2rad(35))
    _, J = cam.project(P, jacobian=True)
    for i, p in enumerate(P):
        dist = np.array(cam.distortion)
        _, Jcv = cv2.projectPoints(np.zeros((1, 3)), np.zeros(3), p, cam.K, dist)
        np.testing.assert_allclose(J[i], Jcv[:, 3:6], rtol=1e-9, atol=1e-9)


def test_distort_jacobian_matches_finite_differences(camera: CameraModel):
    xy = np.random.default_rng(3).uniform(-0.6, 0.6, (40, 2))
    xy[0] = 0.0  # the optical axis (r = 0) is a special case of the equidistant model
    _, J = camera.distort(xy, jacobian=True)
    h = 1e-7
    for j in range(2):
        d = np.zeros(2)
        d[j] = h
        num = (camera.distort(xy + d) - camera.distort(xy - d)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], num, rtol=1e-6, atol=1e-7)


def test_undistort_inverts_projection(camera: CameraModel):
    P = _points(np.random.default_rng(4), 500, np.deg2rad(40))
    uv = camera.project(P)
    np.testing.assert_allclose(camera.undistort(uv), P[:, :2] / P[:, 2:], atol=1e-11)
    rays = camera.unproject(uv)
    np.testing.assert_allclose(rays[:, 2], 1.0)
    np.testing.assert_allclose(camera.project(rays), uv, atol=1e-8)


def test_undistort_matches_opencv_on_the_whole_euroc_image():
    cam = CameraModel.from_calibration(EUROC_CAM0)
    u, v = np.meshgrid(np.linspace(0, 751, 40), np.linspace(0, 479, 30))
    uv = np.column_stack([u.ravel(), v.ravel()])
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    ref = cv2.undistortPoints(uv[:, None, :], cam.K, np.array(cam.distortion), criteria=crit)
    np.testing.assert_allclose(cam.undistort(uv), ref.reshape(-1, 2), atol=1e-9)


def test_undistort_matches_opencv_fisheye():
    cam = CameraModel.from_calibration(TUMVI_CAM0)
    u, v = np.meshgrid(np.linspace(0, 511, 30), np.linspace(0, 511, 30))
    uv = np.column_stack([u.ravel(), v.ravel()])
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    dist = np.array(cam.distortion)
    ref = cv2.fisheye.undistortPoints(uv[:, None, :], cam.K, dist, criteria=crit).reshape(-1, 2)
    xy = cam.undistort(uv)
    # Rays within 80 deg of the axis have normalized coordinates; beyond 90 deg there are none.
    theta = np.arctan(np.hypot(*ref.T))
    inside = np.hypot(*((uv - cam.K[:2, 2]) / np.diag(cam.K)[:2]).T) < np.deg2rad(80)
    np.testing.assert_allclose(xy[inside], ref[inside], rtol=1e-9, atol=1e-9)
    assert np.all(theta[inside] < np.deg2rad(81))
    beyond = np.hypot(*((uv - cam.K[:2, 2]) / np.diag(cam.K)[:2]).T) > np.deg2rad(91)
    assert beyond.any() and np.all(np.isnan(xy[beyond]))


def test_undistort_jacobian_is_inverse_of_forward(camera: CameraModel):
    uv = camera.project(_points(np.random.default_rng(5), 30, np.deg2rad(30)))
    xy, J = camera.undistort(uv, jacobian=True)
    h = 1e-4
    for j in range(2):
        d = np.zeros(2)
        d[j] = h
        num = (camera.undistort(uv + d) - camera.undistort(uv - d)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], num, rtol=1e-6, atol=1e-9)


def test_points_behind_camera_give_nan():
    cam = CameraModel.from_calibration(EUROC_CAM0)
    uv = cam.project(np.array([[0.1, 0.2, -1.0], [0.1, 0.2, 1.0]]))
    assert np.all(np.isnan(uv[0])) and np.all(np.isfinite(uv[1]))


def test_stereo_extrinsics_and_epipolar_geometry():
    rng = np.random.default_rng(6)
    cam0 = CameraModel.from_calibration(EUROC_CAM0)
    R = cv2.Rodrigues(np.array([0.01, -0.02, 0.005]))[0]
    T_B1 = make_T(R, [0.11, 0.002, -0.001])
    cam1 = CameraModel(cam0.intrinsics, cam0.distortion_model, cam0.distortion, cam0.resolution,
                       cam0.T_BC @ T_B1)
    T_10 = relative_pose(cam0, cam1)
    np.testing.assert_allclose(T_10 @ T_B1, np.eye(4), atol=1e-12)
    P0 = _points(rng, 100, np.deg2rad(30))
    P1 = P0 @ T_10[:3, :3].T + T_10[:3, 3]
    E = essential_matrix(T_10)
    d = epipolar_distance(E, P0[:, :2] / P0[:, 2:], P1[:, :2] / P1[:, 2:])
    assert np.max(d) < 1e-12
    # Moving the right point 1 normalized unit along y (perpendicular to the ~horizontal epipolar
    # lines of this rig) gives a distance close to 1.
    shifted = P1[:, :2] / P1[:, 2:] + [0.0, 1.0]
    assert np.all(np.abs(epipolar_distance(E, P0[:, :2] / P0[:, 2:], shifted) - 1.0) < 0.05)


def test_inverse_depth_of_stereo_matches():
    rng = np.random.default_rng(7)
    T_10 = make_T(cv2.Rodrigues(np.array([0.01, 0.02, -0.01]))[0], [-0.11, 0.001, 0.002])
    P0 = _points(rng, 100, np.deg2rad(30))
    P1 = P0 @ T_10[:3, :3].T + T_10[:3, 3]
    rho = inverse_depth(T_10, P0[:, :2] / P0[:, 2:], P1[:, :2] / P1[:, 2:])
    np.testing.assert_allclose(rho, 1.0 / P0[:, 2], rtol=1e-9)
    # The match of the point -P0 (same left ray, negative depth) lies beyond the infinity point.
    Pb = -P0[:1] @ T_10[:3, :3].T + T_10[:3, 3]
    rho_b = inverse_depth(T_10, P0[:1, :2] / P0[:1, 2:], Pb[:, :2] / Pb[:, 2:])
    np.testing.assert_allclose(rho_b, -1.0 / P0[0, 2], rtol=1e-9)


def test_bad_input_raises():
    with pytest.raises(VinkitError, match="distortion_model"):
        CameraModel((1.0, 1.0, 0.0, 0.0), "weird", (), (10, 10), np.eye(4))
    with pytest.raises(VinkitError, match="4 coefficients"):
        CameraModel((1.0, 1.0, 0.0, 0.0), "radtan", (0.1,), (10, 10), np.eye(4))
    cam = CameraModel.from_calibration(EUROC_CAM0)
    with pytest.raises(VinkitError, match="752x480"):
        cam.check_image(np.zeros((480, 640), np.uint8), "img.png")
    with pytest.raises(VinkitError, match=r"shape \(N, 3\)"):
        cam.project(np.zeros((4, 2)))
