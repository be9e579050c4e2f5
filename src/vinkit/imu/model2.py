"""CPI Model 2: piecewise constant *local true* acceleration (Eckenhoff et al., Sec. 4.3, eq. 77-103).

Gravity moves inside the integrals: the held quantity is the true local acceleration
``a_hat = a_m - b_a* + R_{k,tau}^T R_lin^T g_W`` (eq. 90 in vinkit's sign convention,
``g_W = [0, 0, -g]``; the paper writes ``- R g`` with ``g = [0, 0, +g]``), and ``alpha``/``beta``
become the true local displacement and velocity change ``Delta p``/``Delta v`` (eq. 79-80). The
mean, transition and noise are Model 1's (:mod:`vinkit.imu.model1`) with this ``a_hat``. Because
``a_hat`` depends on the orientation sampled at the *start* of the interval, the error state is
augmented with its clone ``tau dtheta`` (block ``TC``, eq. 93)::

    Phi[beta, clone] = R_{k,tau} Gamma1 [g_tau]_x,   Phi[alpha, clone] = R_{k,tau} Gamma2 [g_tau]_x

with ``g_tau = R_{k,tau}^T R_lin^T g_W`` (eq. 92-94, right perturbations); after each interval
the clone takes the current orientation error (the permutation of eq. 97-98). The orientation
Jacobians (eq. 100-102) follow from ``d a_hat / d dtheta_k = R_{k,tau}^T [g_k]_x``,
``g_k = R_lin^T g_W``, for ``R_WB_k = R_lin Exp(dtheta_k)``.
"""

from __future__ import annotations

from numba import njit

from vinkit.imu.closed_form import cross_cols_into, mm_into
from vinkit.imu.layout import (
    AV,
    F_AC,
    F_BC,
    GK,
    GTAU,
    JAL,
    JBE,
    JC1,
    JC2,
    JQ,
    OAL,
    OBE,
    PB,
    RG1,
    RG2,
    RK,
    TC,
    TH,
    TMP,
    TMP2,
    blk,
)


@njit(cache=True, fastmath=True)
def local_acceleration(M, V, A, n, ba) -> None:
    """``V[AV] = A[n] - b_a* + R^T g_k`` (eq. 90) and ``V[GTAU] = R^T g_k``; ``R = M[RK]``."""
    for i in range(3):
        g = M[RK, 0, i] * V[GK, 0] + M[RK, 1, i] * V[GK, 1] + M[RK, 2, i] * V[GK, 2]
        V[GTAU, i] = g
        V[AV, i] = A[n, i] - ba[i] + g


@njit(cache=True, fastmath=True)
def fill_clone(M, V) -> None:
    """Clone columns of eq. 94 (after ``fill_model1`` has filled ``RG1``/``RG2``)."""
    cross_cols_into(M, RG1, V, GTAU, F_BC, 1.0)
    cross_cols_into(M, RG2, V, GTAU, F_AC, 1.0)


@njit(cache=True, fastmath=True)
def update_orientation_jacobians(M, V, dt) -> None:
    """Eq. 100-102, run *before* :func:`vinkit.imu.model1.update_bias_jacobians`.

    Stores the clone terms ``Phi[beta, clone] J_q`` and ``Phi[alpha, clone] J_q`` (old ``J_q``,
    also the clone's sensitivity) in ``JC1``/``JC2`` for :func:`apply_clone_terms`, and updates
    ``O_beta += R Gamma1 R^T [g_k]_x``, ``O_alpha += dt O_beta + R Gamma2 R^T [g_k]_x``.
    """
    for i in range(3):
        for j in range(3):
            M[TMP, i, j] = M[RK, j, i]
    cross_cols_into(M, TMP, V, GK, TMP2, 1.0)  # R^T [g_k]_x
    mm_into(M, F_BC, JQ, JC1, 1.0)
    mm_into(M, F_AC, JQ, JC2, 1.0)
    mm_into(M, RG2, TMP2, TMP, 1.0)
    for i in range(3):
        for j in range(3):
            M[OAL, i, j] += dt * M[OBE, i, j] + M[TMP, i, j]
    mm_into(M, RG1, TMP2, TMP, 1.0)
    for i in range(3):
        for j in range(3):
            M[OBE, i, j] += M[TMP, i, j]


@njit(cache=True, fastmath=True)
def apply_clone_terms(M) -> None:
    """``J_beta -= JC1``, ``J_alpha -= JC2`` (after the Model-1 bias-Jacobian update)."""
    for i in range(3):
        for j in range(3):
            M[JBE, i, j] -= M[JC1, i, j]
            M[JAL, i, j] -= M[JC2, i, j]


@njit(cache=True, fastmath=True)
def clone_orientation(M) -> None:
    """Eq. 97-98: the clone's block row and column of ``P`` copy the orientation's."""
    for b in range(6):
        src, dst = blk(PB, TH, b), blk(PB, TC, b)
        for i in range(3):
            for j in range(3):
                M[dst, i, j] = M[src, i, j]
    for b in range(6):
        src, dst = blk(PB, b, TH), blk(PB, b, TC)
        for i in range(3):
            for j in range(3):
                M[dst, i, j] = M[src, i, j]
