"""Model 1 is exact for constant rate and specific force; numba kernels vs vinkit.geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec

from vinkit.geometry import Exp, Jl, Jr, skew
from vinkit.imu import preintegrate
from vinkit.imu.closed_form import (
    cross_cols_into,
    d_series_vec_into,
    gamma_coefficients,
    rate_coefficients,
    series_into,
    series_vec_into,
)
from vinkit.sensors import ZERO_IMU_NOISE


def _constant_motion_truth(w: np.ndarray, a: np.ndarray, T: float):
    """``R(T) = Exp(wT)``, ``beta = int Exp(ws) a ds``, ``alpha`` by adaptive quadrature."""
    beta = quad_vec(lambda s: Exp(w * s) @ a, 0.0, T, epsabs=1e-15, epsrel=1e-14)[0]
    alpha = quad_vec(lambda s: (T - s) * (Exp(w * s) @ a), 0.0, T, epsabs=1e-15, epsrel=1e-14)[0]
    return Exp(w * T), alpha, beta


@pytest.mark.parametrize("rate", [0.0, 1e-7, 0.5, 4.0])
def test_model1_exact_for_constant_measurements(rate: float) -> None:
    rng = np.random.default_rng(3)
    w = rng.normal(size=3)
    w *= rate / np.linalg.norm(w)
    a = np.array([0.3, -1.2, 9.81])
    t = np.linspace(0.0, 0.8, 161)  # 200 Hz, window ends between samples
    T0, T1 = 0.0, 0.7983
    pim = preintegrate(t, np.tile(w, (t.size, 1)), np.tile(a, (t.size, 1)), T0, T1, "cpi1", noise=ZERO_IMU_NOISE)
    R, alpha, beta = _constant_motion_truth(w, a, T1 - T0)
    assert pim.dt == pytest.approx(T1 - T0, abs=1e-15)
    np.testing.assert_allclose(pim.dR, R, atol=1e-12)
    np.testing.assert_allclose(pim.beta, beta, atol=1e-12)
    np.testing.assert_allclose(pim.alpha, alpha, atol=1e-12)


@pytest.mark.parametrize("model", ["cpi1", "discrete"])
def test_zero_rotation_reduces_to_polynomials(model: str) -> None:
    t = np.linspace(0.0, 1.0, 37)  # non-uniform window edges below
    a = np.array([1.5, -0.25, 9.0])
    pim = preintegrate(t, np.zeros((t.size, 3)), np.tile(a, (t.size, 1)), 0.013, 0.9, model)
    T = 0.9 - 0.013
    np.testing.assert_allclose(pim.dR, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(pim.beta, a * T, atol=1e-12)
    np.testing.assert_allclose(pim.alpha, 0.5 * a * T * T, atol=1e-12)


def _coefficients(wn: float, v: float) -> np.ndarray:
    out = np.zeros(8)
    rate_coefficients(wn, v, out)
    return out


def _series(c0: float, c1: float, c2: float, w: np.ndarray) -> np.ndarray:
    M = np.zeros((1, 3, 3))
    series_into(c0, c1, c2, np.asarray(w, dtype=float)[None, :], 0, M, 0)
    return M[0]


@pytest.mark.parametrize("theta", [0.0, 1e-6, 0.05, 0.3, 0.99, 1.01, 2.5])
def test_closed_form_integrals_match_geometry_and_quadrature(theta: float) -> None:
    rng = np.random.default_rng(int(theta * 100))
    dt = 0.02
    w = rng.normal(size=3)
    w *= theta / dt / np.linalg.norm(w)
    e1, e2, e3, e4, e5 = _coefficients(np.linalg.norm(w), dt)[:5]
    np.testing.assert_allclose(_series(1.0, e1, e2, w), Exp(w * dt), atol=1e-15)
    np.testing.assert_allclose(_series(dt, e2, e3, w), dt * Jl(w * dt), atol=1e-15)
    np.testing.assert_allclose(_series(dt, -e2, e3, w), dt * Jr(w * dt), atol=1e-15)
    G2q = quad_vec(lambda s: (dt - s) * Exp(w * s), 0.0, dt, epsabs=1e-18, epsrel=1e-13)[0]
    G3q = quad_vec(lambda s: 0.5 * (dt - s) ** 2 * Exp(w * s), 0.0, dt, epsabs=1e-20, epsrel=1e-13)[0]
    np.testing.assert_allclose(_series(dt**2 / 2, e3, e4, w), G2q, atol=1e-16)
    np.testing.assert_allclose(_series(dt**3 / 6, e4, e5, w), G3q, atol=1e-18)
    a = rng.normal(size=3)
    V = np.stack([w, a, np.zeros(3)])
    series_vec_into(dt**2 / 2, e3, e4, V, 0, 1, 2)
    np.testing.assert_allclose(V[2], G2q @ a, atol=1e-16)


@pytest.mark.parametrize("theta", [0.05, 0.4, 0.999, 1.001, 2.0])
def test_rate_coefficient_derivatives(theta: float) -> None:
    dt = 0.01
    wn = theta / dt
    h = wn * 1e-4
    c = _coefficients(wn, dt)
    fd = (_coefficients(wn + h, dt)[1:4] - _coefficients(wn - h, dt)[1:4]) / (2 * h * wn)
    np.testing.assert_allclose(c[5:8], fd, rtol=1e-6)
    np.testing.assert_allclose(gamma_coefficients(wn, dt), c[1:4], rtol=1e-15)


def test_rate_coefficient_small_angle_limits() -> None:
    dt = 0.01
    c = _coefficients(0.0, dt)
    expected = [dt, dt**2 / 2, dt**3 / 6, dt**4 / 24, dt**5 / 120, -(dt**4) / 12, -(dt**5) / 60, -(dt**6) / 360]
    np.testing.assert_allclose(c, expected, rtol=1e-15)


def test_derivative_of_series_vector_and_cross_columns() -> None:
    rng = np.random.default_rng(4)
    dt = 0.01
    w, a = 30.0 * rng.normal(size=3), rng.normal(size=3)

    def g2a(wv):
        c = _coefficients(np.linalg.norm(wv), dt)
        return _series(0.0, c[2], c[3], wv) @ a

    c = _coefficients(np.linalg.norm(w), dt)
    M = np.zeros((3, 3, 3))
    V = np.stack([w, a])
    d_series_vec_into(c[2], c[3], c[6], c[7], V, 0, 1, M, 0)
    D = M[0]
    h = 1e-5
    fd = np.column_stack([(g2a(w + h * e) - g2a(w - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(D, fd, rtol=1e-6, atol=1e-14)
    M[1] = Exp(rng.normal(size=3))
    cross_cols_into(M, 1, V, 1, 2, -2.0)
    np.testing.assert_allclose(M[2], -2.0 * M[1] @ skew(a), atol=1e-15)
