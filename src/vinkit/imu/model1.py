"""CPI Model 1: piecewise constant measurements (Eckenhoff et al., Sec. 4.2, eq. 58-76).

One IMU interval of length ``dt`` with bias-corrected rate ``w = w_m - b_g*`` and specific force
``a = a_m - b_a*`` held constant. With ``R = R_{k,tau}`` and the integrals of
:mod:`vinkit.imu.closed_form`, the mean is (eq. 61-63)::

    alpha += beta dt + R Gamma2 a,   beta += R Gamma1 a,   R_{k,tau+1} = R Exp(w dt)

Error state (eq. 64) ``r = [dtheta, b~_g, dbeta, b~_a, dalpha]`` (blocks 0..4), right
perturbation ``R_{k,u} = R_hat Exp(dtheta)``. Its transition over the interval is exact, in
closed form (the solution of eq. 66-67 for constant ``w``, ``a``)::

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
  ``beta``/``alpha`` blocks ``sigma_g^2 R1 (int [y_i]_x [y_j]_x^T dv) R1^T`` by 2-point
  Gauss-Legendre quadrature (exact for the polynomial part, error ``O((|w| dt)^2)`` relative on
  terms that are themselves ``O((sigma_g |a| dt / sigma_a)^2)`` of the accelerometer ones);
* bias random walks: ``g-g = sigma_bg^2 dt I``, ``theta-g = -sigma_bg^2 Gamma2(-w)``,
  ``a-a = sigma_ba^2 dt I``, ``beta-a = -sigma_ba^2 R (dt Gamma1 - Gamma2)`` (exact), and their
  ``O(dt^3)`` terms at leading order (``theta-theta += sigma_bg^2 dt^3/3``,
  ``g-beta = -sigma_bg^2 dt^3/6 [a]_x R^T``, ``beta-beta += sigma_ba^2 dt^3/3``,
  ``alpha-a = -sigma_ba^2 dt^3/6 R``). Random-walk terms of ``O(dt^4)`` are dropped: against
  a full quadrature of eq. 70 the window covariance changes by < 4e-6 relative (correlation
  scale) at 200 Hz, even with 10x EuRoC random walks.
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
    mm_into,
    rate_coefficients,
    series_into,
    series_vec_into,
)

# Block indices of the error state (Model 2 adds the orientation clone).
TH, BG, BE, BA, AL, TC = 0, 1, 2, 3, 4, 5
# Scratch 3x3 slots in the workspace ``T`` and 3-vector slots in ``V``.
DR, G1, G2, RG1, RG2, R1, TMP, TMP2, S11, S12, S22 = range(11)
G1A, G2A, U1, U2, Y1, Y2 = range(6)

_GL_X = np.array([-1.0 / math.sqrt(3.0), 1.0 / math.sqrt(3.0)])
_GL_W = np.array([1.0, 1.0])

#: Nonzero blocks of the Model-1 transition: 1 = identity, 2 = general, 3 = scalar (``dt I``).
PATTERN = np.zeros((6, 6), dtype=np.int64)
for _i, _j, _k in [(TH, TH, 2), (TH, BG, 2), (BG, BG, 1), (BE, TH, 2), (BE, BG, 2), (BE, BE, 1),
                   (BE, BA, 2), (BA, BA, 1), (AL, TH, 2), (AL, BG, 2), (AL, BE, 3), (AL, BA, 2),
                   (AL, AL, 1)]:  # fmt: skip
    PATTERN[_i, _j] = _k


@njit(cache=True)
def _add_transposed(src: np.ndarray, dst: np.ndarray, scale: float) -> None:
    for i in range(3):
        for j in range(3):
            dst[i, j] += scale * src[j, i]


@njit(cache=True)
def _sandwich_add(R: np.ndarray, S: np.ndarray, tmp: np.ndarray, dst: np.ndarray, scale: float) -> None:
    """``dst += scale R S R^T``."""
    mm_into(R, S, tmp, 1.0)
    for i in range(3):
        for j in range(3):
            dst[i, j] += scale * (tmp[i, 0] * R[j, 0] + tmp[i, 1] * R[j, 1] + tmp[i, 2] * R[j, 2])


@njit(cache=True)
def _add_eye(dst: np.ndarray, value: float) -> None:
    for i in range(3):
        dst[i, i] += value


@njit(cache=True)
def _quadratic_moments(w, a, dt, wn, T, V, cq) -> None:
    """``T[S11], T[S12], T[S22] = int [y_i]_x [y_j]_x^T dv`` over ``[0, dt]`` (Gauss-Legendre)."""
    for s in (S11, S12, S22):
        T[s, :, :] = 0.0
    y1 = V[Y1]
    y2 = V[Y2]
    for q in range(2):
        v = 0.5 * dt * (1.0 + _GL_X[q])
        wq = 0.5 * dt * _GL_W[q]
        rate_coefficients(wn, v, cq)
        series_vec_into(v, -cq[E2], cq[E3], w, a, y1)
        series_vec_into(0.5 * v * v, -cq[E3], cq[E4], w, a, y2)
        for i in range(3):
            y2[i] = v * y1[i] - y2[i]
        d11 = y1[0] * y1[0] + y1[1] * y1[1] + y1[2] * y1[2]
        d12 = y1[0] * y2[0] + y1[1] * y2[1] + y1[2] * y2[2]
        d22 = y2[0] * y2[0] + y2[1] * y2[1] + y2[2] * y2[2]
        for i in range(3):
            for j in range(3):
                T[S11, i, j] -= wq * y1[i] * y1[j]
                T[S12, i, j] -= wq * y2[i] * y1[j]
                T[S22, i, j] -= wq * y2[i] * y2[j]
            T[S11, i, i] += wq * d11
            T[S12, i, i] += wq * d12
            T[S22, i, i] += wq * d22


@njit(cache=True)
def fill_model1(R, PhiB, Q, w, a, dt, sig2, T, V, c, cq) -> None:
    """Closed-form transition blocks and discrete noise of one interval (module docstring).

    ``R`` is ``R_{k,tau}`` (unchanged); fills ``PhiB`` (general blocks of :data:`PATTERN`),
    ``Q`` (upper blocks) and the workspace slots ``DR, G1, G2, RG1, RG2, R1`` used by the mean.
    """
    wn = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    rate_coefficients(wn, dt, c)
    e1, e2, e3, e4, e5 = c[E1], c[E2], c[E3], c[E4], c[E5]
    series_into(1.0, e1, e2, w, T[DR])
    series_into(dt, e2, e3, w, T[G1])
    series_into(0.5 * dt * dt, e3, e4, w, T[G2])
    mm_into(R, T[G1], T[RG1], 1.0)
    mm_into(R, T[G2], T[RG2], 1.0)
    mm_into(R, T[DR], T[R1], 1.0)
    series_vec_into(dt, e2, e3, w, a, V[G1A])
    series_vec_into(0.5 * dt * dt, e3, e4, w, a, V[G2A])

    for i in range(3):
        for j in range(3):
            PhiB[TH, TH, i, j] = T[DR, j, i]
            PhiB[BE, BA, i, j] = -T[RG1, i, j]
            PhiB[AL, BA, i, j] = -T[RG2, i, j]
    series_into(-dt, e2, -e3, w, PhiB[TH, BG])
    cross_cols_into(R, V[G1A], PhiB[BE, TH], -1.0)
    cross_cols_into(R, V[G2A], PhiB[AL, TH], -1.0)
    d_series_vec_into(e2, e3, c[F2], c[F3], w, a, T[TMP])
    mm_into(R, T[TMP], PhiB[BE, BG], -1.0)
    d_series_vec_into(e3, e4, c[F3], c[F4], w, a, T[TMP])
    mm_into(R, T[TMP], PhiB[AL, BG], -1.0)

    sg2, sa2, sbg2, sba2 = sig2[0], sig2[1], sig2[2], sig2[3]
    dt2 = dt * dt
    dt3 = dt2 * dt
    Q[:, :, :, :] = 0.0
    # Gyro white noise.
    _add_eye(Q[TH, TH], sg2 * dt + sbg2 * dt3 / 3.0)
    series_vec_into(0.5 * dt2, -e3, e4, w, a, V[U1])  # Gamma2(-w) a
    series_vec_into(dt3 / 6.0, -e4, e5, w, a, V[U2])  # Gamma3(-w) a
    for i in range(3):
        V[U2, i] = dt * V[U1, i] - 2.0 * V[U2, i]
    cross_cols_into(T[R1], V[U1], T[TMP], -sg2)  # (R1 [u]^T) = -R1 [u]
    _add_transposed(T[TMP], Q[TH, BE], 1.0)
    cross_cols_into(T[R1], V[U2], T[TMP], -sg2)
    _add_transposed(T[TMP], Q[TH, AL], 1.0)
    if sg2 > 0.0:
        _quadratic_moments(w, a, dt, wn, T, V, cq)
        _sandwich_add(T[R1], T[S11], T[TMP], Q[BE, BE], sg2)
        _sandwich_add(T[R1], T[S12], T[TMP], Q[BE, AL], sg2)
        _sandwich_add(T[R1], T[S22], T[TMP], Q[AL, AL], sg2)
    # Accelerometer white noise.
    _add_eye(Q[BE, BE], sa2 * dt + sba2 * dt3 / 3.0)
    _add_eye(Q[BE, AL], sa2 * dt2 / 2.0)
    _add_eye(Q[AL, AL], sa2 * dt3 / 3.0)
    # Bias random walks.
    _add_eye(Q[BG, BG], sbg2 * dt)
    _add_eye(Q[BA, BA], sba2 * dt)
    series_into(0.5 * dt2, -e3, e4, w, T[TMP])
    for i in range(3):
        for j in range(3):
            Q[TH, BG, i, j] = -sbg2 * T[TMP, i, j]
            Q[BE, BA, i, j] = -sba2 * (dt * T[RG1, i, j] - T[RG2, i, j])
            Q[BA, AL, i, j] = -sba2 * dt3 / 6.0 * R[j, i]
    cross_cols_into(R, a, T[TMP], sbg2 * dt3 / 6.0)  # g-beta = -c [a]_x R^T = c (R [a]_x)^T
    _add_transposed(T[TMP], Q[BG, BE], 1.0)


@njit(cache=True)
def update_mean(R, alpha, beta, a, dt, T) -> None:
    """Eq. 61: ``alpha += beta dt + R Gamma2 a``, ``beta += R Gamma1 a``; ``R <- R1``."""
    for i in range(3):
        alpha[i] += beta[i] * dt + T[RG2, i, 0] * a[0] + T[RG2, i, 1] * a[1] + T[RG2, i, 2] * a[2]
        beta[i] += T[RG1, i, 0] * a[0] + T[RG1, i, 1] * a[1] + T[RG1, i, 2] * a[2]
    R[:, :] = T[R1]


@njit(cache=True)
def update_bias_jacobians(PhiB, J, dt) -> None:
    """Eq. 73-75 from the transition blocks; ``J = [J_q, J_beta, H_beta, J_alpha, H_alpha, ...]``.

    ``J_q <- Phi_tt J_q - Phi_tg``; ``J_beta <- J_beta - Phi_bt J_q + Phi_bg``;
    ``J_alpha <- J_alpha + dt J_beta - Phi_at J_q + Phi_ag``; ``H_beta <- H_beta + Phi_ba``;
    ``H_alpha <- H_alpha + dt H_beta + Phi_aa`` (right-hand sides use the old values).
    """
    for i in range(3):
        for j in range(3):
            s_b = J[1, i, j] + PhiB[BE, BG, i, j]
            s_a = J[3, i, j] + PhiB[AL, BG, i, j] + dt * J[1, i, j]
            for l in range(3):
                s_b -= PhiB[BE, TH, i, l] * J[0, l, j]
                s_a -= PhiB[AL, TH, i, l] * J[0, l, j]
            J[5, i, j] = s_b  # new J_beta
            J[6, i, j] = s_a  # new J_alpha
    for i in range(3):
        for j in range(3):
            J[4, i, j] += dt * J[2, i, j] + PhiB[AL, BA, i, j]
            J[2, i, j] += PhiB[BE, BA, i, j]
            J[1, i, j] = J[5, i, j]
            J[3, i, j] = J[6, i, j]
    mm_into(PhiB[TH, TH], J[0], J[5], 1.0)
    for i in range(3):
        for j in range(3):
            J[0, i, j] = J[5, i, j] - PhiB[TH, BG, i, j]
