"""Discrete on-manifold preintegration of Forster et al. (TRO 2017), the baseline of CPI Sec. 4.2.

The scheme of ``gtsam.PreintegratedImuMeasurementsManifold`` (piecewise constant *global*
acceleration, CPI Sec. 4.2): with ``w = w_m - b_g*``, ``a = a_m - b_a*`` held for ``dt``::

    alpha += beta dt + R a dt^2/2,   beta += R a dt,   R <- R Exp(w dt)

Its exact linearization in vinkit's error state ``[dtheta, b~_g, dbeta, b~_a, dalpha]``
(right perturbation of ``R``, additive ``beta``/``alpha`` in frame k)::

    Phi_tt = Exp(-w dt)   Phi_tg = -Jr(w dt) dt
    Phi_bt = -R [a]_x dt  Phi_ba = -R dt
    Phi_at = -R [a]_x dt^2/2   Phi_aa = -R dt^2/2   Phi_ab = dt I

and discrete white noise ``sigma/sqrt(dt)`` entering through the same ``omega``/``acc`` Jacobians
as in GTSAM (``Q_tt = sigma_g^2 dt Jr Jr^T``, ``Q_bb = sigma_a^2 dt``, ``Q_ab = sigma_a^2 dt^2/2``,
``Q_aa = sigma_a^2 dt^3/4``) plus the bias random walks ``sigma_b^2 dt`` on the bias blocks.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vinkit.imu.closed_form import interval_integrals, series_matrix, skew3
from vinkit.imu.model1 import AL, BA, BE, BG, TH


@njit(cache=True)
def step_discrete(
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
    """One Forster interval: fill ``Phi``/``Q`` (caller resets them) and update the mean."""
    w = w_m - bg
    a = a_m - ba
    dR, _, _, c = interval_integrals(w, dt)
    K = skew3(w)
    Jr = series_matrix(1.0, -c[1] / dt, c[2] / dt, K, K @ K)
    Ra = R @ skew3(a)
    h = 0.5 * dt * dt
    Phi[TH:TH + 3, TH:TH + 3] = dR.T
    Phi[TH:TH + 3, BG:BG + 3] = -dt * Jr
    Phi[BE:BE + 3, TH:TH + 3] = -dt * Ra
    Phi[BE:BE + 3, BA:BA + 3] = -dt * R
    Phi[AL:AL + 3, TH:TH + 3] = -h * Ra
    Phi[AL:AL + 3, BA:BA + 3] = -h * R
    Q[TH:TH + 3, TH:TH + 3] += (sig2[0] * dt) * (Jr @ Jr.T)
    for i in range(3):
        Phi[AL + i, BE + i] = dt
        Q[BE + i, BE + i] += sig2[1] * dt
        Q[AL + i, BE + i] += sig2[1] * h
        Q[BE + i, AL + i] += sig2[1] * h
        Q[AL + i, AL + i] += sig2[1] * h * h / dt
        Q[BG + i, BG + i] += sig2[2] * dt
        Q[BA + i, BA + i] += sig2[3] * dt
    alpha += beta * dt + h * (R @ a)
    beta += dt * (R @ a)
    R[:, :] = R @ dR
