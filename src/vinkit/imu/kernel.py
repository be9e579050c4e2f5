"""The per-sample loop shared by the three models (numba), and the state it carries.

State: mean ``(R, alpha, beta)``; covariance ``P`` in block form (6, 6, 3, 3) over the blocks
``[dtheta, b~_g, dbeta, b~_a, dalpha, clone]`` (the clone is Model 2's, eq. 93); Jacobians
``J`` (11, 3, 3) with ``J[0] = J_q`` (the paper's sign: ``dR(b) = dR(b*) Exp(-J_q (b - b*))``),
``J[1] = J_beta``, ``J[2] = H_beta``, ``J[3] = J_alpha``, ``J[4] = H_alpha``, ``J[7] = O_beta``,
``J[8] = O_alpha`` (5, 6, 9, 10 are scratch). Covariance propagation (eq. 69, 96) exploits the
block sparsity of the transition: ``P <- Phi P Phi^T + Q`` touches only nonzero blocks.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.discrete import PATTERN_D, fill_discrete, update_mean_discrete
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
_G_TAU = 6  # vector slot of g_tau in the workspace


def new_state() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fresh ``(R, alpha, beta, P, J)`` at the start of a window (eq. 68: ``P_k = 0``)."""
    return np.eye(3), np.zeros(3), np.zeros(3), np.zeros((6, 6, 3, 3)), np.zeros((11, 3, 3))


@njit(cache=True)
def propagate(PhiB, kind, dt, nb, P, Q, N) -> None:
    """``P <- Phi P Phi^T + Q`` on ``nb`` blocks; kinds 1 = I, 2 = general, 3 = ``dt I``."""
    for i in range(nb):
        for j in range(nb):
            for r in range(3):
                for s in range(3):
                    N[i, j, r, s] = 0.0
            for m in range(nb):
                k = kind[i, m]
                if k == 0:
                    continue
                if k == 1 or k == 3:
                    f = 1.0 if k == 1 else dt
                    for r in range(3):
                        for s in range(3):
                            N[i, j, r, s] += f * P[m, j, r, s]
                else:
                    for r in range(3):
                        for s in range(3):
                            N[i, j, r, s] += (
                                PhiB[i, m, r, 0] * P[m, j, 0, s]
                                + PhiB[i, m, r, 1] * P[m, j, 1, s]
                                + PhiB[i, m, r, 2] * P[m, j, 2, s]
                            )
    for i in range(nb):
        for j in range(i, nb):
            for r in range(3):
                for s in range(3):
                    P[i, j, r, s] = Q[i, j, r, s]
            for m in range(nb):
                k = kind[j, m]
                if k == 0:
                    continue
                if k == 1 or k == 3:
                    f = 1.0 if k == 1 else dt
                    for r in range(3):
                        for s in range(3):
                            P[i, j, r, s] += f * N[i, m, r, s]
                else:
                    for r in range(3):
                        for s in range(3):
                            P[i, j, r, s] += (
                                N[i, m, r, 0] * PhiB[j, m, s, 0]
                                + N[i, m, r, 1] * PhiB[j, m, s, 1]
                                + N[i, m, r, 2] * PhiB[j, m, s, 2]
                            )
            if j > i:
                for r in range(3):
                    for s in range(3):
                        P[j, i, s, r] = P[i, j, r, s]
            else:
                for r in range(3):
                    for s in range(r + 1, 3):
                        v = 0.5 * (P[i, i, r, s] + P[i, i, s, r])
                        P[i, i, r, s] = v
                        P[i, i, s, r] = v


@njit(cache=True)
def integrate_segments(model, dts, W, A, bg, ba, g_k, sig2, R, alpha, beta, P, J) -> None:
    """Integrate the held samples ``(dts[i], W[i], A[i])`` into the state arrays in place."""
    kind = _PATTERNS[model]
    nb = 6 if model == 1 else 5
    PhiB = np.zeros((6, 6, 3, 3))
    Q = np.zeros((6, 6, 3, 3))
    N = np.zeros((6, 6, 3, 3))
    T = np.zeros((11, 3, 3))
    V = np.zeros((7, 3))
    c = np.zeros(8)
    cq = np.zeros(8)
    w = np.zeros(3)
    a = np.zeros(3)
    for n in range(dts.shape[0]):
        dt = dts[n]
        for i in range(3):
            w[i] = W[n, i] - bg[i]
            a[i] = A[n, i] - ba[i]
        if model == 2:
            fill_discrete(R, PhiB, Q, w, a, dt, sig2, T, c)
            update_bias_jacobians(PhiB, J, dt)
            update_mean_discrete(R, alpha, beta, a, dt, T)
        else:
            if model == 1:
                local_acceleration(R, A[n], ba, g_k, a)
            fill_model1(R, PhiB, Q, w, a, dt, sig2, T, V, c, cq)
            if model == 1:
                fill_clone(R, PhiB, g_k, T, V, _G_TAU)
                update_orientation_jacobians(R, PhiB, J, g_k, dt, T)
            update_bias_jacobians(PhiB, J, dt)
            if model == 1:
                apply_clone_terms(J)
            update_mean(R, alpha, beta, a, dt, T)
        propagate(PhiB, kind, dt, nb, P, Q, N)
        if model == 1:
            clone_orientation(P)
