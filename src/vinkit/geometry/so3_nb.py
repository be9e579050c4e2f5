"""SO(3) maps for numba kernels: the same formulas and series thresholds as :mod:`.so3`.

Scalar loops on 3x3 arrays, because numba's ``@`` on small matrices allocates and calls BLAS
(several times slower than these loops for 3x3). Tests compare every function with :mod:`.so3`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vinkit.geometry.so3 import _SMALL_ANGLE

__all__ = ["Exp_nb", "Jr_inv_nb", "Jr_nb", "Log_nb", "mm", "mtm", "skew_nb"]


@njit(cache=True)
def skew_nb(v):
    """``[v]_x`` (3x3)."""
    out = np.zeros((3, 3))
    out[0, 1], out[0, 2], out[1, 2] = -v[2], v[1], -v[0]
    out[1, 0], out[2, 0], out[2, 1] = v[2], -v[1], v[0]
    return out


@njit(cache=True)
def mm(A, B):
    """``A @ B`` for ``A`` (n, 3) and ``B`` (3, m)."""
    n, m = A.shape[0], B.shape[1]
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return out


@njit(cache=True)
def mtm(A, B):
    """``A^T @ B`` for 3x3 ``A`` and ``B`` (3, m)."""
    m = B.shape[1]
    out = np.empty((3, m))
    for i in range(3):
        for j in range(m):
            out[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]
    return out


@njit(cache=True)
def _poly(K, a, b):
    """``I + a K + b K^2``."""
    K2 = mm(K, K)
    out = a * K + b * K2
    for i in range(3):
        out[i, i] += 1.0
    return out


@njit(cache=True)
def Exp_nb(phi):
    """Rotation matrix of the rotation vector ``phi`` [rad] (Rodrigues, :func:`.so3.Exp`)."""
    theta2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    if theta2 < _SMALL_ANGLE * _SMALL_ANGLE:
        a, b = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0
    else:
        theta = math.sqrt(theta2)
        a, b = math.sin(theta) / theta, (1.0 - math.cos(theta)) / theta2
    return _poly(skew_nb(phi), a, b)


@njit(cache=True)
def Log_nb(R):
    """Rotation vector of ``R`` with ``|phi| <= pi`` (:func:`.so3.Log`, symmetric part near pi)."""
    cos_t = min(1.0, max(-1.0, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)))
    w = np.array([0.5 * (R[2, 1] - R[1, 2]), 0.5 * (R[0, 2] - R[2, 0]), 0.5 * (R[1, 0] - R[0, 1])])
    sin_t = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    theta = math.atan2(sin_t, cos_t)
    if cos_t > 0.0:
        if theta < _SMALL_ANGLE:
            return w * (1.0 + theta * theta / 6.0)
        return w * (theta / sin_t)
    B = 0.5 * (R + R.T)
    for i in range(3):
        B[i, i] -= cos_t
    k = 0
    for i in range(1, 3):
        if B[i, i] > B[k, k]:
            k = i
    axis = B[:, k] / math.sqrt(max(B[k, k], 1e-300))
    axis = axis / math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    if axis[0] * w[0] + axis[1] * w[1] + axis[2] * w[2] < 0.0:
        axis = -axis
    return theta * axis


@njit(cache=True)
def Jr_nb(phi):
    """Right Jacobian of SO(3) (:func:`.so3.Jr`, CPI eq. 76)."""
    theta2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    if theta2 < _SMALL_ANGLE * _SMALL_ANGLE:
        b, c = 0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0
    else:
        theta = math.sqrt(theta2)
        b, c = (1.0 - math.cos(theta)) / theta2, (theta - math.sin(theta)) / (theta2 * theta)
    return _poly(skew_nb(phi), -b, c)


@njit(cache=True)
def Jr_inv_nb(phi):
    """Inverse right Jacobian in closed form (:func:`.so3.Jr_inv`)."""
    theta2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    if theta2 < _SMALL_ANGLE * _SMALL_ANGLE:
        c = 1.0 / 12.0 + theta2 / 720.0
    else:
        theta = math.sqrt(theta2)
        c = 1.0 / theta2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    return _poly(skew_nb(phi), 0.5, c)
