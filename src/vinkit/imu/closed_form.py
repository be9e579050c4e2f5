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

These are numba kernels that run once or a few times per IMU sample. They work on slots of two
preallocated stacks, ``M`` (n, 3, 3) and ``V`` (m, 3), addressed by index: in numba every array
view costs an atomic reference count (~40 ns, more than a 3x3 product), so the hot loop creates
none. ``vinkit.geometry`` holds the NumPy reference ``skew``/``Exp``/``Jr``; the tests check
these kernels against it.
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


@njit(cache=True, fastmath=True)
def _horner(table: np.ndarray, n: int, t2: float, m: int) -> float:
    s = table[n, m - 1]
    for k in range(m - 2, -1, -1):
        s = s * t2 + table[n, k]
    return s


@njit(cache=True, fastmath=True)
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


@njit(cache=True, fastmath=True)
def gamma_coefficients(wn: float, v: float) -> tuple[float, float, float]:
    """``(e2, e3, e4)`` alone (the coefficients of ``Gamma1``/``Gamma2``), as in :func:`rate_coefficients`."""
    th = wn * v
    t2 = th * th
    if th < _SERIES_BELOW:
        m = _FEW_TERMS if t2 < _FEW_BELOW else _TERMS
        h2, h3, h4 = _horner(_H, 2, t2, m), _horner(_H, 3, t2, m), _horner(_H, 4, t2, m)
    else:
        s = math.sin(th)
        c = math.cos(th)
        h2 = (1.0 - c) / t2
        h3 = (th - s) / (t2 * th)
        h4 = (0.5 * t2 - 1.0 + c) / (t2 * t2)
    v2 = v * v
    return v2 * h2, v2 * v * h3, v2 * v2 * h4


@njit(cache=True, fastmath=True)
def series_into(c0: float, c1: float, c2: float, V: np.ndarray, iw: int, M: np.ndarray, o: int) -> None:
    """``M[o] = c0 I + c1 [w]_x + c2 [w]_x^2`` with ``w = V[iw]`` (``[w]^2 = w w^T - |w|^2 I``)."""
    w0, w1, w2 = V[iw, 0], V[iw, 1], V[iw, 2]
    ww = w0 * w0 + w1 * w1 + w2 * w2
    for i in range(3):
        for j in range(3):
            M[o, i, j] = c2 * V[iw, i] * V[iw, j]
        M[o, i, i] += c0 - c2 * ww
    M[o, 0, 1] -= c1 * w2
    M[o, 0, 2] += c1 * w1
    M[o, 1, 0] += c1 * w2
    M[o, 1, 2] -= c1 * w0
    M[o, 2, 0] -= c1 * w1
    M[o, 2, 1] += c1 * w0


@njit(cache=True, fastmath=True)
def series_vec_into(c0: float, c1: float, c2: float, V: np.ndarray, iw: int, ia: int, io: int) -> None:
    """``V[io] = (c0 I + c1 [w]_x + c2 [w]_x^2) a`` for ``w = V[iw]``, ``a = V[ia]``."""
    w0, w1, w2 = V[iw, 0], V[iw, 1], V[iw, 2]
    a0, a1, a2 = V[ia, 0], V[ia, 1], V[ia, 2]
    wa = w0 * a0 + w1 * a1 + w2 * a2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    V[io, 0] = c0 * a0 + c1 * (w1 * a2 - w2 * a1) + c2 * (w0 * wa - a0 * ww)
    V[io, 1] = c0 * a1 + c1 * (w2 * a0 - w0 * a2) + c2 * (w1 * wa - a1 * ww)
    V[io, 2] = c0 * a2 + c1 * (w0 * a1 - w1 * a0) + c2 * (w2 * wa - a2 * ww)


@njit(cache=True, fastmath=True)
def d_series_vec_into(
    cA: float, cB: float, fA: float, fB: float, V: np.ndarray, iw: int, ia: int, M: np.ndarray, o: int
) -> None:
    """``M[o] = d/dw [(cA(|w|) [w] + cB(|w|) [w]^2) a]`` (3x3), ``f = (1/|w|) dc/d|w|``.

    Uses ``d([w] a)/dw = -[a]`` and ``d([w]^2 a)/dw = (w.a) I + w a^T - 2 a w^T``.
    """
    w0, w1, w2 = V[iw, 0], V[iw, 1], V[iw, 2]
    a0, a1, a2 = V[ia, 0], V[ia, 1], V[ia, 2]
    wa = w0 * a0 + w1 * a1 + w2 * a2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    Ka = (w1 * a2 - w2 * a1, w2 * a0 - w0 * a2, w0 * a1 - w1 * a0)
    for i in range(3):
        K2a = V[iw, i] * wa - V[ia, i] * ww
        g = fA * Ka[i] + fB * K2a
        for j in range(3):
            M[o, i, j] = g * V[iw, j] + cB * (V[iw, i] * V[ia, j] - 2.0 * V[ia, i] * V[iw, j])
        M[o, i, i] += cB * wa
    M[o, 0, 1] += cA * a2
    M[o, 0, 2] -= cA * a1
    M[o, 1, 0] -= cA * a2
    M[o, 1, 2] += cA * a0
    M[o, 2, 0] += cA * a1
    M[o, 2, 1] -= cA * a0


@njit(cache=True, fastmath=True)
def _product(M: np.ndarray, ia: int, ib: int, o: int, scale: float, transpose_b: bool) -> None:
    """``M[o] = scale M[ia] @ op(M[ib])``, ``op`` the identity or the transpose.

    ``M[ib]`` and each row of ``M[ia]`` are read into locals first: the stores into ``M[o]`` may
    alias them as far as LLVM knows, which would otherwise reload every operand after each store.
    """
    if transpose_b:
        b00, b01, b02 = M[ib, 0, 0], M[ib, 1, 0], M[ib, 2, 0]
        b10, b11, b12 = M[ib, 0, 1], M[ib, 1, 1], M[ib, 2, 1]
        b20, b21, b22 = M[ib, 0, 2], M[ib, 1, 2], M[ib, 2, 2]
    else:
        b00, b01, b02 = M[ib, 0, 0], M[ib, 0, 1], M[ib, 0, 2]
        b10, b11, b12 = M[ib, 1, 0], M[ib, 1, 1], M[ib, 1, 2]
        b20, b21, b22 = M[ib, 2, 0], M[ib, 2, 1], M[ib, 2, 2]
    for i in range(3):
        a0, a1, a2 = M[ia, i, 0], M[ia, i, 1], M[ia, i, 2]
        M[o, i, 0] = scale * (a0 * b00 + a1 * b10 + a2 * b20)
        M[o, i, 1] = scale * (a0 * b01 + a1 * b11 + a2 * b21)
        M[o, i, 2] = scale * (a0 * b02 + a1 * b12 + a2 * b22)


@njit(cache=True, fastmath=True)
def mm_into(M: np.ndarray, ia: int, ib: int, o: int, scale: float) -> None:
    """``M[o] = scale M[ia] @ M[ib]`` (``o`` must differ from ``ia`` and ``ib``)."""
    _product(M, ia, ib, o, scale, False)


@njit(cache=True, fastmath=True)
def mmt_into(M: np.ndarray, ia: int, ib: int, o: int, scale: float) -> None:
    """``M[o] = scale M[ia] @ M[ib]^T`` (``o`` must differ from ``ia`` and ``ib``)."""
    _product(M, ia, ib, o, scale, True)


@njit(cache=True, fastmath=True)
def cross_cols_into(M: np.ndarray, ir: int, V: np.ndarray, iv: int, o: int, scale: float) -> None:
    """``M[o] = scale M[ir] @ [V[iv]]_x`` (18 products instead of a 3x3 matmul)."""
    v0, v1, v2 = V[iv, 0], V[iv, 1], V[iv, 2]
    for i in range(3):
        r0, r1, r2 = M[ir, i, 0], M[ir, i, 1], M[ir, i, 2]
        M[o, i, 0] = scale * (r1 * v2 - r2 * v1)
        M[o, i, 1] = scale * (r2 * v0 - r0 * v2)
        M[o, i, 2] = scale * (r0 * v1 - r1 * v0)
