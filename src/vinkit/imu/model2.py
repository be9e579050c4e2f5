"""CPI Model 2: piecewise constant *local true* acceleration (Eckenhoff et al., Sec. 4.3, eq. 77-103).

Gravity moves inside the integrals: the held quantity is the true local acceleration
``a_hat = a_m - b_a* + R_{k,tau}^T R_lin^T g_W`` (eq. 90 in vinkit's sign convention,
``g_W = [0, 0, -g]``; the paper writes ``- R g`` with ``g = [0, 0, +g]``), and ``alpha``/``beta``
become the true local displacement and velocity change ``Delta p``/``Delta v`` (eq. 79-80). The
mean, transition and noise are Model 1's (:mod:`vinkit.imu.model1`) with this ``a_hat``. Because
``a_hat`` depends on the orientation sampled at the *start* of the interval, the error state is
augmented with its clone ``tau dtheta`` (block 5, eq. 93):

    Phi[beta, clone] = R_{k,tau} Gamma1 [g_tau]_x,   Phi[alpha, clone] = R_{k,tau} Gamma2 [g_tau]_x

with ``g_tau = R_{k,tau}^T R_lin^T g_W`` (eq. 92-94, right perturbations); after each interval
the clone takes the current orientation error (the permutation of eq. 97-98). The orientation
Jacobians (eq. 100-102) follow from ``d a_hat / d dtheta_k = R_{k,tau}^T [g_k]_x``,
``g_k = R_lin^T g_W``, for ``R_WB_k = R_lin Exp(dtheta_k)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.closed_form import cross_cols_into, mm_into
from vinkit.imu.model1 import AL, BE, PATTERN, RG1, RG2, TC, TH, TMP, TMP2

PATTERN2 = PATTERN.copy()
PATTERN2[BE, TC] = 2
PATTERN2[AL, TC] = 2
PATTERN2[TC, TC] = 1


@njit(cache=True)
def local_acceleration(R, a_m, ba, g_k, out) -> None:
    """``out = a_m - b_a* + R^T g_k`` (eq. 90); ``R = R_{k,tau}``, ``g_k = R_lin^T g_W``."""
    for i in range(3):
        out[i] = a_m[i] - ba[i] + R[0, i] * g_k[0] + R[1, i] * g_k[1] + R[2, i] * g_k[2]


@njit(cache=True)
def fill_clone(R, PhiB, g_k, T, V, g_tau_slot) -> None:
    """Clone columns of eq. 94 (call after ``fill_model1`` filled ``RG1``/``RG2``)."""
    g_tau = V[g_tau_slot]
    for i in range(3):
        g_tau[i] = R[0, i] * g_k[0] + R[1, i] * g_k[1] + R[2, i] * g_k[2]
    cross_cols_into(T[RG1], g_tau, PhiB[BE, TC], 1.0)
    cross_cols_into(T[RG2], g_tau, PhiB[AL, TC], 1.0)


@njit(cache=True)
def update_orientation_jacobians(R, PhiB, J, g_k, dt, T) -> None:
    """Eq. 100-102: clone terms of ``J_beta``/``J_alpha`` and the ``O`` recursion.

    Run *before* :func:`vinkit.imu.model1.update_bias_jacobians`: it stores the clone terms
    ``Phi[beta, clone] J_q`` and ``Phi[alpha, clone] J_q`` (old ``J_q``, which is also the clone's
    sensitivity) in ``J[9]``, ``J[10]`` for :func:`apply_clone_terms`, and updates
    ``O_beta += R Gamma1 R^T [g_k]_x``, ``O_alpha += dt O_beta + R Gamma2 R^T [g_k]_x``.
    """
    for i in range(3):
        for j in range(3):
            T[TMP, i, j] = R[j, i]
    cross_cols_into(T[TMP], g_k, T[TMP2], 1.0)  # R^T [g_k]_x
    mm_into(PhiB[BE, TC], J[0], J[9], 1.0)
    mm_into(PhiB[AL, TC], J[0], J[10], 1.0)
    mm_into(T[RG2], T[TMP2], T[TMP], 1.0)
    for i in range(3):
        for j in range(3):
            J[8, i, j] += dt * J[7, i, j] + T[TMP, i, j]
    mm_into(T[RG1], T[TMP2], T[TMP], 1.0)
    for i in range(3):
        for j in range(3):
            J[7, i, j] += T[TMP, i, j]


@njit(cache=True)
def apply_clone_terms(J) -> None:
    """``J_beta -= J[9]``, ``J_alpha -= J[10]`` (after the Model-1 bias-Jacobian update)."""
    for i in range(3):
        for j in range(3):
            J[1, i, j] -= J[9, i, j]
            J[3, i, j] -= J[10, i, j]


@njit(cache=True)
def clone_orientation(P: np.ndarray) -> None:
    """Eq. 97-98: the clone block row/column of ``P`` (block form) copies the orientation's."""
    for b in range(6):
        P[TC, b] = P[TH, b]
    for b in range(6):
        P[b, TC] = P[b, TH]

