"""Closed-form integrals of a constant angular velocity, shared by every preintegration model.

For a constant rate ``w`` [rad/s] held over ``dt`` [s] (CPI eq. 62-63, written in the frame at the
*start* of the interval, i.e. ``A_tau = R_{k,tau} Gamma2``, ``B_tau = R_{k,tau} Gamma1``)::

    Exp(w dt)              = I + e1 [w] + e2 [w]^2
    Gamma1 = int_0^dt Exp(w s) ds           = dt I + e2 [w] + e3 [w]^2   (= dt Jl(w dt))
    Gamma2 = int_0^dt int_0^s Exp(w u) du ds = dt^2/2 I + e3 [w] + e4 [w]^2

with ``e_n = dt^n h_n(theta)``, ``theta = |w| dt`` and ``h_0 = cos``, ``h_1 = sin(t)/t``,
``h_2 = (1-cos t)/t^2``, ``h_3 = (t - sin t)/t^3``, ``h_4 = (t^2/2 - 1 + cos t)/t^4``.
The derivatives of ``e_n`` with respect to the rate vector, needed for the gyro-bias Jacobians
(CPI eq. 74, ``d(A a)/d b_g``), are ``d e_n / d w = f_n w^T`` with
``f_n = (1/|w|) d e_n/d|w| = dt^(n+2) (h_{n-1} - n h_n) / theta^2``.

Below ``theta = 1`` every coefficient comes from its alternating Taylor series
``h_n = sum_k (-1)^k theta^(2k) / (n+2k)!`` (14 terms: truncation < 1e-30), which avoids the
catastrophic cancellation of the closed forms at small angles; above it the closed forms are
accurate to ~1e-13 relative.

Everything here is a numba ``njit`` kernel working on 3-vectors and 3x3 arrays, because it runs
once (or a few times) per IMU sample. ``vinkit.geometry`` holds the NumPy reference versions of
``skew``/``Exp``/``Jr``; the tests check these kernels against them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SERIES_BELOW = 1.0
_SERIES_TERMS = 14


@njit(cache=True)
def rate_coefficients(wn: float, dt: float) -> np.ndarray:
    """Coefficients ``[e1, e2, e3, e4, f2, f3, f4]`` for rate norm ``wn`` [rad/s] over ``dt`` [s]."""
    th = wn * dt
    t2 = th * th
    h = np.zeros(5)
    d = np.zeros(5)  # d[n] = h_n'(theta) / theta
    if th < _SERIES_BELOW:
        for n in range(5):
            fact = math.gamma(n + 1.0)  # (n + 2k)!
            prev = 1.0  # t2^(k-1)
            sign = 1.0
            h[n] = 1.0 / fact
            for k in range(1, _SERIES_TERMS):
                fact *= (n + 2 * k - 1) * (n + 2 * k)
                sign = -sign
                d[n] += sign * 2.0 * k * prev / fact
                prev *= t2
                h[n] += sign * prev / fact
    else:
        s = math.sin(th)
        c = math.cos(th)
        h[0] = c
        h[1] = s / th
        h[2] = (1.0 - c) / t2
        h[3] = (th - s) / (t2 * th)
        h[4] = (0.5 * t2 - 1.0 + c) / (t2 * t2)
        for n in range(1, 5):
            d[n] = (h[n - 1] - n * h[n]) / t2
    out = np.empty(7)
    out[0] = dt * h[1]
    out[1] = dt * dt * h[2]
    out[2] = dt**3 * h[3]
    out[3] = dt**4 * h[4]
    out[4] = dt**4 * d[2]
    out[5] = dt**5 * d[3]
    out[6] = dt**6 * d[4]
    return out


@njit(cache=True)
def skew3(v: np.ndarray) -> np.ndarray:
    """``[v]_x`` (numba twin of :func:`vinkit.geometry.skew`)."""
    S = np.zeros((3, 3))
    S[0, 1] = -v[2]
    S[0, 2] = v[1]
    S[1, 0] = v[2]
    S[1, 2] = -v[0]
    S[2, 0] = -v[1]
    S[2, 1] = v[0]
    return S


@njit(cache=True)
def series_matrix(c0: float, c1: float, c2: float, K: np.ndarray, K2: np.ndarray) -> np.ndarray:
    """``c0 I + c1 K + c2 K^2`` for ``K = [w]_x``, ``K2 = K @ K``."""
    M = c1 * K + c2 * K2
    for i in range(3):
        M[i, i] += c0
    return M


@njit(cache=True)
def d_series_vec(
    cA: float, cB: float, fA: float, fB: float, w: np.ndarray, a: np.ndarray
) -> np.ndarray:
    """Jacobian wrt ``w`` of ``(cA(|w|) [w] + cB(|w|) [w]^2) a`` (3x3); ``f = (1/|w|) dc/d|w|``.

    Uses ``d([w] a)/dw = -[a]`` and ``d([w]^2 a)/dw = (w.a) I + w a^T - 2 a w^T``.
    """
    Ka = np.cross(w, a)
    K2a = w * np.dot(w, a) - a * np.dot(w, w)
    D = np.outer(Ka, w) * fA + np.outer(K2a, w) * fB - cA * skew3(a)
    wa = np.dot(w, a)
    D2 = np.outer(w, a) - 2.0 * np.outer(a, w)
    for i in range(3):
        D2[i, i] += wa
    return D + cB * D2


@njit(cache=True)
def interval_integrals(w: np.ndarray, dt: float):
    """``(Exp(w dt), Gamma1, Gamma2, coefficients)`` for rate ``w`` held over ``dt``."""
    c = rate_coefficients(math.sqrt(np.dot(w, w)), dt)
    K = skew3(w)
    K2 = K @ K
    dR = series_matrix(1.0, c[0], c[1], K, K2)
    G1 = series_matrix(dt, c[1], c[2], K, K2)
    G2 = series_matrix(0.5 * dt * dt, c[2], c[3], K, K2)
    return dR, G1, G2, c
