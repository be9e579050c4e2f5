"""Relative-pose factor (CPI eq. 125, App. D): Jacobians against finite differences, in GTSAM next to
the CPI factors, and the camera-to-IMU covariance transfer (eq. 123-124)."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from _motion import G, constant_rate_motion

from vinkit.estimation.direct.factor import relative_pose_factor, relative_pose_residual
from vinkit.geometry import Exp, Log, make_T
from vinkit.gtsam import cpi_factor
from vinkit.imu import preintegrate
from vinkit.sensors import EUROC_IMU_NOISE
from vinkit.sim.presets import EUROC_CAM0
from vinkit.vision.direct import camera_to_imu

EPS = 1e-6


def _poses(rng):
    Rk, Rj = Exp(rng.normal(0, 1, 3)), Exp(rng.normal(0, 1, 3))
    pk, pj = rng.normal(0, 2, 3), rng.normal(0, 2, 3)
    R_m = Rk.T @ Rj @ Exp(rng.normal(0, 0.05, 3))
    p_m = Rk.T @ (pj - pk) + rng.normal(0, 0.05, 3)
    return Rk, pk, Rj, pj, R_m, p_m


@pytest.mark.parametrize("seed", range(5))
def test_residual_jacobians_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    Rk, pk, Rj, pj, R_m, p_m = _poses(rng)
    e0, J = relative_pose_residual(Rk, pk, Rj, pj, R_m, p_m)
    for name, f in (
            ("theta_k", lambda d: relative_pose_residual(Rk @ Exp(d), pk, Rj, pj, R_m, p_m)[0]),
            ("p_k", lambda d: relative_pose_residual(Rk, pk + d, Rj, pj, R_m, p_m)[0]),
            ("theta_j", lambda d: relative_pose_residual(Rk, pk, Rj @ Exp(d), pj, R_m, p_m)[0]),
            ("p_j", lambda d: relative_pose_residual(Rk, pk, Rj, pj + d, R_m, p_m)[0])):
        num = np.column_stack([(f(EPS * np.eye(3)[i]) - f(-EPS * np.eye(3)[i])) / (2 * EPS) for i in range(3)])
        np.testing.assert_allclose(J[name], num, atol=1e-7, err_msg=name)


def test_residual_is_zero_at_the_measurement_and_matches_the_paper_quaternion_form():
    rng = np.random.default_rng(7)
    Rk, pk, Rj, pj, _, _ = _poses(rng)
    e, _ = relative_pose_residual(Rk, pk, Rj, pj, Rk.T @ Rj, Rk.T @ (pj - pk))
    np.testing.assert_allclose(e, 0.0, atol=1e-12)
    # eq. 125's rotation R_Gj^T R_Gk R_kj_m is Exp(-e_theta) (JPL sign): a small measurement error
    R_m = Rk.T @ Rj @ Exp(np.array([1e-3, -2e-3, 5e-4]))
    e, _ = relative_pose_residual(Rk, pk, Rj, pj, R_m, Rk.T @ (pj - pk))
    np.testing.assert_allclose(Log(Rj.T @ Rk @ R_m), -e[:3], atol=1e-12)


def test_gtsam_factor_jacobians_match_numerical_derivatives_on_pose3():
    rng = np.random.default_rng(3)
    Rk, pk, Rj, pj, R_m, p_m = _poses(rng)
    cov = np.diag([1e-4, 2e-4, 3e-4, 1e-3, 2e-3, 3e-3])
    f = relative_pose_factor(1, 2, R_m, p_m, cov)
    vals = gtsam.Values()
    vals.insert(1, gtsam.Pose3(gtsam.Rot3(Rk), pk))
    vals.insert(2, gtsam.Pose3(gtsam.Rot3(Rj), pj))
    lin = f.linearize(vals)
    A, b = lin.jacobian()
    L = np.linalg.cholesky(np.linalg.inv(cov))  # whitening: A = W H with W^T W = cov^-1
    for col, key in ((0, 1), (6, 2)):
        num = np.zeros((6, 6))
        for i in range(6):
            for s in (1, -1):
                v = gtsam.Values(vals)
                v.update(key, vals.atPose3(key).retract(s * EPS * np.eye(6)[i]))
                num[:, i] += s * f.unwhitenedError(v) / (2 * EPS)
        np.testing.assert_allclose(np.abs(A[:, col:col + 6]), np.abs(L.T @ num), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(A[:, col:col + 6].T @ A[:, col:col + 6], num.T @ np.linalg.inv(cov) @ num,
                                   rtol=1e-5, atol=1e-3)


def test_camera_to_imu_covariance_is_the_first_order_transfer():
    rng = np.random.default_rng(5)
    T_BC = EUROC_CAM0.T_BS
    R_c, p_c = Exp(rng.normal(0, 0.1, 3)), rng.normal(0, 0.2, 3)
    R0, p0, _ = camera_to_imu(R_c, p_c, np.eye(6), T_BC)
    # the IMU relative pose is exactly T_BC T_KQ T_BC^-1
    T = T_BC @ make_T(R_c, p_c) @ np.linalg.inv(T_BC)
    np.testing.assert_allclose(T[:3, :3], R0, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], p0, atol=1e-12)
    G = np.zeros((6, 6))
    for i in range(6):
        d = EPS * np.eye(6)[i]
        Rp, pp, _ = camera_to_imu(R_c @ Exp(d[:3]), p_c + d[3:], np.eye(6), T_BC)
        Rm, pm, _ = camera_to_imu(R_c @ Exp(-d[:3]), p_c - d[3:], np.eye(6), T_BC)
        G[:3, i] = (Log(R0.T @ Rp) - Log(R0.T @ Rm)) / (2 * EPS)
        G[3:, i] = (pp - pm) / (2 * EPS)
    cov_c = np.diag(rng.uniform(1e-6, 1e-4, 6))
    _, _, cov_i = camera_to_imu(R_c, p_c, cov_c, T_BC)
    np.testing.assert_allclose(cov_i, G @ cov_c @ G.T, rtol=1e-6, atol=1e-14)


@pytest.mark.parametrize("model", ["cpi1", "cpi2", "discrete"])
def test_relative_pose_and_cpi_factors_recover_a_perturbed_state_in_isam2(model):
    """Three states on a noise-free motion: CPI factors between them and one relative-pose factor
    from the first to the last; iSAM2 from perturbed values (2 deg, 5 cm) returns the true poses
    (to the 1e-3 level of the Euler-integrated truth)."""
    t, gyro, accel, truth = constant_rate_motion(1.0)
    times = [0.0, 0.5, 1.0]
    graph, vals = gtsam.NonlinearFactorGraph(), gtsam.Values()
    X, V, B = (lambda i: gtsam.symbol("x", i)), (lambda i: gtsam.symbol("v", i)), (lambda i: gtsam.symbol("b", i))
    rng = np.random.default_rng(0)
    for i, ti in enumerate(times):
        Rt, pt, vt = truth[ti]
        vals.insert(X(i), gtsam.Pose3(gtsam.Rot3(Rt @ Exp(rng.normal(0, 0.02, 3))), pt + rng.normal(0, 0.05, 3)))
        vals.insert(V(i), vt + rng.normal(0, 0.05, 3))
        vals.insert(B(i), gtsam.imuBias.ConstantBias())
    R0, p0, v0 = truth[0.0]
    graph.add(gtsam.PriorFactorPose3(X(0), gtsam.Pose3(gtsam.Rot3(R0), p0), gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    graph.add(gtsam.PriorFactorVector(V(0), v0, gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
    graph.add(gtsam.PriorFactorConstantBias(B(0), gtsam.imuBias.ConstantBias(),
                                            gtsam.noiseModel.Isotropic.Sigma(6, 1e-6)))
    for i in range(2):
        pim = preintegrate(t, gyro, accel, times[i], times[i + 1], model, R_lin=truth[times[i]][0],
                           noise=EUROC_IMU_NOISE, gravity=G)
        graph.add(cpi_factor(pim, X(i), V(i), X(i + 1), V(i + 1), B(i), B(i + 1)))
    Rk, pk, _ = truth[0.0]
    Rj, pj, _ = truth[1.0]
    graph.add(relative_pose_factor(X(0), X(2), Rk.T @ Rj, Rk.T @ (pj - pk), np.eye(6) * 1e-6))
    isam = gtsam.ISAM2()
    isam.update(graph, vals)
    for _ in range(3):
        isam.update()
    est = isam.calculateEstimate()
    for i, ti in enumerate(times):
        Rt, pt, _ = truth[ti]
        T = est.atPose3(X(i))
        assert np.linalg.norm(Log(Rt.T @ T.rotation().matrix())) < 1e-3
        assert np.linalg.norm(T.translation() - pt) < 3e-3
