"""The per-sample loop shared by the three models (numba), and the state it carries.

State: ``alpha``, ``beta`` and the workspace ``M`` (:mod:`vinkit.imu.layout`) that holds
``R_{k,tau}`` (slot ``RK``), the covariance ``P`` as a 6x6 grid of 3x3 blocks over
``[dtheta, b~_g, dbeta, b~_a, dalpha, clone]`` (the clone is Model 2's, eq. 93) and the
Jacobians (``JQ`` = ``J_q`` with the paper's sign, ``dR(b) = dR(b*) Exp(-J_q (b - b*))``;
``JBE``, ``HBE``, ``JAL``, ``HAL``, ``OBE``, ``OAL``). Covariance propagation (eq. 69, 96)
exploits the block structure of the transition shared by the models (:func:`propagate`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.closed_form import mm_add_into, mmt_add_into
from vinkit.imu.discrete import fill_discrete, update_mean_discrete
from vinkit.imu.layout import AL, AV, BA, BE, BG, GK, N_MAT, N_VEC, NB, PB, PHI, QB, RK, TC, TH, WV
from vinkit.imu.model1 import fill_model1, update_bias_jacobians, update_mean
from vinkit.imu.model2 import (
    apply_clone_terms,
    clone_orientation,
    fill_clone,
    local_acceleration,
    update_orientation_jacobians,
)

MODEL_IDS = {"cpi1": 0, "cpi2": 1, "discrete": 2}


def new_state() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fresh ``(alpha, beta, M)`` at the start of a window (``R = I``; eq. 68: ``P_k = 0``)."""
    M = np.zeros((N_MAT, 3, 3))
    M[RK] = np.eye(3)
    return np.zeros(3), np.zeros(3), M


#: Per model: ``[count, m_1, m_2, ...]``, the block columns ``m`` where the ``dbeta``/``dalpha``
#: rows of ``Phi`` hold general blocks (``C`` in :func:`propagate`).
C_COLS = np.array([[3, TH, BG, BA, 0], [4, TH, BG, BA, TC], [2, TH, BA, 0, 0]])
#: The "driver" states of :func:`propagate` (``x``): ``TC`` is Model 2's clone.
X_STATES = np.array([TH, BG, BA, TC])
# Scratch slots of propagate in the N grid, indexed by block id: Y[x, y] = _Y + 2 x + (y == AL),
# T[x] = _T + x, U[bb, ba, aa] = _U + 0..2.
_Y, _T, _U = NB, NB + 12, NB + 18


@njit(cache=True, fastmath=True)
def _copy(M, src, dst, transpose) -> None:
    """``M[dst] = M[src]`` (or its transpose)."""
    for r in range(3):
        for s in range(3):
            M[dst, r, s] = M[src, s, r] if transpose else M[src, r, s]


@njit(cache=True, fastmath=True)
def _store_upper(M, src, i, j) -> None:
    """Write block ``(i, j)`` of ``P`` from ``M[src]`` into the stored upper triangle."""
    if i <= j:
        _copy(M, src, PB + 6 * i + j, False)
    else:
        _copy(M, src, PB + 6 * j + i, True)


@njit(cache=True, fastmath=True)
def _set_combination(M, o, a, ca, b, cb) -> None:
    """``M[o] = ca M[a] + cb M[b]``."""
    for r in range(3):
        for s in range(3):
            M[o, r, s] = ca * M[a, r, s] + cb * M[b, r, s]


@njit(cache=True, fastmath=True)
def propagate(M, cols, dt, nx) -> None:
    """``P <- Phi P Phi^T + Q`` (eq. 69, 96) in the block structure shared by all models.

    With the driver states ``x = X_STATES[:nx]`` (``[dtheta, b~_g, b~_a(, clone)]``) and
    ``y = [dbeta, dalpha]``, every model's transition is ``Phi = [[A, 0], [C, D]]``: ``A`` is the
    identity except its ``dtheta`` row ``[Phi_tt, Phi_tg]``, ``C`` is general on the columns
    ``cols = C_COLS[model]`` and ``D = [[I, 0], [dt I, I]]``. With ``Y = P_xx C^T + P_xy D^T``
    and ``U = P_yx C^T + P_yy D^T``::

        P_xx' = A P_xx A^T,   P_xy' = A Y,   P_yy' = C Y + D U

    which costs 48 3x3 products for Model 1 instead of 66 for ``(Phi P) Phi^T``. Only the upper
    block triangle is formed; ``Q`` (upper) is added and the lower triangle mirrored.
    """
    nc = cols[0]
    # Y = P_xx C^T + P_xy D^T (reads the old P only).
    for k in range(nx):
        x = X_STATES[k]
        yb, ya = _Y + 2 * x, _Y + 2 * x + 1
        _copy(M, PB + 6 * x + BE, yb, False)
        _set_combination(M, ya, PB + 6 * x + BE, dt, PB + 6 * x + AL, 1.0)
        for t in range(nc):
            m = cols[1 + t]
            mmt_add_into(M, PB + 6 * x + m, PHI + 6 * BE + m, yb)
            mmt_add_into(M, PB + 6 * x + m, PHI + 6 * AL + m, ya)
    # U (upper blocks bb, ba, aa) = P_yx C^T + P_yy D^T.
    ubb, uba, uaa = _U, _U + 1, _U + 2
    _copy(M, PB + 6 * BE + BE, ubb, False)
    _set_combination(M, uba, PB + 6 * BE + BE, dt, PB + 6 * BE + AL, 1.0)
    _set_combination(M, uaa, PB + 6 * AL + BE, dt, PB + 6 * AL + AL, 1.0)
    for t in range(nc):
        m = cols[1 + t]
        mmt_add_into(M, PB + 6 * BE + m, PHI + 6 * BE + m, ubb)
        mmt_add_into(M, PB + 6 * BE + m, PHI + 6 * AL + m, uba)
        mmt_add_into(M, PB + 6 * AL + m, PHI + 6 * AL + m, uaa)
    # P_yy' = C Y + D U: aa first, it reads U_ba.
    for r in range(3):
        for s in range(3):
            M[uaa, r, s] += dt * M[uba, r, s]
    for t in range(nc):
        m = cols[1 + t]
        mm_add_into(M, PHI + 6 * AL + m, _Y + 2 * m + 1, uaa)
        mm_add_into(M, PHI + 6 * BE + m, _Y + 2 * m + 1, uba)
        mm_add_into(M, PHI + 6 * BE + m, _Y + 2 * m, ubb)
    _copy(M, ubb, PB + 6 * BE + BE, False)
    _copy(M, uba, PB + 6 * BE + AL, False)
    _copy(M, uaa, PB + 6 * AL + AL, False)
    # P_xy' = A Y: only the dtheta row mixes (Phi_tt Y_t + Phi_tg Y_g).
    for l in range(2):
        o = _T + l
        for r in range(3):
            for s in range(3):
                M[o, r, s] = 0.0
        mm_add_into(M, PHI + 6 * TH + TH, _Y + 2 * TH + l, o)
        mm_add_into(M, PHI + 6 * TH + BG, _Y + 2 * BG + l, o)
        _copy(M, o, PB + 6 * TH + (BE if l == 0 else AL), False)
    for k in range(1, nx):
        x = X_STATES[k]
        _store_upper(M, _Y + 2 * x, x, BE)
        _store_upper(M, _Y + 2 * x + 1, x, AL)
    # P_xx' = A P_xx A^T: T_m = Phi_tt P_tm + Phi_tg P_gm; P_tt' = T_t Phi_tt^T + T_g Phi_tg^T.
    for k in range(nx):
        m = X_STATES[k]
        o = _T + m
        for r in range(3):
            for s in range(3):
                M[o, r, s] = 0.0
        mm_add_into(M, PHI + 6 * TH + TH, PB + 6 * TH + m, o)
        mm_add_into(M, PHI + 6 * TH + BG, PB + 6 * BG + m, o)
    for k in range(1, nx):
        m = X_STATES[k]
        _copy(M, _T + m, PB + 6 * TH + m, False)
    ptt = PB + 6 * TH + TH
    for r in range(3):
        for s in range(3):
            M[ptt, r, s] = 0.0
    mmt_add_into(M, _T + TH, PHI + 6 * TH + TH, ptt)
    mmt_add_into(M, _T + BG, PHI + 6 * TH + BG, ptt)
    # + Q on the upper triangle, mirrored; diagonal blocks symmetrized.
    nb = 6 if nx == 4 else 5
    for i in range(nb):
        for j in range(i, nb):
            p_ij = PB + 6 * i + j
            q_ij = QB + 6 * i + j
            for r in range(3):
                for s in range(3):
                    M[p_ij, r, s] += M[q_ij, r, s]
            if j > i:
                _copy(M, p_ij, PB + 6 * j + i, True)
            else:
                for r in range(3):
                    for s in range(r + 1, 3):
                        v = 0.5 * (M[p_ij, r, s] + M[p_ij, s, r])
                        M[p_ij, r, s] = v
                        M[p_ij, s, r] = v


def new_workspace() -> tuple[np.ndarray, np.ndarray]:
    """Scratch ``(V, c)`` of :func:`step`: vectors and the rate-coefficient buffer."""
    return np.zeros((N_VEC, 3)), np.zeros(8)


@njit(cache=True, fastmath=True)
def step(model, cols, dt, W, A, n, bg, ba, g_k, sig2, alpha, beta, M, V, c) -> None:
    """Integrate sample ``(W[n], A[n])`` held for ``dt`` into ``alpha``, ``beta``, ``M``.

    ``cols = C_COLS[model]``. Rows are indexed in place (no array views: see closed_form).
    """
    for i in range(3):
        V[WV, i] = W[n, i] - bg[i]
        V[AV, i] = A[n, i] - ba[i]
        V[GK, i] = g_k[i]
    if model == 2:
        fill_discrete(M, V, c, dt, sig2)
        update_bias_jacobians(M, dt)
        update_mean_discrete(M, V, alpha, beta, dt)
    else:
        if model == 1:
            local_acceleration(M, V, A, n, ba)
        fill_model1(M, V, c, dt, sig2)
        if model == 1:
            fill_clone(M, V)
            update_orientation_jacobians(M, V, dt)
        update_bias_jacobians(M, dt)
        if model == 1:
            apply_clone_terms(M)
        update_mean(M, V, alpha, beta, dt)
    propagate(M, cols, dt, 4 if model == 1 else 3)
    if model == 1:
        clone_orientation(M)


@njit(cache=True, fastmath=True)
def integrate_segments(model, dts, W, A, bg, ba, g_k, sig2, alpha, beta, M, V, c) -> None:
    """Integrate the held samples ``(dts[i], W[i], A[i])`` with :func:`step`."""
    cols = C_COLS[model]
    for n in range(dts.shape[0]):
        step(model, cols, dts[n], W, A, n, bg, ba, g_k, sig2, alpha, beta, M, V, c)
