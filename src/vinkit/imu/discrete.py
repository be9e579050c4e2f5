"""Discrete on-manifold preintegration of Forster et al. (TRO 2017), the baseline of CPI Sec. 4.2.

The scheme of ``gtsam.PreintegratedImuMeasurementsManifold`` (piecewise constant *global*
acceleration, CPI Sec. 4.2): with ``w = w_m - b_g*``, ``a = a_m - b_a*`` held for ``dt``::

    alpha += beta dt + R a dt^2/2,   beta += R a dt,   R <- R Exp(w dt)

Its exact linearization in vinkit's error state ``[dtheta, b~_g, dbeta, b~_a, dalpha]``
(right perturbation of ``R``, additive ``beta``/``alpha`` in frame k)::

    Phi_tt = Exp(-w dt)   Phi_tg = -Jr(w dt) dt
    Phi_bt = -R [a]_x dt  Phi_ba = -R dt
    Phi_at = -R [a]_x dt^2/2   Phi_aa = -R dt^2/2   Phi_ab = dt I

and discrete white noise ``sigma/sqrt(dt)`` entering through the same ``omega``/``acc`` Jacobians
as in GTSAM (``Q_tt = sigma_g^2 dt Jr Jr^T``, ``Q_bb = sigma_a^2 dt``, ``Q_ab = sigma_a^2 dt^2/2``,
``Q_aa = sigma_a^2 dt^3/4``) plus the bias random walks ``sigma_b^2 dt`` on the bias blocks.
The bias Jacobians use the Model-1 recursion (eq. 73-75) with these blocks (``Phi_bg = 0``).
"""

from __future__ import annotations

import math

from numba import njit

from vinkit.imu.closed_form import (
    E1,
    E2,
    E3,
    cross_cols_into,
    mm_into,
    mmt_into,
    rate_coefficients,
    series_into,
)
from vinkit.imu.layout import (
    AL,
    AV,
    BA,
    BE,
    BG,
    DR,
    F_AA,
    F_AG,
    F_AT,
    F_BA,
    F_BG,
    F_BT,
    F_TG,
    F_TT,
    QB,
    R1,
    RG1,
    RG2,
    RK,
    TH,
    WV,
    blk,
)
from vinkit.imu.model1 import add_eye, zero_upper_q


@njit(cache=True, fastmath=True)
def fill_discrete(M, V, c, dt, sig2) -> None:
    """Transition blocks and noise of one Forster interval; ``RG1 = R dt``, ``RG2 = R dt^2/2``.

    ``Phi_bg``/``Phi_ag`` are zeroed so that the shared bias-Jacobian update applies.
    """
    wn = math.sqrt(V[WV, 0] ** 2 + V[WV, 1] ** 2 + V[WV, 2] ** 2)
    rate_coefficients(wn, dt, c)
    series_into(1.0, c[E1], c[E2], V, WV, M, DR)
    mm_into(M, RK, DR, R1, 1.0)
    h = 0.5 * dt * dt
    series_into(-dt, c[E2], -c[E3], V, WV, M, F_TG)  # -dt Jr(w dt) = -Gamma1(-w)
    for i in range(3):
        for j in range(3):
            M[F_TT, i, j] = M[DR, j, i]
            M[RG1, i, j] = dt * M[RK, i, j]
            M[RG2, i, j] = h * M[RK, i, j]
            M[F_BA, i, j] = -dt * M[RK, i, j]
            M[F_AA, i, j] = -h * M[RK, i, j]
            M[F_BG, i, j] = 0.0
            M[F_AG, i, j] = 0.0
    cross_cols_into(M, RK, V, AV, F_BT, -dt)
    cross_cols_into(M, RK, V, AV, F_AT, -h)
    zero_upper_q(M)
    # sigma_g^2/dt (dt Jr)(dt Jr)^T with Phi_tg = -dt Jr.
    mmt_into(M, F_TG, F_TG, blk(QB, TH, TH), sig2[0] / dt)
    add_eye(M, blk(QB, BE, BE), sig2[1] * dt)
    add_eye(M, blk(QB, BE, AL), sig2[1] * h)
    add_eye(M, blk(QB, AL, AL), sig2[1] * h * h / dt)
    add_eye(M, blk(QB, BG, BG), sig2[2] * dt)
    add_eye(M, blk(QB, BA, BA), sig2[3] * dt)


@njit(cache=True, fastmath=True)
def update_mean_discrete(M, V, alpha, beta, dt) -> None:
    """Forster's update (uses ``R1`` from :func:`fill_discrete`)."""
    h = 0.5 * dt * dt
    for i in range(3):
        Ra = M[RK, i, 0] * V[AV, 0] + M[RK, i, 1] * V[AV, 1] + M[RK, i, 2] * V[AV, 2]
        alpha[i] += beta[i] * dt + h * Ra
        beta[i] += dt * Ra
    for i in range(3):
        for j in range(3):
            M[RK, i, j] = M[R1, i, j]
