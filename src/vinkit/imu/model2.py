"""CPI Model 2: piecewise constant *local true* acceleration (Eckenhoff et al., Sec. 4.3, eq. 77-103).

Gravity moves inside the integrals: the held quantity is the true local acceleration
``a_hat = a_m - b_a* + R_{k,tau}^T R_lin^T g_W`` (eq. 90 in vinkit's sign convention,
``g_W = [0, 0, -g]``; the paper writes ``- R g`` with ``g = [0, 0, +g]``), and the preintegrated
``alpha``/``beta`` become the true local displacement and velocity change ``Delta p``/``Delta v``
(eq. 79-80). Because ``a_hat`` depends on the orientation ``R_{k,tau}`` *sampled at the start of
the interval*, the error state is augmented with its clone ``tau dtheta`` (eq. 93):

    Phi[beta, clone] = R_{k,tau} Gamma1 [g_tau]_x,   Phi[alpha, clone] = R_{k,tau} Gamma2 [g_tau]_x

with ``g_tau = R_{k,tau}^T R_lin^T g_W`` (eq. 92-94, right perturbations), and after every
interval the clone is replaced by the current orientation error (the permutation of eq. 97-98).
The orientation Jacobians (eq. 100-102) follow from ``d a_hat / d dtheta_k = R_{k,tau}^T [g_k]_x``,
``g_k = R_lin^T g_W``, for the right perturbation ``R_WB_k = R_lin Exp(dtheta_k)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.closed_form import skew3
from vinkit.imu.model1 import AL, BE, TC, discrete_noise, fill_transition


@njit(cache=True)
def step_model2(
    R: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    Phi: np.ndarray,
    Q: np.ndarray,
    D: np.ndarray,
    w_m: np.ndarray,
    a_m: np.ndarray,
    dt: float,
    bg: np.ndarray,
    ba: np.ndarray,
    g_k: np.ndarray,
    sig2: np.ndarray,
) -> None:
    """One Model-2 interval: 18x18 ``Phi``, ``Q`` and the orientation input ``D`` (18x3).

    ``g_k = R_lin^T g_W`` is gravity in the linearization frame k. ``D`` receives the direct
    derivative of the new state with respect to ``dtheta_k`` (the increments of eq. 102).
    """
    w = w_m - bg
    g_tau = R.T @ g_k
    a = a_m - ba + g_tau
    dR, G1k, G2k = fill_transition(Phi, R, w, a, dt)
    Sg = skew3(g_tau)
    Phi[BE:BE + 3, TC:TC + 3] = G1k @ Sg
    Phi[AL:AL + 3, TC:TC + 3] = G2k @ Sg
    discrete_noise(Q, R, w, a, dt, sig2)
    dg = R.T @ skew3(g_k)
    D[BE:BE + 3, :] = G1k @ dg
    D[AL:AL + 3, :] = G2k @ dg
    alpha += beta * dt + G2k @ a
    beta += G1k @ a
    R[:, :] = R @ dR
