"""The per-sample loop shared by the three models (numba), and the state it carries.

State: ``alpha``, ``beta`` and the workspace ``M`` (:mod:`vinkit.imu.layout`) that holds
``R_{k,tau}`` (slot ``RK``), the covariance ``P`` as a 6x6 grid of 3x3 blocks over
``[dtheta, b~_g, dbeta, b~_a, dalpha, clone]`` (the clone is Model 2's, eq. 93) and the
Jacobians (``JQ`` = ``J_q`` with the paper's sign, ``dR(b) = dR(b*) Exp(-J_q (b - b*))``;
``JBE``, ``HBE``, ``JAL``, ``HAL``, ``OBE``, ``OAL``). Covariance propagation (eq. 69, 96)
exploits the block sparsity of the transition: ``P <- Phi P Phi^T + Q`` touches only nonzero
blocks.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.discrete import PATTERN_D, fill_discrete, update_mean_discrete
from vinkit.imu.layout import AV, GK, N_MAT, N_VEC, NB, PB, PHI, QB, RK, WV
from vinkit.imu.model1 import PATTERN, fill_model1, update_bias_jacobians, update_mean
from vinkit.imu.model2 import (
    PATTERN2,
    apply_clone_terms,
    clone_orientation,
    fill_clone,
    local_acceleration,
    update_orientation_jacobians,
)

MODEL_IDS = {"cpi1": 0, "cpi2": 1, "discrete": 2}
_PATTERNS = np.stack([PATTERN, PATTERN2, PATTERN_D])


def new_state() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fresh ``(alpha, beta, M)`` at the start of a window (``R = I``; eq. 68: ``P_k = 0``)."""
    M = np.zeros((N_MAT, 3, 3))
    M[RK] = np.eye(3)
    return np.zeros(3), np.zeros(3), M


def _compact(pattern: np.ndarray) -> np.ndarray:
    """Per block row ``i``: ``[count, m_1, kind_1, m_2, kind_2, ...]`` of the nonzero blocks."""
    out = np.zeros((6, 13), dtype=np.int64)
    for i in range(6):
        nz = [(m, int(pattern[i, m])) for m in range(6) if pattern[i, m]]
        out[i, 0] = len(nz)
        for n, (m, k) in enumerate(nz):
            out[i, 1 + 2 * n] = m
            out[i, 2 + 2 * n] = k
    return out


ROWS = np.stack([_compact(p) for p in _PATTERNS])


@njit(cache=True, fastmath=True)
def propagate(M, rows, dt, nb) -> None:
    """``P <- Phi P Phi^T + Q`` on ``nb`` blocks; ``rows = ROWS[model]`` from :func:`_compact`.

    Block kinds: 1 = identity, 2 = general, 3 = ``dt I``. Only the upper block triangle of
    ``Phi P Phi^T`` is formed; the lower one is its transpose.
    """
    for i in range(nb):
        for j in range(nb):
            n_ij = NB + 6 * i + j
            for r in range(3):
                for s in range(3):
                    M[n_ij, r, s] = 0.0
            for t in range(rows[i, 0]):
                m = rows[i, 1 + 2 * t]
                k = rows[i, 2 + 2 * t]
                p_mj = PB + 6 * m + j
                if k == 2:
                    f_im = PHI + 6 * i + m
                    for r in range(3):
                        a0, a1, a2 = M[f_im, r, 0], M[f_im, r, 1], M[f_im, r, 2]
                        for s in range(3):
                            M[n_ij, r, s] += a0 * M[p_mj, 0, s] + a1 * M[p_mj, 1, s] + a2 * M[p_mj, 2, s]
                else:
                    f = 1.0 if k == 1 else dt
                    for r in range(3):
                        for s in range(3):
                            M[n_ij, r, s] += f * M[p_mj, r, s]
    for i in range(nb):
        for j in range(i, nb):
            p_ij = PB + 6 * i + j
            q_ij = QB + 6 * i + j
            for r in range(3):
                for s in range(3):
                    M[p_ij, r, s] = M[q_ij, r, s]
            for t in range(rows[j, 0]):
                m = rows[j, 1 + 2 * t]
                k = rows[j, 2 + 2 * t]
                n_im = NB + 6 * i + m
                if k == 2:
                    f_jm = PHI + 6 * j + m
                    for r in range(3):
                        a0, a1, a2 = M[n_im, r, 0], M[n_im, r, 1], M[n_im, r, 2]
                        for s in range(3):
                            M[p_ij, r, s] += a0 * M[f_jm, s, 0] + a1 * M[f_jm, s, 1] + a2 * M[f_jm, s, 2]
                else:
                    f = 1.0 if k == 1 else dt
                    for r in range(3):
                        for s in range(3):
                            M[p_ij, r, s] += f * M[n_im, r, s]
            if j > i:
                p_ji = PB + 6 * j + i
                for r in range(3):
                    for s in range(3):
                        M[p_ji, s, r] = M[p_ij, r, s]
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
def step(model, rows, dt, W, A, n, bg, ba, g_k, sig2, alpha, beta, M, V, c) -> None:
    """Integrate sample ``(W[n], A[n])`` held for ``dt`` into ``alpha``, ``beta``, ``M``.

    ``rows = ROWS[model]``. Rows are indexed in place (no array views: see closed_form).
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
    propagate(M, rows, dt, 6 if model == 1 else 5)
    if model == 1:
        clone_orientation(M)


@njit(cache=True, fastmath=True)
def integrate_segments(model, dts, W, A, bg, ba, g_k, sig2, alpha, beta, M, V, c) -> None:
    """Integrate the held samples ``(dts[i], W[i], A[i])`` with :func:`step`."""
    rows = ROWS[model]
    for n in range(dts.shape[0]):
        step(model, rows, dts[n], W, A, n, bg, ba, g_k, sig2, alpha, beta, M, V, c)
