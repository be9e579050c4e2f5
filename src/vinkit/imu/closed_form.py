"""Closed-form integrals of a constant angular velocity, shared by every preintegration model.

For a constant rate ``w`` [rad/s] held over ``v`` [s] (CPI eq. 62-63, written in the frame at the
*start* of the interval, i.e. ``A_tau = R_{k,tau} Gamma2``, ``B_tau = R_{k,tau} Gamma1``)::

    Exp(w v)                                   = I + e1 [w] + e2 [w]^2
    Gamma1 = int_0^v Exp(w s) ds               = v I + e2 [w] + e3 [w]^2      (= v Jl(w v))
    Gamma2 = int_0^v Gamma1(s) ds              = v^2/2 I + e3 [w] + e4 [w]^2
    Gamma3 = int_0^v Gamma2(s) ds              = v^3/6 I + e4 [w] + e5 [w]^2

with ``e_n = v^n h_n(theta)``, ``theta = |w| v`` and ``h_0 = cos``, ``h_1 = sin(t)/t``,
``h_2 = (1-cos t)/t^2``, ``h_3 = (t - sin t)/t^3``, ``h_4 = (t^2/2 - 1 + cos t)/t^4``,
``h_5 = (t^3/6 - t + sin t)/t^5``. ``Gamma_n(-w)`` flips the sign of the ``[w]`` term. The
derivatives of ``e_n`` with respect to the rate vector, needed for the gyro-bias Jacobians (CPI eq.
74, ``d(A a)/d b_g``), are ``d e_n / d w = f_n w^T`` with
``f_n = (1/|w|) d e_n/d|w| = v^(n+2) (h_{n-1} - n h_n) / theta^2``.

Below ``theta = 1`` every coefficient comes from its alternating Taylor series
``h_n = sum_k (-1)^k theta^(2k) / (n+2k)!`` (Horner, 7 terms below 0.1 and 14 up to 1: truncation < 1e-24), which avoids
the cancellation of the closed forms at small angles; above it the closed forms are accurate to
~1e-13 relative.

These are numba kernels on preallocated 3-vectors and 3x3 arrays (``out`` arguments), because
they run once or a few times per IMU sample; ``vinkit.geometry`` holds the NumPy reference
``skew``/``Exp``/``Jr``, and the tests check these kernels against it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SERIES_BELOW = 1.0
_TERMS = 14
#: For theta < 0.1 seven terms suffice (truncation theta^14 / 14! < 1e-24 relative).
_FEW_BELOW = 0.01
_FEW_TERMS = 7


def _tables() -> tuple[np.ndarray, np.ndarray]:
    """Series coefficients of ``h_n`` and of ``d_n = h_n'(t)/t`` in powers of ``t^2``."""
    H = np.zeros((6, _TERMS))
    D = np.zeros((6, _TERMS))
    for n in range(6):
        for k in range(_TERMS):
            H[n, k] = (-1.0) ** k / math.factorial(n + 2 * k)
            D[n, k] = (-1.0) ** (k + 1) * 2.0 * (k + 1) / math.factorial(n + 2 * k + 2)
    return H, D


_H, _D = _tables()

#: Layout of the coefficient vector filled by :func:`rate_coefficients`.
E1, E2, E3, E4, E5, F2, F3, F4 = range(8)


@njit(cache=True, inline="always")
def _horner(table: np.ndarray, n: int, t2: float, m: int) -> float:
    s = table[n, m - 1]
    for k in range(m - 2, -1, -1):
        s = s * t2 + table[n, k]
    return s


@njit(cache=True)
def rate_coefficients(wn: float, v: float, out: np.ndarray) -> None:
    """Fill ``out[:8] = [e1, e2, e3, e4, e5, f2, f3, f4]`` for rate norm ``wn`` [rad/s] over ``v`` [s]."""
    th = wn * v
    t2 = th * th
    if th < _SERIES_BELOW:
        m = _FEW_TERMS if t2 < _FEW_BELOW else _TERMS
        h1, h2, h3 = _horner(_H, 1, t2, m), _horner(_H, 2, t2, m), _horner(_H, 3, t2, m)
        h4, h5 = _horner(_H, 4, t2, m), _horner(_H, 5, t2, m)
        d2, d3, d4 = _horner(_D, 2, t2, m), _horner(_D, 3, t2, m), _horner(_D, 4, t2, m)
    else:
        s = math.sin(th)
        c = math.cos(th)
        h1 = s / th
        h2 = (1.0 - c) / t2
        h3 = (th - s) / (t2 * th)
        h4 = (0.5 * t2 - 1.0 + c) / (t2 * t2)
        h5 = (t2 * th / 6.0 - th + s) / (t2 * t2 * th)
        d2 = (h1 - 2.0 * h2) / t2
        d3 = (h2 - 3.0 * h3) / t2
        d4 = (h3 - 4.0 * h4) / t2
    v2 = v * v
    out[E1] = v * h1
    out[E2] = v2 * h2
    out[E3] = v2 * v * h3
    out[E4] = v2 * v2 * h4
    out[E5] = v2 * v2 * v * h5
    out[F2] = v2 * v2 * d2
    out[F3] = v2 * v2 * v * d3
    out[F4] = v2 * v2 * v2 * d4


@njit(cache=True)
def skew_into(v: np.ndarray, out: np.ndarray) -> None:
    """``out = [v]_x`` (numba twin of :func:`vinkit.geometry.skew`)."""
    out[0, 0] = 0.0
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 1] = 0.0
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    out[2, 2] = 0.0


@njit(cache=True)
def series_into(c0: float, c1: float, c2: float, w: np.ndarray, out: np.ndarray) -> None:
    """``out = c0 I + c1 [w]_x + c2 [w]_x^2`` (uses ``[w]^2 = w w^T - |w|^2 I``)."""
    ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    for i in range(3):
        for j in range(3):
            out[i, j] = c2 * w[i] * w[j]
        out[i, i] += c0 - c2 * ww
    out[0, 1] -= c1 * w[2]
    out[0, 2] += c1 * w[1]
    out[1, 0] += c1 * w[2]
    out[1, 2] -= c1 * w[0]
    out[2, 0] -= c1 * w[1]
    out[2, 1] += c1 * w[0]


@njit(cache=True)
def series_vec_into(c0: float, c1: float, c2: float, w: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
    """``out = (c0 I + c1 [w]_x + c2 [w]_x^2) a`` without forming the matrix."""
    wa = w[0] * a[0] + w[1] * a[1] + w[2] * a[2]
    ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    cx = w[1] * a[2] - w[2] * a[1]
    cy = w[2] * a[0] - w[0] * a[2]
    cz = w[0] * a[1] - w[1] * a[0]
    out[0] = c0 * a[0] + c1 * cx + c2 * (w[0] * wa - a[0] * ww)
    out[1] = c0 * a[1] + c1 * cy + c2 * (w[1] * wa - a[1] * ww)
    out[2] = c0 * a[2] + c1 * cz + c2 * (w[2] * wa - a[2] * ww)


@njit(cache=True)
def d_series_vec_into(
    cA: float, cB: float, fA: float, fB: float, w: np.ndarray, a: np.ndarray, out: np.ndarray
) -> None:
    """``out = d/dw [(cA(|w|) [w] + cB(|w|) [w]^2) a]`` (3x3), ``f = (1/|w|) dc/d|w|``.

    Uses ``d([w] a)/dw = -[a]`` and ``d([w]^2 a)/dw = (w.a) I + w a^T - 2 a w^T``.
    """
    wa = w[0] * a[0] + w[1] * a[1] + w[2] * a[2]
    ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    Ka0 = w[1] * a[2] - w[2] * a[1]
    Ka1 = w[2] * a[0] - w[0] * a[2]
    Ka2 = w[0] * a[1] - w[1] * a[0]
    for i in range(3):
        Ka = Ka0 if i == 0 else (Ka1 if i == 1 else Ka2)
        K2a = w[i] * wa - a[i] * ww
        for j in range(3):
            out[i, j] = (fA * Ka + fB * K2a) * w[j] + cB * (w[i] * a[j] - 2.0 * a[i] * w[j])
        out[i, i] += cB * wa
    out[0, 1] += cA * a[2]
    out[0, 2] -= cA * a[1]
    out[1, 0] -= cA * a[2]
    out[1, 2] += cA * a[0]
    out[2, 0] += cA * a[1]
    out[2, 1] -= cA * a[0]


@njit(cache=True)
def mm_into(A: np.ndarray, B: np.ndarray, out: np.ndarray, scale: float) -> None:
    """``out = scale A @ B`` for 3x3 arrays (``out`` must not alias ``A`` or ``B``)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = scale * (A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j])


@njit(cache=True)
def mv_into(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """``out = A @ x`` for a 3x3 ``A``."""
    for i in range(3):
        out[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]


@njit(cache=True)
def cross_cols_into(R: np.ndarray, v: np.ndarray, out: np.ndarray, scale: float) -> None:
    """``out = scale R @ [v]_x`` for a 3x3 ``R`` (18 products instead of a 3x3 matmul)."""
    for i in range(3):
        out[i, 0] = scale * (R[i, 1] * v[2] - R[i, 2] * v[1])
        out[i, 1] = scale * (R[i, 2] * v[0] - R[i, 0] * v[2])
        out[i, 2] = scale * (R[i, 0] * v[1] - R[i, 1] * v[0])
