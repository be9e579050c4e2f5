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


# propagate works on ``F = M.reshape(-1)`` (slot ``s`` at ``F[9 s:9 s + 9]``, row-major): a flat
# index costs one multiply-add, a 3-D one ~20% more time per 3x3 product in numba.


@njit(cache=True, fastmath=True)
def _add_product(F, ia, ib, o, transpose_b) -> None:
    """``F[o] += F[ia] @ op(F[ib])`` on flat slots (operands in locals, as ``closed_form.mm_into``)."""
    a, b, c = 9 * ia, 9 * ib, 9 * o
    if transpose_b:
        b00, b01, b02 = F[b], F[b + 3], F[b + 6]
        b10, b11, b12 = F[b + 1], F[b + 4], F[b + 7]
        b20, b21, b22 = F[b + 2], F[b + 5], F[b + 8]
    else:
        b00, b01, b02 = F[b], F[b + 1], F[b + 2]
        b10, b11, b12 = F[b + 3], F[b + 4], F[b + 5]
        b20, b21, b22 = F[b + 6], F[b + 7], F[b + 8]
    for i in range(3):
        r = a + 3 * i
        a0, a1, a2 = F[r], F[r + 1], F[r + 2]
        r = c + 3 * i
        F[r] += a0 * b00 + a1 * b10 + a2 * b20
        F[r + 1] += a0 * b01 + a1 * b11 + a2 * b21
        F[r + 2] += a0 * b02 + a1 * b12 + a2 * b22


@njit(cache=True, fastmath=True)
def _copy(F, src, dst, transpose) -> None:
    """``F[dst] = F[src]`` (or its transpose)."""
    for r in range(3):
        for s in range(3):
            F[9 * dst + 3 * r + s] = F[9 * src + 3 * s + r] if transpose else F[9 * src + 3 * r + s]


@njit(cache=True, fastmath=True)
def _zero(F, o) -> None:
    """``F[o] = 0``."""
    for e in range(9):
        F[9 * o + e] = 0.0


@njit(cache=True, fastmath=True)
def _combination(F, o, a, ca, b, cb) -> None:
    """``F[o] = ca F[a] + cb F[b]``."""
    for e in range(9):
        F[9 * o + e] = ca * F[9 * a + e] + cb * F[9 * b + e]


@njit(cache=True, fastmath=True)
def _store_upper(F, src, i, j) -> None:
    """Write block ``(i, j)`` of ``P`` from ``F[src]`` into the stored upper triangle."""
    if i <= j:
        _copy(F, src, PB + 6 * i + j, False)
    else:
        _copy(F, src, PB + 6 * j + i, True)


@njit(cache=True, fastmath=True)
def propagate(F, cols, dt, nx) -> None:
    """``P <- Phi P Phi^T + Q`` (eq. 69, 96) in the block structure shared by all models.

    ``F`` is the flat view ``M.reshape(-1)`` of the workspace. With the driver states
    ``x = X_STATES[:nx]`` (``[dtheta, b~_g, b~_a(, clone)]``) and ``y = [dbeta, dalpha]``, every
    model's transition is ``Phi = [[A, 0], [C, D]]``: ``A`` is the identity except its ``dtheta``
    row ``[Phi_tt, Phi_tg]``, ``C`` is general on the columns ``cols = C_COLS[model]`` and
    ``D = [[I, 0], [dt I, I]]``. With ``Y = P_xx C^T + P_xy D^T`` and ``U = P_yx C^T + P_yy D^T``::

        P_xx' = A P_xx A^T,   P_xy' = A Y,   P_yy' = C Y + D U

    which costs 48 3x3 products for Model 1 instead of 66 for ``(Phi P) Phi^T``. Only the upper
    block triangle is formed; ``Q`` (upper) is added and the lower triangle mirrored.
    """
    nc = cols[0]
    # Y = P_xx C^T + P_xy D^T (reads the old P only).
    for k in range(nx):
        x = X_STATES[k]
        yb, ya = _Y + 2 * x, _Y + 2 * x + 1
        _copy(F, PB + 6 * x + BE, yb, False)
        _combination(F, ya, PB + 6 * x + BE, dt, PB + 6 * x + AL, 1.0)
        for t in range(nc):
            m = cols[1 + t]
            _add_product(F, PB + 6 * x + m, PHI + 6 * BE + m, yb, True)
            _add_product(F, PB + 6 * x + m, PHI + 6 * AL + m, ya, True)
    # U (upper blocks bb, ba, aa) = P_yx C^T + P_yy D^T.
    ubb, uba, uaa = _U, _U + 1, _U + 2
    _copy(F, PB + 6 * BE + BE, ubb, False)
    _combination(F, uba, PB + 6 * BE + BE, dt, PB + 6 * BE + AL, 1.0)
    _combination(F, uaa, PB + 6 * AL + BE, dt, PB + 6 * AL + AL, 1.0)
    for t in range(nc):
        m = cols[1 + t]
        _add_product(F, PB + 6 * BE + m, PHI + 6 * BE + m, ubb, True)
        _add_product(F, PB + 6 * BE + m, PHI + 6 * AL + m, uba, True)
        _add_product(F, PB + 6 * AL + m, PHI + 6 * AL + m, uaa, True)
    # P_yy' = C Y + D U, written into P (the old P_yy is no longer read).
    _combination(F, PB + 6 * AL + AL, uaa, 1.0, uba, dt)
    _copy(F, uba, PB + 6 * BE + AL, False)
    _copy(F, ubb, PB + 6 * BE + BE, False)
    for t in range(nc):
        m = cols[1 + t]
        _add_product(F, PHI + 6 * AL + m, _Y + 2 * m + 1, PB + 6 * AL + AL, False)
        _add_product(F, PHI + 6 * BE + m, _Y + 2 * m + 1, PB + 6 * BE + AL, False)
        _add_product(F, PHI + 6 * BE + m, _Y + 2 * m, PB + 6 * BE + BE, False)
    # P_xy' = A Y: only the dtheta row mixes (Phi_tt Y_t + Phi_tg Y_g).
    for l in range(2):
        o = PB + 6 * TH + (BE if l == 0 else AL)
        _zero(F, o)
        _add_product(F, PHI + 6 * TH + TH, _Y + 2 * TH + l, o, False)
        _add_product(F, PHI + 6 * TH + BG, _Y + 2 * BG + l, o, False)
    for k in range(1, nx):
        x = X_STATES[k]
        _store_upper(F, _Y + 2 * x, x, BE)
        _store_upper(F, _Y + 2 * x + 1, x, AL)
    # P_xx' = A P_xx A^T: T_m = Phi_tt P_tm + Phi_tg P_gm; P_tt' = T_t Phi_tt^T + T_g Phi_tg^T.
    for k in range(nx):
        m = X_STATES[k]
        o = _T + m
        _zero(F, o)
        _add_product(F, PHI + 6 * TH + TH, PB + 6 * TH + m, o, False)
        _add_product(F, PHI + 6 * TH + BG, PB + 6 * BG + m, o, False)
    for k in range(1, nx):
        m = X_STATES[k]
        _copy(F, _T + m, PB + 6 * TH + m, False)
    ptt = PB + 6 * TH + TH
    _zero(F, ptt)
    _add_product(F, _T + TH, PHI + 6 * TH + TH, ptt, True)
    _add_product(F, _T + BG, PHI + 6 * TH + BG, ptt, True)
    # + Q on the upper triangle, mirrored; diagonal blocks symmetrized.
    nb = 6 if nx == 4 else 5
    for i in range(nb):
        for j in range(i, nb):
            p_ij = PB + 6 * i + j
            _combination(F, p_ij, p_ij, 1.0, QB + 6 * i + j, 1.0)
            if j > i:
                _copy(F, p_ij, PB + 6 * j + i, True)
            else:
                for r in range(3):
                    for s in range(r + 1, 3):
                        u, v = 9 * p_ij + 3 * r + s, 9 * p_ij + 3 * s + r
                        F[u] = F[v] = 0.5 * (F[u] + F[v])


def new_workspace(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(F, V, c)`` of :func:`step`: the flat view of ``M``, vectors, rate coefficients."""
    return M.reshape(-1), np.zeros((N_VEC, 3)), np.zeros(8)


@njit(cache=True, fastmath=True, inline="always")
def step(model, cols, dt, W, A, n, bg, ba, g_k, sig2, alpha, beta, M, F, V, c) -> None:
    """Integrate sample ``(W[n], A[n])`` held for ``dt`` into ``alpha``, ``beta``, ``M``.

    ``cols = C_COLS[model]``; ``F = M.reshape(-1)`` (the same memory, for :func:`propagate`).
    Rows are indexed in place (no array views: see closed_form).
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
    propagate(F, cols, dt, 4 if model == 1 else 3)
    if model == 1:
        clone_orientation(M)


def _segment_loop(model: int):
    """The loop of :func:`integrate_segments` compiled for one model.

    ``model`` is a closure constant, so the model branches of :func:`step` (inlined) and the
    block counts of :func:`propagate` are compile-time constants in the loop.
    """

    @njit(cache=True, fastmath=True)
    def loop(dts, W, A, bg, ba, g_k, sig2, alpha, beta, M, F, V, c) -> None:
        cols = C_COLS[model]
        for n in range(dts.shape[0]):
            step(model, cols, dts[n], W, A, n, bg, ba, g_k, sig2, alpha, beta, M, F, V, c)

    return loop


_LOOPS = tuple(_segment_loop(m) for m in range(3))


def integrate_segments(model, dts, W, A, bg, ba, g_k, sig2, alpha, beta, M, F, V, c) -> None:
    """Integrate the held samples ``(dts[i], W[i], A[i])`` with :func:`step`."""
    _LOOPS[model](dts, W, A, bg, ba, g_k, sig2, alpha, beta, M, F, V, c)
