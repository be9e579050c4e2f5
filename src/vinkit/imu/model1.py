"""CPI Model 1: piecewise constant measurements (Eckenhoff et al., Sec. 4.2, eq. 58-76).

One IMU interval of length ``dt`` with bias-corrected rate ``w = w_m - b_g*`` and specific force
``a = a_m - b_a*`` held constant. With ``R = R_{k,tau}`` and the integrals of
:mod:`vinkit.imu.closed_form`, the mean is (eq. 61-63)::

    alpha += beta dt + R Gamma2 a,   beta += R Gamma1 a,   R_{k,tau+1} = R Exp(w dt)

Error state (eq. 64) ``r = [dtheta, b~_g, dbeta, b~_a, dalpha]``, right perturbation
``R_{k,u} = R_hat Exp(dtheta)``. Its transition over the interval is exact, in closed form (the
solution of eq. 66-67 for constant ``w``, ``a``)::

    Phi_tt = Exp(-w dt)          Phi_tg = -Gamma1(-w)        (= -dt Jr(w dt))
    Phi_bt = -R [Gamma1 a]_x     Phi_bg = -R d(Gamma1 a)/dw   Phi_ba = -R Gamma1
    Phi_at = -R [Gamma2 a]_x     Phi_ag = -R d(Gamma2 a)/dw   Phi_aa = -R Gamma2   Phi_ab = dt I

and the bias Jacobians follow eq. 73-75 (``J_q <- Exp(-w dt) J_q + dt Jr``, ...).

Discrete noise ``Q_tau`` (eq. 70), with ``R1 = R_{k,tau+1}`` and ``y1(v) = Gamma1(-w, v) a``,
``y2(v) = (v Gamma1(-w, v) - Gamma2(-w, v)) a``:

* accelerometer white noise (exact, ``R_u R_u^T = I``): ``sigma_a^2 [dt, dt^2/2, dt^3/3] I`` on
  ``beta-beta``, ``beta-alpha``, ``alpha-alpha``;
* gyro white noise: ``theta-theta = sigma_g^2 dt I``,
  ``theta-beta = sigma_g^2 [Gamma2(-w) a]_x R1^T``,
  ``theta-alpha = sigma_g^2 [(dt Gamma2(-w) - 2 Gamma3(-w)) a]_x R1^T`` (exact), and the
  ``beta``/``alpha`` blocks ``sigma_g^2 R1 (int [y_i]_x [y_j]_x^T dv) R1^T`` by 3-point
  Gauss-Legendre quadrature (exact up to degree 5 in ``v``, so exact for the leading
  ``v^2 .. v^4`` terms; the error is ``O((|w| dt)^2)`` relative on terms that are themselves
  ``O((sigma_g |a| dt / sigma_a)^2)`` of the accelerometer ones);
* bias random walks: ``g-g = sigma_bg^2 dt I``, ``theta-g = -sigma_bg^2 Gamma2(-w)``,
  ``a-a = sigma_ba^2 dt I``, ``beta-a = -sigma_ba^2 R (dt Gamma1 - Gamma2)``,
  ``alpha-a = -sigma_ba^2 R (dt Gamma2 - 2 Gamma3)`` (exact), and their higher terms at leading
  order in ``|w| dt`` (``theta-theta += sigma_bg^2 int Gamma1(-w,v) Gamma1(-w,v)^T dv`` by the
  same quadrature); with ``X = -[a]_x R^T``,
  ``g-beta = sigma_bg^2 dt^3/6 X``, ``g-alpha = sigma_bg^2 dt^4/24 X``,
  ``theta-beta += -sigma_bg^2 dt^4/8 X``, ``theta-alpha += -sigma_bg^2 dt^5/30 X``,
  ``beta-beta += sigma_ba^2 dt^3/3``, ``beta-alpha += sigma_ba^2 dt^4/8``,
  ``alpha-alpha += sigma_ba^2 dt^5/20``; the gyro random walk's ``O(dt^5)`` terms in the
  ``beta``/``alpha`` blocks are dropped. Against an RK4 solution of the Lyapunov equation the
  window covariance agrees to ~1e-9 (correlation scale) with 10x EuRoC random walks at 200 Hz
  (``tests/imu/test_imu_covariance.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vinkit.imu.closed_form import (
    E1,
    E2,
    E3,
    E4,
    E5,
    F2,
    F3,
    F4,
    cross_cols_into,
    d_series_vec_into,
    gamma_coefficients,
    mm_into,
    rate_coefficients,
    series_into,
    series_vec_into,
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
    G1,
    G1A,
    G2,
    G2A,
    HAL,
    HBE,
    JAL,
    JBE,
    JQ,
    JS1,
    JS2,
    QB,
    R1,
    RG1,
    RG2,
    RK,
    S00,
    S11,
    S12,
    S22,
    TH,
    TMP,
    TMP2,
    U1,
    U2,
    WV,
    Y1,
    Y2,
    blk,
)

_GL_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL_W = np.array([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])


@njit(cache=True, fastmath=True)
def add_eye(M, o, value) -> None:
    """``M[o] += value I``."""
    for i in range(3):
        M[o, i, i] += value


@njit(cache=True, fastmath=True)
def add_transposed(M, src, dst, scale) -> None:
    """``M[dst] += scale M[src]^T``."""
    for i in range(3):
        for j in range(3):
            M[dst, i, j] += scale * M[src, j, i]


@njit(cache=True, fastmath=True)
def zero_slots(M, first, count) -> None:
    """``M[first:first+count] = 0`` without creating a view."""
    for s in range(first, first + count):
        for i in range(3):
            for j in range(3):
                M[s, i, j] = 0.0


@njit(cache=True, fastmath=True)
def zero_upper_q(M) -> None:
    """Zero the upper block triangle of ``Q`` (the only part :func:`propagate` reads)."""
    for i in range(6):
        for j in range(i, 6):
            s = QB + 6 * i + j
            for r in range(3):
                for c in range(3):
                    M[s, r, c] = 0.0


@njit(cache=True, fastmath=True)
def _sandwich_add(M, r, s, dst, scale) -> None:
    """``M[dst] += scale M[r] M[s] M[r]^T`` (uses ``TMP``)."""
    mm_into(M, r, s, TMP, 1.0)
    for i in range(3):
        for j in range(3):
            M[dst, i, j] += scale * (M[TMP, i, 0] * M[r, j, 0] + M[TMP, i, 1] * M[r, j, 1] + M[TMP, i, 2] * M[r, j, 2])


@njit(cache=True, fastmath=True)
def _quadratic_moments(M, V, dt, wn) -> None:
    """Gauss-Legendre integrals over ``v`` in ``[0, dt]``.

    ``M[S11], M[S12], M[S22] = int [y_i]_x [y_j]_x^T dv`` and
    ``M[S00] = int Gamma1(-w, v) Gamma1(-w, v)^T dv``: with ``K = [w]_x`` (``K^T = -K``,
    ``K^4 = -|w|^2 K^2``), ``Gamma1 Gamma1^T = v^2 I + (2 v e3 - e2^2 - e3^2 |w|^2) K^2``, so
    only two scalars are integrated.
    """
    zero_slots(M, S11, 3)
    s0 = s2 = 0.0
    for q in range(3):
        v = 0.5 * dt * (1.0 + _GL_X[q])
        wq = 0.5 * dt * _GL_W[q]
        e2, e3, e4 = gamma_coefficients(wn, v)
        s0 += wq * v * v
        s2 += wq * (2.0 * v * e3 - e2 * e2 - e3 * e3 * wn * wn)
        series_vec_into(v, -e2, e3, V, WV, AV, Y1)
        series_vec_into(0.5 * v * v, -e3, e4, V, WV, AV, Y2)
        for i in range(3):
            V[Y2, i] = v * V[Y1, i] - V[Y2, i]
        d11 = d12 = d22 = 0.0
        for i in range(3):
            d11 += V[Y1, i] * V[Y1, i]
            d12 += V[Y1, i] * V[Y2, i]
            d22 += V[Y2, i] * V[Y2, i]
        for i in range(3):
            for j in range(3):
                M[S11, i, j] -= wq * V[Y1, i] * V[Y1, j]
                M[S12, i, j] -= wq * V[Y2, i] * V[Y1, j]
                M[S22, i, j] -= wq * V[Y2, i] * V[Y2, j]
            M[S11, i, i] += wq * d11
            M[S12, i, i] += wq * d12
            M[S22, i, i] += wq * d22
    series_into(s0, 0.0, s2, V, WV, M, S00)


@njit(cache=True, fastmath=True)
def fill_model1(M, V, c, dt, sig2) -> None:
    """Closed-form transition and discrete noise of one interval (module docstring).

    Reads ``R = M[RK]``, ``w = V[WV]``, ``a = V[AV]``; fills the general ``Phi`` blocks of
    ``Phi`` (the structure of :func:`vinkit.imu.kernel.propagate`), the upper ``Q`` blocks and ``DR, G1, G2, RG1, RG2, R1`` for the mean.
    """
    wn = math.sqrt(V[WV, 0] ** 2 + V[WV, 1] ** 2 + V[WV, 2] ** 2)
    rate_coefficients(wn, dt, c)
    e1, e2, e3, e4, e5 = c[E1], c[E2], c[E3], c[E4], c[E5]
    dt2 = dt * dt
    dt3 = dt2 * dt
    series_into(1.0, e1, e2, V, WV, M, DR)
    series_into(dt, e2, e3, V, WV, M, G1)
    series_into(0.5 * dt2, e3, e4, V, WV, M, G2)
    mm_into(M, RK, G1, RG1, 1.0)
    mm_into(M, RK, G2, RG2, 1.0)
    mm_into(M, RK, DR, R1, 1.0)
    series_vec_into(dt, e2, e3, V, WV, AV, G1A)
    series_vec_into(0.5 * dt2, e3, e4, V, WV, AV, G2A)

    for i in range(3):
        for j in range(3):
            M[F_TT, i, j] = M[DR, j, i]
            M[F_BA, i, j] = -M[RG1, i, j]
            M[F_AA, i, j] = -M[RG2, i, j]
    series_into(-dt, e2, -e3, V, WV, M, F_TG)
    cross_cols_into(M, RK, V, G1A, F_BT, -1.0)
    cross_cols_into(M, RK, V, G2A, F_AT, -1.0)
    d_series_vec_into(e2, e3, c[F2], c[F3], V, WV, AV, M, TMP)
    mm_into(M, RK, TMP, F_BG, -1.0)
    d_series_vec_into(e3, e4, c[F3], c[F4], V, WV, AV, M, TMP)
    mm_into(M, RK, TMP, F_AG, -1.0)

    sg2, sa2, sbg2, sba2 = sig2[0], sig2[1], sig2[2], sig2[3]
    zero_upper_q(M)
    q_tt, q_tg, q_tb, q_ta = blk(QB, TH, TH), blk(QB, TH, BG), blk(QB, TH, BE), blk(QB, TH, AL)
    q_gg, q_gb, q_bb, q_bba = blk(QB, BG, BG), blk(QB, BG, BE), blk(QB, BE, BE), blk(QB, BE, BA)
    q_ba, q_aa_b, q_bal, q_aa = blk(QB, BE, AL), blk(QB, BA, BA), blk(QB, BA, AL), blk(QB, AL, AL)
    # Gyro white noise.
    add_eye(M, q_tt, sg2 * dt)
    series_vec_into(0.5 * dt2, -e3, e4, V, WV, AV, U1)  # Gamma2(-w) a
    series_vec_into(dt3 / 6.0, -e4, e5, V, WV, AV, U2)  # Gamma3(-w) a
    for i in range(3):
        V[U2, i] = dt * V[U1, i] - 2.0 * V[U2, i]
    cross_cols_into(M, R1, V, U1, TMP, -sg2)  # [u]_x R1^T = (-R1 [u]_x)^T
    add_transposed(M, TMP, q_tb, 1.0)
    cross_cols_into(M, R1, V, U2, TMP, -sg2)
    add_transposed(M, TMP, q_ta, 1.0)
    if sg2 > 0.0 or sbg2 > 0.0:
        _quadratic_moments(M, V, dt, wn)
        for i in range(3):
            for j in range(3):
                M[q_tt, i, j] += sbg2 * M[S00, i, j]  # gyro random walk: int Phi_tg Phi_tg^T
        _sandwich_add(M, R1, S11, q_bb, sg2)
        _sandwich_add(M, R1, S12, q_ba, sg2)
        _sandwich_add(M, R1, S22, q_aa, sg2)
    # Accelerometer white noise (and the accel random walk's leading beta-beta term).
    add_eye(M, q_bb, sa2 * dt + sba2 * dt3 / 3.0)
    add_eye(M, q_ba, sa2 * dt2 / 2.0 + sba2 * dt2 * dt2 / 8.0)
    add_eye(M, q_aa, sa2 * dt3 / 3.0 + sba2 * dt3 * dt2 / 20.0)
    # Bias random walks.
    add_eye(M, q_gg, sbg2 * dt)
    add_eye(M, q_aa_b, sba2 * dt)
    series_into(0.5 * dt2, -e3, e4, V, WV, M, TMP)  # Gamma2(-w)
    for i in range(3):
        for j in range(3):
            M[q_tg, i, j] = -sbg2 * M[TMP, i, j]
            M[q_bba, i, j] = -sba2 * (dt * M[RG1, i, j] - M[RG2, i, j])
    # alpha-a = -sigma_ba^2 int R_u Gamma2(dt - u) du = -sigma_ba^2 R (dt Gamma2 - 2 Gamma3).
    series_into(dt3 / 6.0, e4, e5, V, WV, M, TMP)
    for i in range(3):
        for j in range(3):
            M[TMP2, i, j] = dt * M[G2, i, j] - 2.0 * M[TMP, i, j]
    mm_into(M, RK, TMP2, TMP, -sba2)
    add_transposed(M, TMP, q_bal, 1.0)
    # Gyro random walk into beta/alpha at leading order, with -[a]_x R^T = (R [a]_x)^T.
    cross_cols_into(M, RK, V, AV, TMP, sbg2)
    add_transposed(M, TMP, q_gb, dt3 / 6.0)
    add_transposed(M, TMP, blk(QB, BG, AL), dt3 * dt / 24.0)
    add_transposed(M, TMP, q_tb, -dt3 * dt / 8.0)
    add_transposed(M, TMP, q_ta, -dt3 * dt2 / 30.0)


@njit(cache=True, fastmath=True)
def update_mean(M, V, alpha, beta, dt) -> None:
    """Eq. 61: ``alpha += beta dt + R Gamma2 a``, ``beta += R Gamma1 a``; ``R <- R1``."""
    for i in range(3):
        ga = M[RG2, i, 0] * V[AV, 0] + M[RG2, i, 1] * V[AV, 1] + M[RG2, i, 2] * V[AV, 2]
        alpha[i] += beta[i] * dt + ga
        beta[i] += M[RG1, i, 0] * V[AV, 0] + M[RG1, i, 1] * V[AV, 1] + M[RG1, i, 2] * V[AV, 2]
    for i in range(3):
        for j in range(3):
            M[RK, i, j] = M[R1, i, j]


@njit(cache=True, fastmath=True)
def update_bias_jacobians(M, dt) -> None:
    """Eq. 73-75 from the transition blocks (right-hand sides use the old values).

    ``J_q <- Phi_tt J_q - Phi_tg``; ``J_beta <- J_beta - Phi_bt J_q + Phi_bg``;
    ``J_alpha <- J_alpha + dt J_beta - Phi_at J_q + Phi_ag``; ``H_beta <- H_beta + Phi_ba``;
    ``H_alpha <- H_alpha + dt H_beta + Phi_aa``.
    """
    mm_into(M, F_BT, JQ, JS1, 1.0)
    mm_into(M, F_AT, JQ, JS2, 1.0)
    for i in range(3):
        for j in range(3):
            M[JAL, i, j] += dt * M[JBE, i, j] + M[F_AG, i, j] - M[JS2, i, j]
            M[JBE, i, j] += M[F_BG, i, j] - M[JS1, i, j]
            M[HAL, i, j] += dt * M[HBE, i, j] + M[F_AA, i, j]
            M[HBE, i, j] += M[F_BA, i, j]
    mm_into(M, F_TT, JQ, JS1, 1.0)
    for i in range(3):
        for j in range(3):
            M[JQ, i, j] = M[JS1, i, j] - M[F_TG, i, j]

