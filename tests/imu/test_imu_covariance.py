"""Closed-form covariance (eq. 64-70, 93-98) against an RK4 integration of the Lyapunov equation.

``dP/du = F(u) P + P F(u)^T + G(u) Qc G(u)^T`` is integrated with 40 RK4 substeps per IMU
interval from the continuous error dynamics of eq. 64 (Model 1) and eq. 93-94 (Model 2, with the
clone permutation of eq. 97 after every interval), as the paper's reference implementation does
with one step. The substep orientation is the exact ``R_{k,tau} Exp(w s)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from vinkit.geometry import Exp, gravity_vector, skew
from vinkit.imu import Preintegrator
from vinkit.sensors import ImuNoise

NOISE = ImuNoise(sigma_g=2e-3, sigma_a=2e-2, sigma_bg=2e-4, sigma_ba=3e-2)
SUBSTEPS = 40


def _lyapunov_rk4(model, dts, W, A, bg, ba, R_lin):
    n = 18 if model == "cpi2" else 15
    P = np.zeros((n, n))
    R = np.eye(3)
    g_k = R_lin.T @ gravity_vector(9.81)
    GQG = np.zeros((n, n))
    GQG[0:3, 0:3] = NOISE.sigma_g**2 * np.eye(3)
    GQG[3:6, 3:6] = NOISE.sigma_bg**2 * np.eye(3)
    GQG[6:9, 6:9] = NOISE.sigma_a**2 * np.eye(3)  # R_u sigma_a^2 R_u^T
    GQG[9:12, 9:12] = NOISE.sigma_ba**2 * np.eye(3)
    for dt, wm, am in zip(dts, W, A, strict=True):
        w = wm - bg
        a = am - ba
        g_tau = R.T @ g_k
        if model == "cpi2":
            a = a + g_tau

        def F(s, R=R, w=w, a=a, g_tau=g_tau):
            Ru = R @ Exp(w * s)
            Fm = np.zeros((n, n))
            Fm[0:3, 0:3] = -skew(w)
            Fm[0:3, 3:6] = -np.eye(3)
            Fm[6:9, 0:3] = -Ru @ skew(a)
            Fm[6:9, 9:12] = -Ru
            Fm[12:15, 6:9] = np.eye(3)
            if n == 18:
                Fm[6:9, 15:18] = Ru @ skew(g_tau)
            return Fm

        def rhs(s, P):
            Fm = F(s)
            return Fm @ P + P @ Fm.T + GQG

        h = dt / SUBSTEPS
        for k in range(SUBSTEPS):
            s = k * h
            k1 = rhs(s, P)
            k2 = rhs(s + h / 2, P + h / 2 * k1)
            k3 = rhs(s + h / 2, P + h / 2 * k2)
            k4 = rhs(s + h, P + h * k3)
            P = P + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        R = R @ Exp(w * dt)
        if n == 18:
            P[15:18, :] = P[0:3, :]
            P[:, 15:18] = P[:, 0:3]
    return P[:15, :15]


@pytest.mark.parametrize("model", ["cpi1", "cpi2"])
def test_covariance_matches_rk4_lyapunov(model: str) -> None:
    rng = np.random.default_rng(8)
    m = 25
    dts = rng.uniform(0.004, 0.006, m)
    W = rng.normal(0.0, 2.0, (m, 3))
    A = rng.normal(0.0, 3.0, (m, 3)) + [0.0, 0.0, 9.81]
    bg, ba = np.array([0.01, 0.0, -0.02]), np.array([0.1, -0.05, 0.0])
    R_lin = Exp([0.3, -0.4, 0.2])
    integ = Preintegrator(model, bg, ba, NOISE, R_lin)
    integ.integrate_batch(dts, W, A)
    cov = integ.result().cov
    ref = _lyapunov_rk4(model, dts, W, A, bg, ba, R_lin)
    scale = np.sqrt(np.outer(np.diag(ref), np.diag(ref)))
    assert np.max(np.abs(cov - ref) / scale) < 1e-8
