"""The discrete model is Forster's on-manifold scheme: compare with GTSAM's Manifold class.

GTSAM conventions (checked through its Python API): ``MakeSharedU(g)`` has gravity ``[0, 0, -g]``;
``setGyroscopeCovariance``/``setAccelerometerCovariance`` take continuous densities squared
(``sigma^2 I``, GTSAM divides by ``dt`` per sample); ``integrationCovariance`` is set to zero since
vinkit has no such term. ``preintMeasCov`` is 9x9 in the order ``[rot, pos, vel]`` of the NavState
tangent, where ``pos``/``vel`` errors are expressed in the *current* body frame ``j``
(``p = p_hat + R_ij dp``). vinkit's errors are additive in frame k, so the documented reordering is
``cov_vinkit[[theta, beta, alpha]] = T cov_gtsam[[rot, vel, pos]] T^T`` with
``T = diag(I, R_ij, R_ij)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.imu import preintegrate
from vinkit.sensors import ImuNoise

gtsam = pytest.importorskip("gtsam")


def _gtsam_pim(t, gyro, accel, noise, bg, ba, g):
    params = gtsam.PreintegrationParams.MakeSharedU(g)
    params.setGyroscopeCovariance(noise.sigma_g**2 * np.eye(3))
    params.setAccelerometerCovariance(noise.sigma_a**2 * np.eye(3))
    params.setIntegrationCovariance(np.zeros((3, 3)))
    pim = gtsam.PreintegratedImuMeasurementsManifold(params, gtsam.imuBias.ConstantBias(ba, bg))
    for i in range(t.size - 1):
        pim.integrateMeasurement(accel[i], gyro[i], t[i + 1] - t[i])
    return pim


def test_discrete_matches_gtsam_manifold() -> None:
    rng = np.random.default_rng(7)
    n = 120
    t = np.cumsum(rng.uniform(0.003, 0.007, n))  # non-uniform 200 Hz
    gyro = rng.normal(0.0, 1.5, (n, 3))
    accel = rng.normal(0.0, 3.0, (n, 3)) + [0.0, 0.0, 9.81]
    bg = np.array([0.01, -0.02, 0.015])
    ba = np.array([0.1, 0.05, -0.08])
    # No bias random walk: GTSAM's 9x9 covariance has no bias states.
    noise = ImuNoise(sigma_g=2e-3, sigma_a=3e-2, sigma_bg=0.0, sigma_ba=0.0)
    ours = preintegrate(t, gyro, accel, t[0], t[-1], "discrete", bg, ba, noise)
    ref = _gtsam_pim(t, gyro, accel, noise, bg, ba, 9.81)

    R_ij = ref.deltaRij().matrix()
    np.testing.assert_allclose(ours.dR, R_ij, atol=1e-9)
    np.testing.assert_allclose(ours.alpha, ref.deltaPij(), atol=1e-9)
    np.testing.assert_allclose(ours.beta, ref.deltaVij(), atol=1e-9)

    C = ref.preintMeasCov()
    order = np.r_[0:3, 6:9, 3:6]  # [rot, vel, pos]
    T = np.zeros((9, 9))
    T[0:3, 0:3] = np.eye(3)
    T[3:6, 3:6] = R_ij
    T[6:9, 6:9] = R_ij
    expected = T @ C[np.ix_(order, order)] @ T.T
    sel = np.r_[0:3, 6:9, 12:15]  # [dtheta, dbeta, dalpha] of vinkit's 15-state
    got = ours.cov[np.ix_(sel, sel)]
    scale = np.sqrt(np.outer(np.diag(expected), np.diag(expected)))
    np.testing.assert_allclose(got / scale, expected / scale, atol=1e-9)
    np.testing.assert_allclose(np.diag(got), np.diag(expected), rtol=1e-9)
