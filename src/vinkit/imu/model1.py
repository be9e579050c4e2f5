"""CPI Model 1: piecewise constant measurements (Eckenhoff et al., Sec. 4.2, eq. 58-76).

One IMU interval of length ``dt`` with bias-corrected rate ``w = w_m - b_g*`` and specific force
``a = a_m - b_a*`` held constant. The mean (eq. 61-63) uses the closed-form integrals of
:mod:`vinkit.imu.closed_form`::

    alpha += beta dt + R_{k,tau} Gamma2 a,   beta += R_{k,tau} Gamma1 a,   R_{k,tau+1} = R_{k,tau} Exp(w dt)

Error state (eq. 64) ``r = [dtheta, b~_g, dbeta, b~_a, dalpha]`` with the right perturbation
``R_{k,u} = R_hat Exp(dtheta)``. Its state transition over ``v`` seconds from an orientation ``R_u``
is exact and in closed form (the solution of eq. 66-67 for constant ``w``, ``a``)::

    Phi_tt = Exp(-w v)            Phi_tg = -Gamma1(-w, v)  (= -v Jr(w v))
    Phi_bt = -R_u [Gamma1 a]_x    Phi_bg = -R_u d(Gamma1 a)/dw     Phi_ba = -R_u Gamma1
    Phi_at = -R_u [Gamma2 a]_x    Phi_ag = -R_u d(Gamma2 a)/dw     Phi_aa = -R_u Gamma2   Phi_ab = v I

The discrete noise ``Q_tau`` (eq. 70) is the integral of ``Phi(t_tau+1, u) G(u) Qc G(u)^T Phi^T``:
the accelerometer white-noise part is exact in closed form (``R_u R_u^T = I``:
``sigma_a^2 [dt, dt^2/2, dt^3/3]``); the gyro white noise and both random walks are integrated by
3-point Gauss-Legendre quadrature of the closed-form integrand, exact for the polynomial part and
accurate to ``O((|w| dt)^6)`` relative in the rotation coupling (< 1e-9 relative at 10 rad/s, 100 Hz).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vinkit.imu.closed_form import d_series_vec, interval_integrals, series_matrix, skew3

# State layout shared by the kernels: rotation, gyro bias, beta, accel bias, alpha, (Model 2) clone.
TH, BG, BE, BA, AL, TC = 0, 3, 6, 9, 12, 15

_GL_X = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])
_GL_W = np.array([5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])


@njit(cache=True)
def transition_blocks(Ru: np.ndarray, w: np.ndarray, a: np.ndarray, v: float):
    """Closed-form transition blocks over ``v`` seconds from orientation ``Ru`` (see module doc).

    Returns ``(Phi_tt, Phi_tg, Phi_bt, Phi_bg, Gamma1_k, Phi_at, Phi_ag, Gamma2_k, dR)`` where
    ``Gamma*_k = Ru @ Gamma*`` (so ``Phi_ba = -Gamma1_k``, ``Phi_aa = -Gamma2_k``).
    """
    dR, G1, G2, c = interval_integrals(w, v)
    K = skew3(w)
    K2 = K @ K
    Phi_tt = dR.T.copy()
    Phi_tg = -series_matrix(v, -c[1], c[2], K, K2)
    G1a = G1 @ a
    G2a = G2 @ a
    Phi_bt = -Ru @ skew3(G1a)
    Phi_at = -Ru @ skew3(G2a)
    Phi_bg = -Ru @ d_series_vec(c[1], c[2], c[4], c[5], w, a)
    Phi_ag = -Ru @ d_series_vec(c[2], c[3], c[5], c[6], w, a)
    return Phi_tt, Phi_tg, Phi_bt, Phi_bg, Ru @ G1, Phi_at, Phi_ag, Ru @ G2, dR


@njit(cache=True)
def fill_transition(Phi: np.ndarray, R: np.ndarray, w: np.ndarray, a: np.ndarray, dt: float):
    """Write the 15x15 Model-1 transition into ``Phi`` (identity elsewhere); return the mean terms.

    Returns ``(dR, R Gamma1, R Gamma2)`` for the mean update.
    """
    tt, tg, bt, bg, G1k, at, ag, G2k, dR = transition_blocks(R, w, a, dt)
    Phi[TH:TH + 3, TH:TH + 3] = tt
    Phi[TH:TH + 3, BG:BG + 3] = tg
    Phi[BE:BE + 3, TH:TH + 3] = bt
    Phi[BE:BE + 3, BG:BG + 3] = bg
    Phi[BE:BE + 3, BA:BA + 3] = -G1k
    Phi[AL:AL + 3, TH:TH + 3] = at
    Phi[AL:AL + 3, BG:BG + 3] = ag
    Phi[AL:AL + 3, BA:BA + 3] = -G2k
    for i in range(3):
        Phi[AL + i, BE + i] = dt
    return dR, G1k, G2k


@njit(cache=True)
def discrete_noise(
    Q: np.ndarray, R: np.ndarray, w: np.ndarray, a: np.ndarray, dt: float, sig2: np.ndarray
) -> None:
    """Add the Model-1/2 discrete noise ``Q_tau`` (eq. 70) of one interval to ``Q[:15, :15]``.

    ``sig2 = [sigma_g^2, sigma_a^2, sigma_bg^2, sigma_ba^2]`` (continuous densities squared).
    """
    sg2, sa2, sbg2, sba2 = sig2[0], sig2[1], sig2[2], sig2[3]
    # Accelerometer white noise enters beta as -R_u n_a; exact because R_u R_u^T = I.
    for i in range(3):
        Q[BE + i, BE + i] += sa2 * dt
        Q[AL + i, BE + i] += sa2 * dt * dt / 2.0
        Q[BE + i, AL + i] += sa2 * dt * dt / 2.0
        Q[AL + i, AL + i] += sa2 * dt**3 / 3.0
    if sg2 == 0.0 and sbg2 == 0.0 and sba2 == 0.0:
        return
    # Columns Phi(t_tau+1, u) G(u) of the other three noises at the quadrature nodes.
    M = np.zeros((15, 27))
    for q in range(3):
        u = 0.5 * dt * (1.0 + _GL_X[q])
        v = dt - u
        dRu, _, _, _ = interval_integrals(w, u)
        Ru = R @ dRu
        tt, tg, bt, bg, G1k, at, ag, G2k, _ = transition_blocks(Ru, w, a, v)
        s_g = math.sqrt(0.5 * dt * _GL_W[q] * sg2)
        s_wg = math.sqrt(0.5 * dt * _GL_W[q] * sbg2)
        s_wa = math.sqrt(0.5 * dt * _GL_W[q] * sba2)
        c = 9 * q
        # n_g enters dtheta with -I.
        M[TH:TH + 3, c:c + 3] = -s_g * tt
        M[BE:BE + 3, c:c + 3] = -s_g * bt
        M[AL:AL + 3, c:c + 3] = -s_g * at
        # n_wg drives the gyro bias error.
        M[TH:TH + 3, c + 3:c + 6] = s_wg * tg
        M[BE:BE + 3, c + 3:c + 6] = s_wg * bg
        M[AL:AL + 3, c + 3:c + 6] = s_wg * ag
        # n_wa drives the accelerometer bias error.
        M[BE:BE + 3, c + 6:c + 9] = -s_wa * G1k
        M[AL:AL + 3, c + 6:c + 9] = -s_wa * G2k
        for i in range(3):
            M[BG + i, c + 3 + i] = s_wg
            M[BA + i, c + 6 + i] = s_wa
    Q[:15, :15] += M @ M.T


@njit(cache=True)
def step_model1(
    R: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    Phi: np.ndarray,
    Q: np.ndarray,
    w_m: np.ndarray,
    a_m: np.ndarray,
    dt: float,
    bg: np.ndarray,
    ba: np.ndarray,
    sig2: np.ndarray,
) -> None:
    """One Model-1 interval: fill ``Phi``/``Q`` (caller zeroes/identities them) and update the mean."""
    w = w_m - bg
    a = a_m - ba
    dR, G1k, G2k = fill_transition(Phi, R, w, a, dt)
    discrete_noise(Q, R, w, a, dt, sig2)
    alpha += beta * dt + G2k @ a
    beta += G1k @ a
    R[:, :] = R @ dR
