"""The IMU factor as a compiled kernel: :func:`vinkit.imu.imu_residual` on packed arrays (App. B).

:func:`pack` flattens a :class:`~vinkit.imu.PreintegratedImu` and the square root of its
information into one float vector (layout :data:`PACKED_SIZE`), so that an estimator can keep its
IMU factors in one ``(N, PACKED_SIZE)`` array and evaluate all of them in one call. The kernel
:func:`imu_factor_kernel` returns the whitened residual ``W r`` (15,) and, only when asked (as
GTSAM's optional Jacobians), the whitened Jacobian ``W J`` (15, 30) with columns
``[dth_k, p_k, v_k, bg_k, ba_k, dth_k1, p_k1, v_k1, bg_k1, ba_k1]`` and rows in the order of
:mod:`vinkit.imu.factor` ``[r_theta, r_bg, r_beta, r_ba, r_alpha]``; ``W`` is upper triangular with
``W^T W = cov^-1``, so ``0.5 |W r|^2`` is the factor's negative log-likelihood.

Equations (the same as :func:`vinkit.imu.imu_residual`, CPI eq. 72, 103, 129–161)::

    dR_c = dR Exp(-J_q dbg),  E = dR_c^T R_k^T R_k1,  r_theta = Log(E)
    cpi1/discrete: r_beta = R_k^T (v_k1 - v_k - g dT) - beta_c,
                   r_alpha = R_k^T (p_k1 - p_k - v_k dT - g dT^2/2) - alpha_c
    cpi2:          r_beta = R_k^T (v_k1 - v_k) - beta_c - O_beta dth_k,
                   r_alpha = R_k^T (p_k1 - p_k - v_k dT) - alpha_c - O_alpha dth_k
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.geometry.so3_nb import Exp_nb, Jr_inv_nb, Jr_nb, Log_nb, mm, mtm, skew_nb
from vinkit.imu.preintegrator import PreintegratedImu

__all__ = ["PACKED_SIZE", "imu_factor_kernel", "pack"]

# Offsets of the packed layout (3x3 blocks row-major).
_DR, _AL, _BE, _JQ, _JAL, _JBE, _HAL, _HBE, _OAL, _OBE = 0, 9, 12, 15, 24, 33, 42, 51, 60, 69
_BG, _BA, _RLIN, _DT, _CPI2, _GRAV, _W = 78, 81, 84, 93, 94, 95, 96
PACKED_SIZE = _W + 225


def pack(pim: PreintegratedImu, gravity: float | None = None) -> np.ndarray:
    """``pim`` and the upper-triangular square-root information of ``pim.cov`` as one vector.

    ``gravity`` [m/s^2] overrides ``pim.gravity`` (the magnitude in ``g_W = [0, 0, -g]``).
    """
    out = np.zeros(PACKED_SIZE)
    z = np.zeros((3, 3))
    for off, M in ((_DR, pim.dR), (_JQ, pim.J_q), (_JAL, pim.J_alpha), (_JBE, pim.J_beta),
                   (_HAL, pim.H_alpha), (_HBE, pim.H_beta), (_OAL, pim.O_alpha if pim.O_alpha is not None else z),
                   (_OBE, pim.O_beta if pim.O_beta is not None else z), (_RLIN, pim.R_lin)):
        out[off:off + 9] = np.asarray(M).ravel()
    out[_AL:_AL + 3], out[_BE:_BE + 3] = pim.alpha, pim.beta
    out[_BG:_BG + 3], out[_BA:_BA + 3] = pim.bg_lin, pim.ba_lin
    out[_DT] = pim.dt
    out[_CPI2] = 1.0 if pim.model == "cpi2" else 0.0
    out[_GRAV] = pim.gravity if gravity is None else gravity
    # W^T W = cov^-1 with W = L^T, L the Cholesky factor of the information.
    info = np.linalg.inv(0.5 * (pim.cov + pim.cov.T))
    out[_W:] = np.linalg.cholesky(0.5 * (info + info.T)).T.ravel()
    return out


@njit(cache=True)
def _m3(pk, off):
    return pk[off:off + 9].copy().reshape(3, 3)


@njit(cache=True)
def _mv(A, x):
    return np.array([A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2] for i in range(3)])


@njit(cache=True)
def _put(J, row, col, M, sign):
    for i in range(3):
        for j in range(3):
            J[row + i, col + j] += sign * M[i, j]


@njit(cache=True)
def imu_factor_kernel(pk, R0, p0, v0, b0, R1, p1, v1, b1, jac):
    """Whitened residual (15,) and, if ``jac``, whitened Jacobian (15, 30) of one IMU factor.

    ``pk``: :func:`pack` output; states ``R`` (3x3 ``R_WB``), ``p``, ``v`` (3,) in W and
    ``b = [b_g, b_a]`` (6,) at ``t_k`` (``0``) and ``t_k+1`` (``1``). See the module docstring.
    """
    dT = pk[_DT]
    g = pk[_GRAV]
    cpi2 = pk[_CPI2] > 0.5
    dbg = b0[:3] - pk[_BG:_BG + 3]
    dba = b0[3:] - pk[_BA:_BA + 3]
    Jq = _m3(pk, _JQ)
    Jal, Jbe, Hal, Hbe = _m3(pk, _JAL), _m3(pk, _JBE), _m3(pk, _HAL), _m3(pk, _HBE)
    phi_b = -_mv(Jq, dbg)
    dR_c = mm(_m3(pk, _DR), Exp_nb(phi_b))
    R_rel = mtm(R0, R1)
    E = mtm(dR_c, R_rel)
    r_theta = Log_nb(E)
    Jri = Jr_inv_nb(r_theta)
    dv = v1 - v0
    dp = p1 - p0 - v0 * dT
    beta_c = pk[_BE:_BE + 3] + _mv(Jbe, dbg) + _mv(Hbe, dba)
    alpha_c = pk[_AL:_AL + 3] + _mv(Jal, dbg) + _mv(Hal, dba)
    if not cpi2:
        dv[2] += g * dT
        dp[2] += 0.5 * g * dT * dT
    vk = _mv(R0.T.copy(), dv)
    pkk = _mv(R0.T.copy(), dp)
    dth_beta = skew_nb(vk)
    dth_alpha = skew_nb(pkk)
    if cpi2:
        Oal, Obe = _m3(pk, _OAL), _m3(pk, _OBE)
        dth = Log_nb(mtm(_m3(pk, _RLIN), R0))
        beta_c += _mv(Obe, dth)
        alpha_c += _mv(Oal, dth)
        D = Jr_inv_nb(dth)
        dth_beta -= mm(Obe, D)
        dth_alpha -= mm(Oal, D)
    r = np.empty(15)
    r[0:3] = r_theta
    r[3:6] = b1[:3] - b0[:3]
    r[6:9] = vk - beta_c
    r[9:12] = b1[3:] - b0[3:]
    r[12:15] = pkk - alpha_c
    W = pk[_W:].copy().reshape(15, 15)
    rw = np.zeros(15)
    for i in range(15):
        for j in range(i, 15):
            rw[i] += W[i, j] * r[j]
    if not jac:
        return rw, np.zeros((0, 0))
    J = np.zeros((15, 30))
    RkT = R0.T.copy()
    eye = np.eye(3)
    # d/d th_k, p_k, v_k, bg_k, ba_k (columns 0..14)
    _put(J, 0, 0, mm(Jri, R_rel.T.copy()), -1.0)
    _put(J, 6, 0, dth_beta, 1.0)
    _put(J, 12, 0, dth_alpha, 1.0)
    _put(J, 12, 3, RkT, -1.0)
    _put(J, 6, 6, RkT, -1.0)
    _put(J, 12, 6, RkT, -dT)
    _put(J, 0, 9, mm(mm(mm(Jri, E.T.copy()), Jr_nb(phi_b)), Jq), 1.0)
    _put(J, 3, 9, eye, -1.0)
    _put(J, 6, 9, Jbe, -1.0)
    _put(J, 12, 9, Jal, -1.0)
    _put(J, 9, 12, eye, -1.0)
    _put(J, 6, 12, Hbe, -1.0)
    _put(J, 12, 12, Hal, -1.0)
    # d/d th_k1, p_k1, v_k1, bg_k1, ba_k1 (columns 15..29)
    _put(J, 0, 15, Jri, 1.0)
    _put(J, 12, 18, RkT, 1.0)
    _put(J, 6, 21, RkT, 1.0)
    _put(J, 3, 24, eye, 1.0)
    _put(J, 9, 27, eye, 1.0)
    Jw = np.zeros((15, 30))
    for i in range(15):
        for j in range(i, 15):
            w = W[i, j]
            if w != 0.0:
                for c in range(30):
                    Jw[i, c] += w * J[j, c]
    return rw, Jw
