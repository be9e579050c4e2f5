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
The bias Jacobians use the Model-1 recursion (eq. 73-75) with these blocks (``Phi_bg = 0``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vinkit.imu.closed_form import (
    E1,
    E2,
    E3,
    cross_cols_into,
    mm_into,
    rate_coefficients,
    series_into,
)
from vinkit.imu.model1 import AL, BA, BE, BG, DR, R1, RG1, RG2, TH, TMP

PATTERN_D = np.zeros((6, 6), dtype=np.int64)
for _i, _j, _k in [(TH, TH, 2), (TH, BG, 2), (BG, BG, 1), (BE, TH, 2), (BE, BE, 1), (BE, BA, 2),
                   (BA, BA, 1), (AL, TH, 2), (AL, BE, 3), (AL, BA, 2), (AL, AL, 1)]:  # fmt: skip
    PATTERN_D[_i, _j] = _k


@njit(cache=True)
def fill_discrete(R, PhiB, Q, w, a, dt, sig2, T, c) -> None:
    """Transition blocks and noise of one Forster interval; ``RG1 = R dt``, ``RG2 = R dt^2/2``.

    ``PhiB[BE, BG]``/``PhiB[AL, BG]`` are zeroed so the shared bias-Jacobian update applies.
    """
    wn = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    rate_coefficients(wn, dt, c)
    series_into(1.0, c[E1], c[E2], w, T[DR])
    mm_into(R, T[DR], T[R1], 1.0)
    h = 0.5 * dt * dt
    series_into(-dt, c[E2], -c[E3], w, PhiB[TH, BG])  # -dt Jr(w dt) = -Gamma1(-w)
    for i in range(3):
        for j in range(3):
            PhiB[TH, TH, i, j] = T[DR, j, i]
            T[RG1, i, j] = dt * R[i, j]
            T[RG2, i, j] = h * R[i, j]
            PhiB[BE, BA, i, j] = -dt * R[i, j]
            PhiB[AL, BA, i, j] = -h * R[i, j]
            PhiB[BE, BG, i, j] = 0.0
            PhiB[AL, BG, i, j] = 0.0
    cross_cols_into(R, a, PhiB[BE, TH], -dt)
    cross_cols_into(R, a, PhiB[AL, TH], -h)
    Q[:, :, :, :] = 0.0
    # sigma_g^2/dt * (dt Jr)(dt Jr)^T with PhiB[TH, BG] = -dt Jr.
    mm_into(PhiB[TH, BG], PhiB[TH, BG].T, T[TMP], sig2[0] / dt)
    Q[TH, TH] = T[TMP]
    for i in range(3):
        Q[BE, BE, i, i] = sig2[1] * dt
        Q[BE, AL, i, i] = sig2[1] * h
        Q[AL, AL, i, i] = sig2[1] * h * h / dt
        Q[BG, BG, i, i] = sig2[2] * dt
        Q[BA, BA, i, i] = sig2[3] * dt


@njit(cache=True)
def update_mean_discrete(R, alpha, beta, a, dt, T) -> None:
    """Forster's update (uses ``R1`` from :func:`fill_discrete`)."""
    h = 0.5 * dt * dt
    for i in range(3):
        Ra = R[i, 0] * a[0] + R[i, 1] * a[1] + R[i, 2] * a[2]
        alpha[i] += beta[i] * dt + h * Ra
        beta[i] += dt * Ra
    R[:, :] = T[R1]
