"""Model 1 is exact for constant rate and specific force; numba kernels vs vinkit.geometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec

from vinkit.geometry import Exp, Jl, Jr
from vinkit.imu import preintegrate
from vinkit.imu.closed_form import interval_integrals, rate_coefficients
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


@pytest.mark.parametrize("theta", [0.0, 1e-6, 0.3, 0.99, 1.01, 2.5])
def test_interval_integrals_match_geometry_and_quadrature(theta: float) -> None:
    rng = np.random.default_rng(int(theta * 100))
    dt = 0.02
    w = rng.normal(size=3)
    w *= theta / dt / np.linalg.norm(w)
    dR, G1, G2, _ = interval_integrals(w, dt)
    np.testing.assert_allclose(dR, Exp(w * dt), atol=1e-15)
    np.testing.assert_allclose(G1, dt * Jl(w * dt), atol=1e-15)
    G1_neg = interval_integrals(-w, dt)[1]
    np.testing.assert_allclose(G1_neg, dt * Jr(w * dt), atol=1e-15)
    G2q = quad_vec(lambda s: (dt - s) * Exp(w * s), 0.0, dt, epsabs=1e-18, epsrel=1e-13)[0]
    np.testing.assert_allclose(G2, G2q, atol=1e-16)


@pytest.mark.parametrize("theta", [0.05, 0.4, 0.999, 1.001, 2.0])
def test_rate_coefficient_derivatives(theta: float) -> None:
    dt = 0.01
    wn = theta / dt
    h = wn * 1e-4
    c = rate_coefficients(wn, dt)
    fd = (rate_coefficients(wn + h, dt)[1:4] - rate_coefficients(wn - h, dt)[1:4]) / (2 * h * wn)
    np.testing.assert_allclose(c[4:7], fd, rtol=1e-6)


def test_rate_coefficient_small_angle_limits() -> None:
    dt = 0.01
    c = rate_coefficients(0.0, dt)
    expected = [dt, dt**2 / 2, dt**3 / 6, dt**4 / 24, -(dt**4) / 12, -(dt**5) / 60, -(dt**6) / 360]
    np.testing.assert_allclose(c, expected, rtol=1e-15)
