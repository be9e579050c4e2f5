"""Analytic Jacobians of both EKFs and of the mode charts against central finite differences."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vinkit.estimation.ekf import FullState, FullStateEkf, ObservableModeEkf, ObservableModes
from vinkit.estimation.ekf._common import imu_step, projection_jacobian
from vinkit.estimation.ekf.modes import M_CHART, NORTH_CHART, SOUTH_CHART
from vinkit.geometry import Exp
from vinkit.sensors import ImuNoise

NOISE = ImuNoise(1e-3, 1e-2, 1e-4, 1e-3)
EPS = 1e-6
RNG = np.random.default_rng(7)
GYRO, ACCEL, DT = np.array([0.4, -0.3, 0.9]), np.array([0.7, -0.2, 9.5]), 0.05


def _num_jac(f, n: int) -> np.ndarray:
    cols = [(f(EPS * e) - f(-EPS * e)) / (2 * EPS) for e in np.eye(n)]
    return np.array(cols).T


def _full_filter(n_features: int, bias: bool) -> FullStateEkf:
    feats = np.vstack([np.zeros(3), [2.0, 0.0, 1.0], RNG.normal(size=(max(n_features - 2, 0), 3))])
    x = FullState(
        r=np.array([0.5, -0.4, -3.0]),
        v=np.array([0.3, 0.1, -0.2]),
        R=Exp([0.4, -0.3, 0.8]),
        features=feats[:n_features],
        ba=np.array([0.02, -0.01, 0.03]) if bias else np.zeros(3),
        bg=np.array([0.01, 0.02, -0.01]) if bias else np.zeros(3),
    )
    ekf = FullStateEkf(x, np.eye(9 + (n_features >= 2) * 2 + 6 * bias + 3 * max(n_features - 2, 0)),
                       NOISE, estimate_bias=bias)
    assert ekf.P.shape == (ekf.dim, ekf.dim)
    return ekf


@pytest.mark.parametrize(("n_features", "bias"), [(1, False), (4, True)])
def test_full_transition_matches_finite_differences(n_features, bias):
    ekf = _full_filter(n_features, bias)
    s = imu_step(DT, GYRO, ACCEL, ekf.x.bg, ekf.x.ba)
    Phi, G = ekf.linearize(s)
    ref = ekf.predict_state(s)

    def moved(dx):
        x = ekf.inject(dx)
        return ekf.error(ekf.predict_state(imu_step(DT, GYRO, ACCEL, x.bg, x.ba), x), ref)

    np.testing.assert_allclose(Phi, _num_jac(moved, ekf.dim), atol=1e-7)

    def noisy(n):  # noise enters as w_true = w_m - n_g, a_true = a_m - n_a
        st = imu_step(DT, GYRO - n[:3], ACCEL - n[3:], ekf.x.bg, ekf.x.ba)
        return ekf.error(ekf.predict_state(st), ref)

    np.testing.assert_allclose(G, _num_jac(noisy, 6), atol=1e-7)


@pytest.mark.parametrize("n_features", [1, 4])
def test_full_measurement_jacobian(n_features):
    ekf = _full_filter(n_features, True)
    for i in range(n_features):
        _, H = ekf.measurement(i)
        num = _num_jac(lambda dx, i=i: ekf.measurement(i, ekf.inject(dx))[0], ekf.dim)
        np.testing.assert_allclose(H, num, atol=1e-7)


def test_projection_jacobian():
    F = np.array([0.3, -0.7, 2.5])
    _, H = projection_jacobian(F)
    np.testing.assert_allclose(H, _num_jac(lambda d: projection_jacobian(F + d)[0], 3), atol=1e-8)


def _observable_filter(z: np.ndarray, chart_name: str) -> ObservableModeEkf:
    F = np.array([[0.3, -0.2, 3.0], [1.0, 0.5, 4.0]])
    ekf = ObservableModeEkf(ObservableModes(F=F, V=np.array([0.2, -0.1, 0.3]), z=z),
                            np.eye(11), NOISE, P0_chart=chart_name, m_leave=0.0)
    assert ekf.chart.name == chart_name
    return ekf


@pytest.mark.parametrize(
    ("z", "chart_name"),
    [(Exp([0.3, -0.4, 0.2])[2], "m"), (Exp([0.02, 0.01, 0.3])[2], "south"), (Exp([2.9, 0.1, 0])[2], "north")],
)
def test_observable_transition_matches_finite_differences(z, chart_name):
    ekf = _observable_filter(z, chart_name)
    st = imu_step(DT, GYRO, ACCEL)
    Phi, G = ekf.linearize(st)
    F1, V1, s1 = ekf.predict(st)
    ref = np.concatenate([F1.ravel(), V1, s1])

    def moved(dx):
        other = copy.deepcopy(ekf)
        other.inject(dx)
        return np.concatenate([a.ravel() for a in other.predict(st)]) - ref

    np.testing.assert_allclose(Phi, _num_jac(moved, ekf.dim), atol=1e-6)

    def noisy(n):
        return np.concatenate([a.ravel() for a in ekf.predict(imu_step(DT, GYRO - n[:3], ACCEL - n[3:]))]) - ref

    np.testing.assert_allclose(G, _num_jac(noisy, 6), atol=1e-6)


@pytest.mark.parametrize("chart", [M_CHART, SOUTH_CHART, NORTH_CHART])
def test_chart_round_trip_and_jacobians(chart):
    z = Exp([0.5, -0.3, 0.1])[2]
    s, ds_dz = chart.from_z(z)
    z_back, dz_ds = chart.to_z(s)
    np.testing.assert_allclose(z_back, z, atol=1e-14)
    np.testing.assert_allclose(dz_ds, _num_jac(lambda d: chart.to_z(s + d)[0], 2), atol=1e-8)
    np.testing.assert_allclose(ds_dz, _num_jac(lambda d: chart.from_z(z + d)[0], 3), atol=1e-7)
    np.testing.assert_allclose(ds_dz @ dz_ds, np.eye(2), atol=1e-12)


def test_sphere_bearing_jacobian():
    """Spherical bearings: ``h(F) = B^T F/|F|`` on the tangent basis ``B`` at the prediction."""
    from vinkit.estimation.ekf._common import _sphere_row, tangent_basis

    F = np.array([0.3, -0.7, -2.5])  # behind a pinhole camera, fine for a bearing sensor
    mu = F / np.linalg.norm(F)
    res, H, _ = _sphere_row(F, mu, 0.01)
    np.testing.assert_allclose(res, 0.0, atol=1e-15)
    B = tangent_basis(mu)
    np.testing.assert_allclose(B.T @ B, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(H, _num_jac(lambda d: B.T @ ((F + d) / np.linalg.norm(F + d)), 3), atol=1e-8)
