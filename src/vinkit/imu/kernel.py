"""The per-sample loop shared by the three models (numba), and the state it carries.

The loop keeps the mean ``(R, alpha, beta)``, the error covariance ``P`` (18x18; the last block is
Model 2's orientation clone) and the sensitivity matrix ``S`` (18x9): the derivative of the error
state with respect to ``[delta b_g, delta b_a, dtheta_k]``. ``S`` obeys ``S <- Phi S (+ D)``
because the bias error states are exactly a constant bias offset, so the bias Jacobians of
CPI eq. 73-75 and the orientation Jacobians of eq. 100-102 are blocks of ``S``:
``J_q = -S[theta, b_g]`` (the paper's sign: ``dR(b) = dR(b*) Exp(-J_q (b - b*))``),
``J_beta = S[beta, b_g]``, ``H_beta = S[beta, b_a]``, ``J_alpha``/``H_alpha`` likewise,
``O_beta = S[beta, theta_k]``, ``O_alpha = S[alpha, theta_k]``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.discrete import step_discrete
from vinkit.imu.model1 import BA, BG, TC, TH, step_model1
from vinkit.imu.model2 import step_model2

MODEL_IDS = {"cpi1": 0, "cpi2": 1, "discrete": 2}


def new_state() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fresh ``(R, alpha, beta, P, S)`` at the start of a window (eq. 68: ``P_k = 0``)."""
    S = np.zeros((18, 9))
    S[BG:BG + 3, 0:3] = np.eye(3)
    S[BA:BA + 3, 3:6] = np.eye(3)
    return np.eye(3), np.zeros(3), np.zeros(3), np.zeros((18, 18)), S


@njit(cache=True)
def integrate_segments(
    model: int,
    dts: np.ndarray,
    W: np.ndarray,
    A: np.ndarray,
    bg: np.ndarray,
    ba: np.ndarray,
    g_k: np.ndarray,
    sig2: np.ndarray,
    R: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    P: np.ndarray,
    S: np.ndarray,
) -> None:
    """Integrate the held samples ``(dts[i], W[i], A[i])`` into the state arrays in place."""
    n = 18 if model == 1 else 15
    Phi = np.empty((n, n))
    Q = np.empty((n, n))
    D = np.zeros((n, 3))
    for i in range(dts.shape[0]):
        Phi[:, :] = 0.0
        for j in range(n):
            Phi[j, j] = 1.0
        Q[:, :] = 0.0
        if model == 0:
            step_model1(R, alpha, beta, Phi, Q, W[i], A[i], dts[i], bg, ba, sig2)
        elif model == 1:
            step_model2(R, alpha, beta, Phi, Q, D, W[i], A[i], dts[i], bg, ba, g_k, sig2)
        else:
            step_discrete(R, alpha, beta, Phi, Q, W[i], A[i], dts[i], bg, ba, sig2)
        Pn = Phi @ np.ascontiguousarray(P[:n, :n]) @ Phi.T + Q
        P[:n, :n] = 0.5 * (Pn + Pn.T)
        Sn = Phi @ np.ascontiguousarray(S[:n])
        if model == 1:
            Sn[:, 6:9] += D
            # Eq. 97-98: the clone takes the current orientation error for the next interval.
            Sn[TC:TC + 3] = Sn[TH:TH + 3]
            P[TC:TC + 3, :] = P[TH:TH + 3, :]
            P[:, TC:TC + 3] = P[:, TH:TH + 3]
        S[:n] = Sn
